# The paper's workspace (section 5): a 180 x 120 in rectangular navigable surface.
# Figure 3 of the paper is not in the text, so this layout is ours, built to have the stated
# character (see setfusion/world/maps.py for the schema; units: inches, headings in degrees).
#
# Area A (y < 46): a corridor along x between two bars. Seen from the corridor (path a, y = 23)
#   the only visible edges are the bottom bar's top edge (y = 6) and the upper bar's bottom
#   edge (y = 40), both parallel to the x axis: a scan there constrains y and theta, never x.
#   The upper bar is a trapezoid whose end faces slope at atan(6/12) = 26.6 deg, so their
#   outward normals point up-and-outward and they are back-facing (invisible) from the whole
#   path a (and from any corridor point with y = 23 and x in [9, 171]).
#   Lateral clearance of the 9-in robot on the corridor's centre line: 8 in each side.
#   s and g sit 17 in from the left/right edges of the surface: an x drift of 8 in leaves it.
# Gaps: between the upper bar's slanted ends and the surface's edge, 40 in wide at y = 40 and
#   52 in at y = 46, through which the robot leaves the corridor upwards into area B.
# Area B (y > 46 over the bar, plus the gaps): four obstacles along the top (lowest points at
#   y = 96.0 .. 97.0) with edge directions 56.3, 123.7 (triangle), 20, 110 (square),
#   0, 36, 72, 108, 144 (pentagon) and 45, 135 deg (diamond), plus the bar's top edge (0 deg)
#   and end faces (26.6, 153.4 deg). A channel 46 <= y <= 96 crosses area B: on its centre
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
    rectangle: [3, 1, 177, 6]
  - name: upper_bar
    polygon: [[40, 40], [140, 40], [128, 46], [52, 46]]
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
  A: [[0, 0], [180, 0], [180, 40], [140, 40], [128, 46], [52, 46], [40, 40], [0, 40]]
  B: [[0, 40], [40, 40], [52, 46], [128, 46], [140, 40], [180, 40], [180, 120], [0, 120]]
