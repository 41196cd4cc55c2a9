"""The walking gait generator of the paper's §III: curves, parameters, phases, on-the-fly adjustment."""
