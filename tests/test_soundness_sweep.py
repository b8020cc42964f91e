"""The held-out soundness sweep (``tests/soundness_sweep.py``) at a small size.

Every method, in 2-D and 3-D: no result misses a true boundary point of ``prior ∩ strips``
(60 digits), no wrong EMPTY, no exception (``SolverError`` included: ``fuse`` falls back to the
certified sequential closed form). The full-size run (10,000 2-D and 5,000 3-D cases) is the
module's command line; its figures are in ``docs/rounding.md``, "The joint methods: a strip that
touches the prior".
"""

from __future__ import annotations

from soundness_sweep import METHODS_2D, METHODS_ND, failures, main, sweep

from setfusion import FusionStatus


def test_sweep_2d_is_sound_for_every_method() -> None:
    tallies = sweep(dim=2, cases=80, seed=2027)
    assert failures(tallies) == []
    assert set(tallies) == set(METHODS_2D)
    for m in ("sdp", "exact"):  # the sweep reaches the verdicts it checks
        seen = set(tallies[m].statuses)
        assert {s.name for s in FusionStatus} <= seen, (m, seen)


def test_sweep_3d_is_sound_for_the_nd_methods() -> None:
    tallies = sweep(dim=3, cases=40, seed=2028)
    assert failures(tallies) == []
    assert set(tallies) == set(METHODS_ND)
    assert {"TANGENT", "REDUCED", "EMPTY"} <= set(tallies["sdp"].statuses)


def test_sweep_command_line(capsys) -> None:  # noqa: ANN001 - pytest fixture
    assert main(["--dim", "2", "--cases", "5", "--seed", "3", "--methods", "sdp"]) == 0
    out = capsys.readouterr().out
    assert "soundness sweep: dim 2, 5 cases, seed 3" in out and "no failure" in out
