# Replaying a real laser log: `python -m experiments replay LOG --map MAP --out DIR`.
# Only `robot.radius`, `localization` (the estimators' settings, as for a run) and `replay` are
# read by a replay. Units: inches and radians unless a key says _m, _deg or _cells.
# Nothing here is fitted on a log: each number comes from a specification, the map import's own
# accuracy, or is a stated choice (see the comments).
name: replay_default
description: Declared bounds of a SICK LMS-class laser on a 2-D map built from the log, with the toolkit's estimators and baselines.
robot:
  # The workspace prior erodes the map's convex hull by this radius. The logs' robots are not
  # known to the toolkit, so it is kept far below any of them (a Pioneer is ~20 in across): the
  # eroded workspace then holds every centre the robot can take, whatever the robot.
  radius: 1.0
localization:              # the C-estimator's (and the EKF's matching) settings, as for a run
  fusion: closed_form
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
replay:
  sensor:
    # SICK's statement of the LMS measurement error ("Measurement Errors LMSxxx", SICK support
    # knowledge base): the maximum error of one reading is the sum of the systematic and the
    # statistical error; LMS1xx maxima: systematic +-40 mm, statistical 20 mm -> 0.06 m.
    range_error_m: 0.06
    # The LMS1xx beam widens by 0.015 rad (operating instructions, "beam diameter = distance x
    # 0.015 rad + 8 mm"): a return may come from anywhere in the spot, up to half of it off
    # the beam's axis: 7.5 mrad = 0.43 deg.
    bearing_error_deg: 0.43
    max_range_m: null      # the log's own maximum range (a corrected CARMEN log's saturation)
  map:
    simplify: 0.5          # the ROS import's Douglas-Peucker tolerance (cells; its default)
    # setfusion.world.rosmap.occupancy_to_map (Notes): the imported rings lie within
    # 1 + simplify cells of the walls that were rasterized. Added to the range bound:
    # 1.5 x 0.05 m = 0.075 m on a 5 cm map.
    error_cells: 1.5
  odometry:
    # A choice, not a measurement: the corrected logs hold no raw odometry (their odometry is
    # the corrected pose), so the replay makes synthetic odometry whose errors are drawn inside
    # these bounds (they hold by construction). Of the order of a wheeled indoor robot's
    # odometry: a few per cent of the distance driven, a degree per turn plus a few per cent of
    # it, and a couple of degrees of heading per metre. A log with raw odometry needs its own
    # robot's bounds here.
    dx_noise_m: 0.02
    dx_scale: 0.05
    dy_noise_m: 0.02
    dy_scale: 0.05
    dtheta_noise_deg: 1.0
    dtheta_scale: 0.05
    dtheta_per_m_deg: 2.0
  prior:                   # single mode, and track mode's first scan: around the reference pose
    radius: 20.0           # in (the task's definition of the single-scan prior)
    heading_halfwidth_deg: 5.0
  global_mode:
    starts: 10             # restarts from the whole free space, spread along the log
    window: 20             # scans within which a start must become informative
