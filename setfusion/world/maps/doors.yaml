# Three rooms in a row joined by narrow doorways (see setfusion/world/maps.py for the schema;
# units: inches, headings in degrees). A map of a different character from the paper's: the
# walls are everywhere in sight (localization is easy), but every path from s to g must pass
# two doorways only twice the robot's diameter wide, so a leg certifies only when the set the
# robot holds is small and the leg is well placed in the doorway.
#
# Rooms: x in [0, 78] (room A), [84, 156] (room B), [162, 240] (room C), y in [0, 120]; the
#   partitions are 6 in thick.
# Doorways: 36 in wide (2 robot diameters: 9 in of clearance each side of the 9-in robot when
#   it is centred), A-B at the top (y in [76, 112]), B-C at the bottom (y in [8, 44]), so the
#   path zig-zags: it crosses room B diagonally and every doorway is entered at an angle.
# A cabinet against room A's top wall and a small table in room B's upper corner, off the
#   diagonal between the doorways (visible obstacles).
# The surface's edge is a wall (boundary_visible: true).
name: doors
boundary: {rectangle: [0, 0, 240, 120]}
boundary_visible: true
robot_radius: 9.0
obstacles:
  - name: wall_ab_low
    rectangle: [78, 0, 84, 76]
  - name: wall_ab_high
    rectangle: [78, 112, 84, 120]
  - name: wall_bc_low
    rectangle: [156, 0, 162, 8]
  - name: wall_bc_high
    rectangle: [156, 44, 162, 120]
  - name: cabinet
    rectangle: [30, 100, 54, 120]
  - name: table
    rectangle: {center: [134, 98], size: [18, 10], rotation_deg: 30}
configurations:
  s: [28, 24, 0]
  g: [212, 96, 0]
areas:
  A: {rectangle: [0, 0, 78, 120]}
  B: {rectangle: [84, 0, 156, 120]}
  C: {rectangle: [162, 0, 240, 120]}
