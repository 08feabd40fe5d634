"""uav-aco planner core: grid, exact optimum, BACA, IACA, GA, B-spline smoothing.

Pure numpy/scipy/numba (pydantic only at the map-file edge); never imports the
viser front end.
"""
