"""HOAP-3 model: URDF kinematic tree, forward kinematics, whole-body CoM, joint table, encoders."""
