# The paper's calibration (section 5): the base of test1..test4. Everything tuned to the
# paper's workspace lives here and in the test configs, not in default.yaml.
# Units: inches and radians. Every key is documented by `python -m experiments schema`.
extends: default
name: paper_base
description: Nomad-200 on the paper's 180 x 120 in workspace, C-estimator on the SUF path.
map: paper
robot:
  model: nomad-200
  radius: 9.0
sensor:               # the paper's laser as we chose it (setfusion.world.laser.paper_sensor()):
  n_beams: 360        # calibrated: 60 in keeps area B out of range of path a
  fov: 6.283185307179586
  max_range: 60.0
  range_error: 0.5
  bearing_error: 0.004363323129985824   # 0.25 deg
odometry:
  # What the estimator's maintenance assumes (OdometryErrorBounds).
  declared:
    distance_scale: 0.015     # |relative distance error| <= 1.5 %
    distance_noise: 0.1       # |additive distance error| <= 0.1 in
    drift_per_inch: 0.00015   # |heading drift while driving| <= 0.0086 deg/in
    turn_scale: 0.006         # |relative turn error| <= 0.6 %
    turn_noise: 0.003         # |additive turn error| <= 0.17 deg
    heading_noise: 0.002      # |heading error during a drive| <= 0.11 deg, at every instant
  # What the simulated robot actually does: biases + bounded uniform noise, within the
  # declared bounds (|systematic| + random <= declared, checked at load time).
  # Why these values: on the paper map (setfusion/world/maps/paper.yaml: 4 in of lateral
  # clearance mid-corridor, 8 in of x clearance at s and g) they reproduce Table 1's
  # character over seeds. The veer (drift_per_inch 0.0001 + 0.00005 random = the declared
  # 0.00015) turns into a y drift mid-corridor under dead reckoning, so test 4 fails first;
  # the floor slope (0.8 %, not a constant wheel scale, which would cancel back and forth)
  # accumulates x drift, which area A cannot observe (test 3) and which dead reckoning on
  # path b (test 2) carries into the upper bar's corner. Measured (sweep, seeds 0-99, 20
  # legs, C-estimator with the workspace prior and the directed gate, which keep y and theta
  # locked at every waypoint of path a): mean collision leg test 2 5.7, test 3 8.3 (always
  # by leaving the surface at g, x = 171), test 4 4.9 (test 4 no later than both in 84 % of
  # the seeds); test 1: no collision in 10 seeds x 30 legs, drift <= 1.0 in. (Before the
  # workspace prior, test 3 lost its lock from leg 2 on and hit a bar by y drift: 5.8.)
  true:
    systematic:
      distance_scale: 0.0        # no constant wheel-scale bias (it would cancel back and forth)
      slope_scale: 0.008         # floor slope: drives go 0.8 % farther downhill, 0.8 % less uphill
      slope_veer: 0.0            # veer toward downhill when driving across the slope (rad/in)
      slope_direction: 0.35      # downhill direction (rad): toward +x, slightly +y (20 deg)
      drift_per_inch: 0.0001     # the robot veers left by 0.0057 deg per inch driven
      turn_scale: 0.0
    random:                      # half-widths of uniform noise, one draw per motion
      distance_scale: 0.004
      distance_noise: 0.1
      drift_per_inch: 0.00005
      turn_scale: 0.004
      turn_noise: 0.003
      heading_noise: 0.002
    exceed_declared: false
path:
  kind: suf
  start: s
  goal: g
  planner:
    resolution_xy: 4.0
    resolution_theta_deg: 15.0
    refine: true
    cache: true
    certified: false   # the paper's planner: legs are not certified (default.yaml certifies them)
monitor:
  enabled: false       # the paper's tracker drives every planned motion (no safety monitor)
localization:
  kind: c_estimator
  fusion: closed_form
  rings: [6, 12]
  n_orientations: 3
  q: null
  keep_prior: false  # the paper's fused set (default.yaml keeps the prior's extent)
  initial:
    position_radius: 1.0
    heading_halfwidth: 0.02
legs: 8
seed: 0
delay:
  distance: 0.0
output:
  table: true
  figures: true
  figure_format: png
