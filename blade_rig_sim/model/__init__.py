"""The model layer (MODEL.md §1–§6).

Parameters, the NACA 0012 curves, the one compiled right-hand side with its integrators, and the
freeplay and flutter analyses.

Imports numpy, scipy, numba and PyYAML only; nothing above it (no ROS, no plotting).
"""
