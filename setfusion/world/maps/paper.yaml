# The paper's workspace (section 5): a 180 x 120 in rectangular navigable surface.
# Figure 3 of the paper is not in the text, so this layout is ours, built to have the stated
# character (see setfusion/world/maps.py for the schema; units: inches, headings in degrees).
#
# Area A (y < 46): a corridor along x between two bars. Seen from the corridor (path a, y = 23)
#   the only visible edges are the bottom bar's top edge (y = 10) and the upper bar's bottom
#   edge (y = 36), both parallel to the x axis: a scan there constrains y and theta, never x.
#   The upper bar is a trapezoid whose end faces slope at atan(10/24) = 22.6 deg, so their
#   outward normals point up-and-outward; the bottom bar is undercut (end faces at
#   atan(9/20) = 24.2 deg, normals pointing down-and-outward). All four end faces are
#   back-facing (invisible) from the whole path a: from any corridor point with y = 23 and
#   x in [9, 171] (upper bar) or [2, 178] (bottom bar), i.e. even with 8 in of x drift at s, g.
#   Lateral clearance of the 9-in robot on the corridor's centre line: 4 in each side where
#   both bars run (x in [40, 140]); a y drift of 4.5 in there hits a bar. The bars stop short
#   of s and g (the bottom bar's top edge spans x in [30, 150], the upper bar's bottom edge
#   [40, 140]), leaving bays where the robot turns up into the gaps.
#   s and g sit 17 in from the left/right edges of the surface: an x drift of 8 in leaves it.
#   Why so narrow: dead reckoning's heading drift shows as a y drift mid-corridor, which hits
#   a bar within a few legs (test 4 fails first), while the C-estimator keeps y and theta
#   and fails on path a only by its unobservable x drift at s or g (test 3).
# Gaps: between the upper bar's slanted ends and the surface's edge, 40 in wide at y = 36 and
#   64 in at y = 46, through which the robot leaves the corridor upwards into area B.
# Area B (y > 46 over the bar, plus the gaps): four obstacles along the top (lowest points at
#   y = 96.0 .. 97.0) with edge directions 56.3, 123.7 (triangle), 20, 110 (square),
#   0, 36, 72, 108, 144 (pentagon) and 45, 135 deg (diamond), plus the bar's top edge (0 deg)
#   and end faces (22.6, 157.4 deg). A channel 46 <= y <= 96 crosses area B: on its centre
#   line (y = 71) the robot has ~16 in of clearance on both sides.
# The surface's edge is not a wall (boundary_visible: false): the laser never sees it, and
# leaving the surface is a collision. With the paper sensor's 60 in range (laser.paper_sensor)
# nothing of area B is within range of path a (its lowest point is 73 in above y = 23).
name: paper
boundary: {rectangle: [0, 0, 180, 120]}
boundary_visible: false
robot_radius: 9.0
obstacles:
  - name: bottom_bar
    polygon: [[50, 1], [130, 1], [150, 10], [30, 10]]
  - name: upper_bar
    polygon: [[40, 36], [140, 36], [116, 46], [64, 46]]
  - name: triangle
    polygon: [[22, 118], [50, 118], [36, 97]]
  - name: square
    regular: {center: [74, 107], radius: 11.3, sides: 4, rotation_deg: 65}
  - name: pentagon
    regular: {center: [110, 107], radius: 11, sides: 5, rotation_deg: 270}
  - name: diamond
    regular: {center: [150, 107], radius: 10, sides: 4, rotation_deg: 0}
configurations:
  s: [17, 23, 0]
  g: [163, 23, 0]
areas:
  A: [[0, 0], [180, 0], [180, 36], [140, 36], [116, 46], [64, 46], [40, 36], [0, 36]]
  B: [[0, 36], [40, 36], [64, 46], [116, 46], [140, 36], [180, 36], [180, 120], [0, 120]]
