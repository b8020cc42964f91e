"""The localizers of the baseline comparison, each with its prior knowledge stated.

:data:`BASELINES` names every compared localizer, and :func:`build_localizer` builds it on a
prepared :class:`~experiments.runner.Setup`:

* ``c_estimator`` — the shipped C-estimator: workspace prior and directed gate;
* ``c_estimator/plain`` — the C-estimator without them (the gate the SUF prediction mirrors);
* ``ekf/plain`` — the EKF baseline without them (its 3σ set searched by the plain gate);
* ``ekf/prior`` — the EKF with the same prior knowledge as ``c_estimator``: workspace prior
  (3σ ellipse ∩ ``C`` in the gate, mean projected into ``C``) and the directed gate;
* ``mcl`` — Monte Carlo localization (:mod:`setfusion.estimator.mcl`) with the workspace prior
  (particles outside ``C`` get weight 0), the declared odometry bounds and a floored bounded-box
  likelihood of the laser;
* ``dead_reckoning`` — odometry alone; its set is the maintained odometric set (sound by
  construction, never corrected): reported in its own column, not as an estimator's.

Notes
-----
Paper, section 2 (probabilistic approaches) and section 4 (the C-estimator). The MCL's
likelihood and hull are described in ``setfusion.estimator.mcl``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from setfusion.errors import ConfigError
from setfusion.estimator.mcl import MclConfig, MclLocalizer, ParticleSet
from setfusion.world.odometry import MotionCommand

from .runner import Setup
from .tracker import (
    Belief,
    Correction,
    DeadReckoningLocalizer,
    EkfTrackerLocalizer,
    Localizer,
    SetMembershipLocalizer,
)

BASELINES: dict[str, str] = {
    "c_estimator": "workspace prior C, directed gate (shipped)",
    "c_estimator/plain": "no workspace prior, plain gate",
    "ekf/plain": "no workspace prior, plain gate (3σ set)",
    "ekf/prior": "workspace prior C (gate on 3σ ∩ C, mean projected into C), directed gate",
    "mcl": "workspace prior C (weight 0 outside), declared odometry bounds, floored box "
           "likelihood",
    "dead_reckoning": "odometry only; its set is the maintained odometric set",
}
"""Localizer name → its prior knowledge (as stated in the comparison)."""


@dataclass(frozen=True)
class ParticleBelief(Belief):
    """A particle filter's belief: its set is the particle hull × the heading arc.

    ``location`` is the particles' 3σ ellipse (for plots); :meth:`contains` tests the hull.
    """

    def contains(self, pose: Any) -> bool | None:
        """Whether ``pose`` lies in the particle hull × heading arc."""
        return bool(self.state.contains(np.asarray(pose, dtype=float)))

    @property
    def set_area(self) -> float:
        """Area of the particle hull (in²)."""
        return self.state.hull_area()


@dataclass
class MclTrackerLocalizer:
    """:class:`setfusion.estimator.mcl.MclLocalizer` as a tracker localizer.

    Parameters
    ----------
    mcl : MclLocalizer
        The filter (its particles are loaded from the belief before each step).
    position_radius, heading_halfwidth : float
        The initial disk and interval (the C-estimator's initial set).
    """

    mcl: MclLocalizer
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    name: str = "mcl"

    def _belief(self) -> ParticleBelief:
        ps = self.mcl.particles
        return ParticleBelief(ps.mean, ps.ellipse(3.0), ps.heading_arc(), ps)

    def initial(self, pose: Any) -> Belief:
        """Particles uniform in the initial disk × interval."""
        self.mcl.initialize(pose, self.position_radius, self.heading_halfwidth)
        return self._belief()

    def predict(self, belief: Belief, command: MotionCommand) -> Belief:
        """Move the particles."""
        state: ParticleSet = belief.state
        self.mcl.particles = state
        self.mcl.predict(command)
        return self._belief()

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """Weight and resample."""
        self.mcl.particles = belief.state
        t0 = time.perf_counter()
        result = self.mcl.update(scan)
        return Correction(belief=self._belief(),
                          status="resampled" if result.resampled else "weighted",
                          n_constraints=0, n_rejected=0, seconds=time.perf_counter() - t0)


def build_localizer(setup: Setup, name: str, seed: int = 0) -> Localizer:
    """The baseline ``name`` of :data:`BASELINES` on ``setup`` (``seed``: the MCL's own RNG)."""
    loc = setup.config.localization
    r0, w0 = loc.initial.position_radius, loc.initial.heading_halfwidth
    if name == "dead_reckoning":
        return DeadReckoningLocalizer(setup.bounds, r0, w0)
    if name == "mcl":
        return MclTrackerLocalizer(
            MclLocalizer(setup.world, setup.sensor, setup.bounds,
                         MclConfig(seed=int(seed), robot_radius=setup.config.robot.radius)),
            r0, w0)
    from setfusion.estimator.matching import MatchingConfig

    matching = MatchingConfig(rings=tuple(loc.rings), n_orientations=loc.n_orientations)
    if name in ("ekf/plain", "ekf/prior"):
        from setfusion.estimator.ekf import EkfConfig, EkfLocalizer

        prior = name == "ekf/prior"
        ekf = EkfLocalizer(
            setup.world, setup.sensor, setup.bounds, setup.start_pose,
            np.diag([(r0 / 3.0) ** 2, (r0 / 3.0) ** 2, (w0 / 3.0) ** 2]),
            EkfConfig(matching=matching, workspace_prior=prior, directed_gate=prior,
                      robot_radius=setup.config.robot.radius),
        )
        return EkfTrackerLocalizer(ekf, r0 / 3.0, w0 / 3.0, name=name)
    if name in ("c_estimator", "c_estimator/plain"):
        from setfusion.estimator.cestimator import CEstimator, CEstimatorConfig

        prior = name == "c_estimator"
        est = CEstimator(setup.world, setup.sensor, CEstimatorConfig(
            matching=matching, method=loc.fusion, max_rejected=loc.q, odometry=setup.bounds,
            clip_to_workspace=prior, directed_gate=prior))
        return SetMembershipLocalizer(est, setup.bounds, r0, w0, loc.maintenance, name=name)
    raise ConfigError(f"baseline: expected one of {', '.join(BASELINES)}, found {name!r}")
