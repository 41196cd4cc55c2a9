"""The pybullet world: robot, sensors, obstacles, ground truth."""
