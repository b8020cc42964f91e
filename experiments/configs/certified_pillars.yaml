# Beyond the paper: the certified planner and the safety monitor on the `pillars` map (a hall
# of pillars with a glass partition, a crate and a bench the laser cannot see,
# setfusion/world/maps/pillars.yaml). The estimator localizes on the walls and the pillars
# only; the certificates test the swept sets against every obstacle, seen or not.
# Everything else is the neutral base (default.yaml); nothing is tuned to this map.
extends: default
name: certified_pillars
description: "Certified planner and safety monitor on the pillars map (obstacles the laser cannot see)."
map: pillars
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
