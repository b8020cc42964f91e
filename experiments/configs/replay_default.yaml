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
  keep_prior: true         # the held set: least-trace ellipse of (fused set ∩ set before the scan)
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
    # A ROS map is read as a line map (setfusion.world.linemap.grid_line_map): the free
    # region's cell-edge boundary, clutter holes dropped, walls merged by Douglas-Peucker. The
    # map error added to the range bound is the line map's COMPUTED error eps (every non-free
    # cell sharing an edge with the kept free region lies within eps of the map's walls; at
    # most tolerance + 1 cell + 1/32 cell), not a setting.
    # null: derived from the laser's bound, 1 + range_error_m / resolution cells (2.2 at 5 cm):
    # a straight wall's free-region boundary in a map built from the laser's own hits spreads
    # by one cell of quantization plus the range error; the tolerance that merges it into one
    # segment is that spread. Not fitted on the replayed scans.
    tolerance_cells: null
    # A stated choice: the fixed structures of an office (walls, pillars, cabinets) have a
    # footprint above 0.1 m^2 (a 32 cm square); smaller holes are chair legs, bins, people and
    # a few stray hits, clutter that moves between scans. Dropped holes are not within eps:
    # beams that hit them read short, outliers the gate must leave unexplained.
    min_hole_area_m2: 0.1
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
  beams:
    # The beam-set estimator (setfusion.estimator.beams), run on a ROS map beside the
    # C-estimator. A beam is good when it ends within e_r + 2 sin(e_b/2)(r + e_r) + eps_map of
    # an occupied cell (e_r, e_b: replay.sensor above). eps_map = the distance field's seed gap
    # (the raster: 0.46 in for 5 cm cells at subdivision 3) + map_error_m.
    # map_error_m: the map's registration, the corrected poses' stated accuracy ("good to a few
    # cm"); the mapping beams' own errors are assumed averaged by the occupancy threshold (an
    # assumption: docs/real_data.md, "The beam set").
    map_error_m: 0.05
    # CALIBRATED on the shared logs, not derived: twice the 2-5 % rate of short readings
    # (people, doors, chair legs) measured on Intel and ACES (docs/real_data.md).
    q_fraction: 0.10
    # CALIBRATED on the shared logs, not derived: a scan is fused only when some pose fits it
    # with at most this fraction of its beams bad (a good scan fits with 0-2 of 130-180; the
    # scans whose sets missed the reference fitted nowhere with fewer than about q).
    fit_fraction: 0.05
    subdivision: 3         # 3 x 3 seeds per cell: the field's looseness 0.46 in (1.39 at 1)
    # A global start, and a consensus wider than relocalize_semi_axis_m, are held as cells of
    # cell_m x cell_m x cell_deg (docs/real_data.md, "The global start: a set of cells").
    # Resolution, not a bound: finer cells cut sooner and cost more.
    cell_m: 0.1016         # 4 in
    cell_deg: 2.0
    # CALIBRATED on ACES's first 80 odd scans (24 in gave 23.8 % informative scans, 48 in
    # 45.0 %); null: never relocalize.
    relocalize_semi_axis_m: 1.2192  # 48 in
