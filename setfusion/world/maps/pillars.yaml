# A hall of free-standing pillars with obstacles the laser cannot see (see
# setfusion/world/maps.py for the schema; units: inches, headings in degrees).
#
# Pillars (visible): six square pillars, 12 in wide, in two rows (y = 45 and y = 105) at
#   x = 60, 120, 180: short faces the laser sees from everywhere, point-like landmarks.
# Unseen obstacles (visible: false): the laser's rays pass through them and the estimator has
#   nothing to match on them, but touching one is a collision.
#   - glass: a glass partition, 2 in thick, across the hall from the top wall down to y = 62,
#     between the second and third pillar columns; the path must go round its lower end.
#   - crate: a low crate (below the scan plane) in the lower-left part of the hall.
#   - bench: a low bench beside the glass's lower end, leaving a 40-in passage between them.
# Everything else of the hall (its walls, boundary_visible: true, and the pillars) is
#   visible, so the robot localizes on those and must stay away from what it cannot see
#   with the certified sets alone.
name: pillars
boundary: {rectangle: [0, 0, 240, 150]}
boundary_visible: true
robot_radius: 9.0
obstacles:
  - name: pillar_1
    rectangle: {center: [60, 45], size: [12, 12]}
  - name: pillar_2
    rectangle: {center: [120, 45], size: [12, 12], rotation_deg: 45}
  - name: pillar_3
    rectangle: {center: [180, 45], size: [12, 12]}
  - name: pillar_4
    rectangle: {center: [60, 105], size: [12, 12], rotation_deg: 45}
  - name: pillar_5
    rectangle: {center: [120, 105], size: [12, 12]}
  - name: pillar_6
    rectangle: {center: [180, 105], size: [12, 12], rotation_deg: 45}
  - name: glass
    rectangle: [149, 62, 151, 150]
    visible: false
  - name: crate
    rectangle: [84, 62, 100, 80]
    visible: false
  - name: bench
    rectangle: [140, 0, 160, 22]
    visible: false
configurations:
  s: [24, 126, 0]
  g: [216, 126, 180]
