# `hoap3-walk bench demo`: a cluttered room. Furniture of every kind (boxes, cylinders, a polygon) leaves
# gaps of 0.5-0.8 m; the clearance path threads them from one corner to the other.
bounds: [0.0, 0.0, 3.0, 2.4]
start: [0.35, 0.35, 0.0]
goal: [2.6, 2.0, 0.0]
obstacles:
  - {name: chair, type: box, x: 1.0, y: 0.45, yaw: 0.3, size: [0.35, 0.35], height: 0.45}
  - {name: stool, type: cylinder, x: 0.55, y: 1.25, radius: 0.15, height: 0.4}
  - {name: desk, type: box, x: 1.45, y: 1.35, yaw: -0.2, size: [0.6, 0.35], height: 0.6}
  - {name: lamp, type: cylinder, x: 2.1, y: 0.6, radius: 0.1, height: 1.2}
  - {name: crate, type: box, x: 2.45, y: 1.3, yaw: 0.5, size: [0.3, 0.3], height: 0.3}
  - {name: plant, type: cylinder, x: 1.0, y: 2.0, radius: 0.18, height: 0.6}
  - {name: cabinet, type: polygon, vertices: [[1.75, 1.95], [2.1, 1.8], [2.2, 2.05], [1.9, 2.2]], height: 0.8}
