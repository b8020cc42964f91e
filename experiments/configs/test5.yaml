# Beyond the paper: test 1 (path b, C-estimator) with the safety monitor on. Before every motion
# the tracker certifies it with the set it holds (planning.certify: the maintained set swept
# along the motion, dilated by the robot's disk, against the obstacles) and never commands one
# that does not certify: it localizes again, inserts an intermediate waypoint, or halts safely.
# Run it under the adversary with `odometry: {true: {mode: adversarial}}` (docs/certified_motion.md).
extends: default
name: test5
description: "Test 5 (beyond the paper): path b with the C-estimator and the safety monitor."
path:
  kind: suf
  planner:
    path_margin: 8.0   # as test 1
    certified: true    # every leg certified under the predicted sets (planning.certified)
localization:
  kind: c_estimator
monitor:
  enabled: true
