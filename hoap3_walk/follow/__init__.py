"""Path execution (§VII): footsteps along a planned path, re-planned from tracking after every landing.

- `path`: the path as a polyline with arc length, nearest points and corners;
- `limits`: the reach of one footstep relative to the support foot;
- `steps`: the footstep plan from the current feet to both feet side by side at the goal;
- `follower`: the re-planning follower that feeds the gait generator's queue and corrects its drift;
- `simulated`: the follower walking pybullet's robot without ROS (tests, benchmarks).
"""
