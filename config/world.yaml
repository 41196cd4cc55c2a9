# The demo room (about the paper's Fig. 10): 4 m x 3 m, metres and radians, map frame.
# A divider at x = 2 m splits the room; its only opening is a 0.50 m door at y = 1.25..1.75 m, which a robot of
# clearance r = 0.22 m (0.44 m) passes only on a clearance path through its middle.
# Read by hoap3_walk.planning.world.load_world (the planner and the simulation).
bounds: [0.0, 0.0, 4.0, 3.0]
start: [0.4, 0.5, 0.0]
goal: [3.6, 2.5, 0.0]
obstacles:
  - {name: divider_south, type: box, x: 2.0, y: 0.625, yaw: 0.0, size: [0.2, 1.25], height: 0.5}
  - {name: divider_north, type: box, x: 2.0, y: 2.375, yaw: 0.0, size: [0.2, 1.25], height: 0.5}
  - {name: table, type: box, x: 1.0, y: 1.9, yaw: 0.4, size: [0.6, 0.4], height: 0.4}
  - {name: bin, type: cylinder, x: 1.2, y: 0.8, radius: 0.15, height: 0.35}
  - {name: crate, type: box, x: 3.0, y: 0.9, yaw: -0.3, size: [0.4, 0.4], height: 0.3}
  - {name: shelf, type: polygon, vertices: [[2.9, 2.0], [3.3, 1.8], [3.5, 2.1], [3.1, 2.3]], height: 0.6}
