# The paper's test 4 (section 5, Table 1): path a (shortest, area A) with dead reckoning only.
extends: paper_base
name: test4
description: "Test 4 of the paper: path a (shortest, area A) with dead reckoning only."
paper_test: 4
path:
  kind: shortest
localization:
  kind: dead_reckoning
