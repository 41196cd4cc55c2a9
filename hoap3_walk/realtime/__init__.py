"""The real-time module of §VI: circular posture queue and step-size interpolation."""
