# The paper's test 2 (section 5, Table 1): path b (SUF, area B) with dead reckoning only.
extends: paper_base
name: test2
description: "Test 2 of the paper: path b (SUF, area B) with dead reckoning only."
paper_test: 2
path:
  kind: suf
  planner:
    path_margin: 8.0   # the SUF path keeps 8 in beyond the robot's radius from obstacles
localization:
  kind: dead_reckoning
