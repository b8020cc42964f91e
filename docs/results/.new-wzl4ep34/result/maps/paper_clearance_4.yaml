name: paper
boundary:
  rectangle:
  - 0
  - 0
  - 180
  - 120
boundary_visible: false
robot_radius: 9.0
obstacles:
- name: bottom_bar
  polygon:
  - - 50
    - 1
  - - 130
    - 1
  - - 150
    - 10.0
  - - 30
    - 10.0
- name: upper_bar
  polygon:
  - - 40
    - 36.0
  - - 140
    - 36.0
  - - 116
    - 46.0
  - - 64
    - 46.0
- name: triangle
  polygon:
  - - 22
    - 118
  - - 50
    - 118
  - - 36
    - 97
- name: square
  regular:
    center:
    - 74
    - 107
    radius: 11.3
    sides: 4
    rotation_deg: 65
- name: pentagon
  regular:
    center:
    - 110
    - 107
    radius: 11
    sides: 5
    rotation_deg: 270
- name: diamond
  regular:
    center:
    - 150
    - 107
    radius: 10
    sides: 4
    rotation_deg: 0
configurations:
  s:
  - 17
  - 23
  - 0
  g:
  - 163
  - 23
  - 0
areas:
  A:
  - - 0
    - 0
  - - 180
    - 0
  - - 180
    - 36
  - - 140
    - 36.0
  - - 116
    - 46.0
  - - 64
    - 46.0
  - - 40
    - 36.0
  - - 0
    - 36
  B:
  - - 0
    - 36
  - - 40
    - 36.0
  - - 64
    - 46.0
  - - 116
    - 46.0
  - - 140
    - 36.0
  - - 180
    - 36
  - - 180
    - 120
  - - 0
    - 120
