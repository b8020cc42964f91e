# Neutral base configuration: a starting point for your own map, robot and sensor.
# Nothing here is tuned to the paper's workspace (its calibration is in paper_base.yaml).
# Units: inches, radians unless a key says _deg. Every key, with its description and default,
# is printed by `python -m experiments schema`; keys left out take those defaults.
name: default
description: A disk robot with a full-circle laser and moderate odometry errors, C-estimator on the SUF path.
map: paper                 # a shipped map name or a path to your map YAML (relative to this file)
map_options:               # how a ROS map file is imported (a polygon map is read as drawn)
  min_obstacle_area: 4.0   # in^2: smaller obstacles (SLAM speckle, ~one 5 cm cell) are dropped
  simplify: 0.5            # cells: the ring import's Douglas-Peucker tolerance
  line_tolerance_cells: 1.0    # the line map: collinear walls merged at 1 cell (null: the ring import)
  free_point: null         # [x, y] in inches: keep the free region holding it (default: largest)
robot:
  model: nomad-200         # a disk that turns in place
  radius: 9.0              # must equal the map's robot_radius when the map gives one
sensor:                    # a generic 2-D lidar
  n_beams: 360             # 1 deg spacing
  fov_deg: 360             # field of view (deg): 360 full circle, e.g. 270 or 180 (or fov: in rad)
  max_range: 200.0         # about 5 m
  range_error: 0.5         # +-0.5 in uniform
  bearing_error: 0.004363323129985824   # +-0.25 deg uniform
  range_bias: 0.0
  bearing_bias: 0.0
odometry:
  declared:                # the bounds the estimator assumes
    distance_scale: 0.02   # |relative distance error| <= 2 %
    distance_noise: 0.1    # in
    drift_per_inch: 0.0005 # rad/in
    turn_scale: 0.01
    turn_noise: 0.005      # rad
    heading_noise: 0.003   # rad
  true:                    # what the simulated robot does: no bias, noise at half the bounds
    systematic:
      distance_scale: 0.0
      drift_per_inch: 0.0
      turn_scale: 0.0
      slope_scale: 0.0
      slope_veer: 0.0
      slope_direction: 0.0
    random:
      distance_scale: 0.01
      distance_noise: 0.05
      drift_per_inch: 0.00025
      turn_scale: 0.005
      turn_noise: 0.0025
      heading_noise: 0.0015
    exceed_declared: false
path:
  kind: suf                # shortest | suf | waypoints
  start: s                 # a named configuration of the map, or [x, y, heading_deg]
  goal: g
  planner:
    resolution_xy: 4.0
    resolution_theta_deg: 15.0   # must divide 360
    refine: true
    cache: true
    certified: true        # every leg certified under the predicted sets (planning.certified)
    connectivity: 16
    field:
      prior_radius: 3.0    # R0 (in) of the field's prior disk
      prior_arc_deg: 1.0
      measure: max_semi_axis
      theta_weight: 0.0
    waypoints:
      window: 6.0
      criterion: min_semi_axis
      sample_step: 1.0
    refinement:
      # IPOPT stops at max_iter iterations, which is reproducible; max_cpu_time only guards
      # against a runaway solve. A plan cut by CPU time depends on the machine's load: on a
      # building-size map a 10 s limit stopped the solve at 154 of its 159 iterations on a
      # loaded machine (refinement rejected) and not on an idle one (accepted).
      max_iter: 500
      tol: 1.0e-7
      acceptable_tol: 1.0e-5
      max_retries: 3
      max_segment_factor: 1.5
      clearance_samples: 3
      trust_radius: null     # null: min(2 grid steps, (radius + margin) / 2)
      max_rounds: 1
      max_cpu_time: 60.0     # seconds per IPOPT solve: a guard, not the stop (above)
localization:
  kind: c_estimator        # c_estimator | dead_reckoning | ekf
  fusion: closed_form      # closed_form | sdp | exact
  rings: [6, 12]
  n_orientations: 3
  q: null
  maintenance: volume
  gate:
    directed: true
    trim_threshold: 1.5
    max_trim_fraction: 0.25
    max_unexplained: 0.3
  workspace_prior: true
  keep_prior: true         # the held set: least-trace ellipse of (fused set ∩ set before the scan)
  initial:
    position_radius: 1.0
    heading_halfwidth: 0.02
monitor:                   # the safety monitor: every motion certified before it is commanded
  enabled: true            # (docs/certified_motion.md); it halts safely rather than collide
legs: 8
seed: 0
delay:
  distance: 0.0
  fraction: 0.0
output:
  table: true
  figures: true
  figure_format: png
