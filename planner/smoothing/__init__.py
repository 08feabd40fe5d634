"""Cubic B-spline smoothing of a planned path, refined until it is collision-free."""
