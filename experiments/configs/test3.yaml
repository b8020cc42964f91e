# The paper's test 3 (section 5, Table 1): path a (shortest, area A) with the C-estimator.
extends: paper_base
name: test3
description: "Test 3 of the paper: path a (shortest, area A) with the C-estimator."
paper_test: 3
path:
  kind: shortest
localization:
  kind: c_estimator
