"""Closed-form inverse kinematics of the 6-DOF HOAP-3 legs."""
