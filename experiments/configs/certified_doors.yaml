# Beyond the paper: the certified planner and the safety monitor on the `doors` map (three
# rooms joined by doorways two robot diameters wide, setfusion/world/maps/doors.yaml).
# Everything else is the neutral base (default.yaml): its laser, its declared odometry bounds
# and its simulated errors, the planner's default margin. Nothing is tuned to this map; the
# certificates, not a margin, keep the legs off the door posts (docs/certified_motion.md).
extends: default
name: certified_doors
description: "Certified planner and safety monitor on the doors map (doorways 36 in wide)."
map: doors
path:
  kind: suf
  start: s
  goal: g
  planner:
    certified: true    # every leg certified under the predicted sets (planning.certified)
localization:
  kind: c_estimator
monitor:
  enabled: true
