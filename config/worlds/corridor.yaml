# `hoap3-walk bench demo`: a corridor with turns. Two walls from opposite sides leave 0.7 m openings, so the
# path zig-zags: north round the first wall, south round the second, north to the goal (four turns).
bounds: [0.0, 0.0, 2.6, 1.8]
start: [0.35, 0.35, 0.0]
goal: [2.25, 1.45, 1.5708]
obstacles:
  - {name: wall_west, type: box, x: 0.95, y: 0.55, yaw: 0.0, size: [0.1, 1.1], height: 0.5}
  - {name: wall_east, type: box, x: 1.75, y: 1.25, yaw: 0.0, size: [0.1, 1.1], height: 0.5}
