# A short demo world for the end-to-end test: one box beside a 0.5 m straight walk.
bounds: [0.0, 0.0, 1.6, 1.2]
start: [0.3, 0.4, 0.0]
goal: [0.8, 0.4, 0.0]
obstacles:
  - {name: box, type: box, x: 0.55, y: 0.85, yaw: 0.0, size: [0.3, 0.2], height: 0.3}
