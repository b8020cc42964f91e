# The paper's test 2 (section 5, Table 1): path b (SUF, area B) with dead reckoning only.
extends: default
name: test2
description: "Test 2 of the paper: path b (SUF, area B) with dead reckoning only."
paper_test: 2
path:
  kind: suf
localization:
  kind: dead_reckoning
