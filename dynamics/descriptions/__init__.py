"""The shipped robots' descriptions: one folder each, a robot card (``card.toml``) and its
URDF (``robot.urdf``), no code; the code that reads them is :mod:`dynamics.robot`.

``thesis_platform/`` also holds the thesis platform's planar description
(``thesis_platform.toml``, calibrated; ``thesis_platform_estimated.toml``, the estimates it
is calibrated from), its simulation parameters (``thesis_simulation.toml``) and its
calibration ensemble (``thesis_ensemble.csv``). ``simulation_estimates.toml`` is the
simulation parameters of a card that has none of its own.
"""
