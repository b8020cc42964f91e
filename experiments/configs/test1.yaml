# The paper's test 1 (section 5, Table 1): path b (SUF, area B) with the C-estimator.
extends: paper_base
name: test1
description: "Test 1 of the paper: path b (SUF, area B) with the C-estimator."
paper_test: 1
path:
  kind: suf
  planner:
    path_margin: 8.0   # the SUF path keeps 8 in beyond the robot's radius from obstacles
localization:
  kind: c_estimator
