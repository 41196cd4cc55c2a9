"""Balance control of §IV: CoP from the foot pressure sensors, CoM-offset PD, leg-base tilt."""
