"""Experiments: the simulated robot, the path tracker, YAML configs, reports, sweeps, the CLI.

The paper's section 5 (four tests on two C-paths, Table 1), as runnable experiments:

* :mod:`~experiments.config` — validated YAML configs (pydantic), shipped ``configs/*.yaml``;
* :mod:`~experiments.robot` — the simulated Nomad-200 (true pose, odometry errors, collisions);
* :mod:`~experiments.tracker` — waypoint navigation with localization (section 3);
* :mod:`~experiments.runner` — from a config to a finished run and its outputs;
* :mod:`~experiments.report` — ``summary.json``, ``run.json``, Table-1-style tables;
* :mod:`~experiments.persist` — atomic replacement and append-only JSON lines (nothing lost);
* :mod:`~experiments.sweep` — multi-seed sweeps on Dask and their aggregates;
* :mod:`~experiments.paper` — the four tests, their character, and the comparisons;
* :mod:`~experiments.plotting` — figures (imported on demand);
* :mod:`~experiments.cli` — ``python -m experiments {run,paper,sweep,compare,plan,schema}``.
"""

from .config import ExperimentConfig, load_config

__all__ = ["ExperimentConfig", "load_config"]
