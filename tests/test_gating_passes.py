"""The one gating-passes loop: which rows take part in each pass, and what each pass keeps."""

from __future__ import annotations

import numpy as np

from setfusion.estimator.core import gating_passes


class _ScriptedStep:
    """A step whose outcome per (row, pass) is given: lines[k][row], consistent[k][row]."""

    def __init__(self, lines: list[list[bool]], consistent: list[list[bool]]) -> None:
        self.lines_table = np.array(lines)
        self.consistent_table = np.array(consistent)
        self.k = -1
        self.gated: list[list[int]] = []
        self.fused: list[list[int]] = []

    def lines(self, rows: np.ndarray, k: int) -> np.ndarray:
        self.k = k
        self.gated.append(rows.tolist())
        return self.lines_table[k, rows]

    def fuse(self, rows: np.ndarray) -> np.ndarray:
        self.fused.append(rows.tolist())
        return self.consistent_table[self.k, rows]


def test_the_loop_keeps_the_last_pass_with_lines_and_stops_at_an_inconsistency() -> None:
    # rows: 0 no line at all; 1 lines in every pass; 2 no line in pass 2 (keeps pass 1);
    # 3 inconsistent in pass 1 (kept, no pass 2); 4 inconsistent in pass 2 (kept, no pass 3)
    lines = [[False, True, True, True, True],
             [True, True, False, True, True],
             [True, True, True, True, True]]
    consistent = [[True, True, True, False, True],
                  [True, True, True, True, False],
                  [True, True, True, True, True]]
    step = _ScriptedStep(lines, consistent)
    adopted = gating_passes(5, 3, step)
    np.testing.assert_array_equal(adopted, [0, 3, 1, 1, 2])
    # a row leaves the passes after a pass without a line or an inconsistent one
    assert step.gated == [[0, 1, 2, 3, 4], [1, 2, 4], [1]]
    assert step.fused == [[1, 2, 3, 4], [1, 4], [1]]


def test_one_pass_and_no_rows() -> None:
    step = _ScriptedStep([[True, False]], [[False, True]])
    np.testing.assert_array_equal(gating_passes(2, 1, step), [1, 0])
    assert step.fused == [[0]]
    empty = _ScriptedStep([[]], [[]])
    assert gating_passes(0, 2, empty).shape == (0,)
    assert empty.gated == []
