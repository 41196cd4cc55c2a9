"""ROS 2 nodes, one per file; each module has a Node subclass and the standard `main()`."""
