"""``import setfusion`` needs only what sets, fusion, world and estimator use (pyproject extras).

Each import runs in a fresh interpreter on this checkout; its ``sys.modules`` must hold none of
the packages of the ``plots``, ``planning`` and ``experiments`` extras.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXTRAS_ONLY = ("matplotlib", "dask", "distributed", "casadi", "pydantic", "tqdm")
"""Top-level modules of the optional extras (``pydantic`` also stands for ``pydantic_core``)."""


def _loaded(statement: str) -> set[str]:
    """Top-level names in ``sys.modules`` after ``statement`` in a fresh interpreter."""
    code = (f"import json, sys\n{statement}\n"
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=240, check=True)
    return set(json.loads(out.stdout.splitlines()[-1]))


CORE = ("setfusion", "setfusion.fusion", "setfusion.world", "setfusion.estimator",
        "setfusion.comparison")


def test_the_core_imports_none_of_the_extras():
    loaded = _loaded("import " + ", ".join(CORE))  # none in the union: none in each
    assert {"setfusion", "numba", "shapely"} <= loaded
    assert not loaded & set(EXTRAS_ONLY), f"the core imports {sorted(loaded & set(EXTRAS_ONLY))}"


def test_the_probe_sees_an_extra_when_one_is_imported():
    loaded = _loaded("import setfusion.plotting, experiments.config, planning.field")
    assert {"matplotlib", "pydantic", "tqdm"} <= loaded


def test_the_core_dependencies_leave_the_extras_out_and_all_installs_everything():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    core = " ".join(project["dependencies"])
    extras = project["optional-dependencies"]
    for name in ("matplotlib", "casadi", "pydantic", "tqdm", "dask"):
        assert name not in core
    assert extras["all"] == ["setfusion-toolkit[experiments,notebooks]"]
    assert any(d.startswith("ipywidgets") for d in extras["notebooks"])  # notebooks 01-03
    assert "setfusion-toolkit[all]" in extras["test"]  # README's test command: everything
