"""Experiments: the simulated robot, the path tracker, YAML configs, reports, sweeps, the CLI.

The paper's section 5 (four tests on two C-paths, Table 1), as runnable experiments:

* :mod:`~experiments.config` — validated YAML configs (pydantic), shipped ``configs/*.yaml``;
* :mod:`~experiments.robot` — the simulated Nomad-200 (true pose, odometry errors, collisions);
* :mod:`~experiments.tracker` — the tracking loop: waypoint navigation with localization
  (section 3); its parts :mod:`~experiments.localizers` (C-estimator, dead reckoning, EKF,
  MCL), :mod:`~experiments.monitor` (the safety monitor), :mod:`~experiments.records` and
  :mod:`~experiments.checkpoint` (the run's state, per-leg checkpoints, ``--resume``);
* :mod:`~experiments.runner` — from a config to a finished run and its outputs;
* :mod:`~experiments.report` — ``summary.json``, ``run.json``, Table-1-style tables;
* :mod:`~experiments.provenance` — the git commit and code digest every result records;
* :mod:`~experiments.persist` — atomic replacement and append-only JSON lines (nothing lost);
* :mod:`~experiments.sweep` — multi-seed sweeps on Dask and their aggregates;
* :mod:`~experiments.paper`, :mod:`~experiments.claims` — the four tests, the paper's claims
  checked on them, and the comparisons; :mod:`~experiments.robustness` — where they hold;
* :mod:`~experiments.fusion_compare` — the fusion methods' accuracy on seeded cases;
* :mod:`~experiments.logmap`, :mod:`~experiments.replay` — real laser logs: a map from a log, and
  the replay of its scans through the estimators against its reference poses;
* :mod:`~experiments.plotting`, :mod:`~experiments.fusion_plots`,
  :mod:`~experiments.replay_plots` — figures (imported on demand);
* :mod:`~experiments.cli` — ``python -m experiments COMMAND`` (``--help`` lists them).
"""

from .config import ExperimentConfig, load_config

__all__ = ["ExperimentConfig", "load_config"]
