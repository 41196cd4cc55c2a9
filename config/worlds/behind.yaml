# `hoap3-walk bench demo`: the goal is behind the robot. It faces +x; the goal lies 1.4 m the other way, past a
# bin, and must be reached facing -x: the walk starts by turning round in place.
bounds: [0.0, 0.0, 2.6, 2.0]
start: [2.0, 1.0, 0.0]
goal: [0.6, 1.0, 3.1416]
obstacles:
  - {name: bin, type: cylinder, x: 1.3, y: 1.05, radius: 0.15, height: 0.35}
  - {name: box, type: box, x: 1.3, y: 1.85, yaw: 0.0, size: [0.5, 0.3], height: 0.4}
