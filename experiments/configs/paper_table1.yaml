# Table 1 of the seed paper (section 5), transcribed as CSV.
# Source: the project's transcription of Table 1 of the seed paper ("Motion Planning and
# Control Under Uncertainty While Sensing the Environment"): drift in inches between the actual robot configuration and the
# waypoint, tests 1-4). Shipped as YAML so that it is package data (pyproject ships
# experiments/configs/*.yaml); the `csv` field below is that file verbatim.
source: "Table 1 of the seed paper, transcribed by the project"
csv: |
  # Table 1 of the seed paper, transcribed: drift (inches) between the actual robot configuration and the waypoint.
  # One row per (test, waypoint); columns leg1..leg8 are the successive traversals (odd legs s->g, even legs g->s).
  # Empty cell: that waypoint is not visited on that leg (an end waypoint is shared by two legs and recorded once).
  # "C": the robot collided with an obstacle there (the paper's dagger). "x": the waypoint was not reached.
  # Test 1: path b with the C-estimator. Test 2: path b, dead reckoning only.
  # Test 3: path a with the C-estimator. Test 4: path a, dead reckoning only.
  # The OCR of test 2 is not fully consistent (its collision mark sits at waypoint 4 on leg 7 while waypoints 5-8 of leg 7
  # carry values); read test 2 as: drift grows to about 16 in and the robot collides during leg 7 or 8.
  test,path,waypoint,leg1,leg2,leg3,leg4,leg5,leg6,leg7,leg8
  1,b,1,0,4,,6,,5,,5
  1,b,2,2,3,4,5,5,4,6,5
  1,b,3,1,3,4,4,5,4,4,5
  1,b,4,1,2,3,4,4,4,5,4
  1,b,5,2,0,3,2,4,3,3,4
  1,b,6,2,0,3,1,2,2,3,3
  1,b,7,1,0,2,2,2,3,5,4
  1,b,8,1,1,2,3,4,4,4,4
  1,b,9,1,,2,,4,,4,
  2,b,1,0,5,,9,,16,x,x
  2,b,2,0,4,5,8,9,14,x,x
  2,b,3,0,2,4,7,8,10,x,x
  2,b,4,1,4,3,7,7,9,C,x
  2,b,5,1,4,5,6,6,6,9,x
  2,b,6,3,5,5,6,7,6,7,x
  2,b,7,4,5,6,6,7,7,7,x
  2,b,8,5,4,5,5,8,6,8,x
  2,b,9,5,,4,,8,,9,x
  3,a,1,0,1,,4,,x,x,x
  3,a,2,0,1,2,3,3,C,x,x
  3,a,3,0,1,1,2,3,6,x,x
  3,a,4,1,1,1,2,4,5,x,x
  3,a,5,1,1,1,3,4,4,x,x
  3,a,6,1,2,2,3,3,3,x,x
  3,a,7,2,,3,,3,,x,x
  4,a,1,0,5,,x,x,x,x,x
  4,a,2,1,5,6,C,x,x,x,x
  4,a,3,2,6,6,8,x,x,x,x
  4,a,4,2,5,7,8,x,x,x,x
  4,a,5,3,6,8,9,x,x,x,x
  4,a,6,4,6,8,9,x,x,x,x
  4,a,7,6,,9,,x,x,x,x
