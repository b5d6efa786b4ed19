"""The climb simulated in MuJoCo, to test the impact model's indicators against motion.

- :mod:`~dynamics.simulation.parameters`: what a physics engine needs beyond the platform
  (contact, friction, timestep, collision shapes, drive, servos, protocol), each number
  with its provenance, read from ``dynamics/descriptions/thesis_platform/thesis_simulation.toml``.
- :mod:`~dynamics.simulation.mjcf`: the MJCF of a platform and a scene (configuration,
  slope, joint and drive models); :mod:`~dynamics.simulation.robot` compiles it and maps
  planar coordinates to MuJoCo's.
- :mod:`~dynamics.simulation.impact_check`: the impact model on MuJoCo's own mass matrix
  and contact Jacobians (the check that the simulated robot is the modelled one).
- :mod:`~dynamics.simulation.climb`: one climb, coasting, driven for the thesis's fixed
  time or until stall, analysed into a :class:`~dynamics.simulation.result.ClimbResult`
  beside the toolkit's prediction for the same state; :mod:`~dynamics.simulation.stop`
  (when each protocol's run ends, and how), :mod:`~dynamics.simulation.ability` (the
  steepest slope climbed, by bisection), :mod:`~dynamics.simulation.stepper` (stepping
  and recording), :mod:`~dynamics.simulation.drive` (speed control within the
  torque-speed line, the servos' dead zone),
  :mod:`~dynamics.simulation.energy` (bookkeeping), :mod:`~dynamics.simulation.events`
  (impact, end of compression, contacts opened, landings) and
  :mod:`~dynamics.simulation.series` (the time series as columns).
- :mod:`~dynamics.simulation.engine`: ``MUJOCO_GL`` checked before MuJoCo is imported,
  and MuJoCo's log kept out of the working folder and off the terminal.

Any robot card (URDF and card, :mod:`dynamics.robot`) on a 3-D terrain:
:mod:`~dynamics.simulation.card_mjcf` (its MJCF), :mod:`~dynamics.simulation.card_robot`
(compiled, with the map from the 3-D model's coordinates),
:mod:`~dynamics.simulation.card_climb` (a coasting climb against the 3-D model's T_a, a
:class:`~dynamics.simulation.card_result.CardClimbResult`). They share the stepper, the
energy bookkeeping, the parameters' reader and the run's checks (diverged, unresolved
impact, energy growth) with the platform's climb. What stays the planar platform's own:
its MJCF from the platform file (the thesis card's MJCF is the same robot in 3-D, and
would replace it once the platform is described by its card), the thesis's drive
protocol, the servo-deflected prediction, landings and lift-off per wheel, and the
impact model evaluated on MuJoCo's own Jacobians (:mod:`~dynamics.simulation.impact_check`).
"""

from .engine import prepare as _prepare_engine

# Before any module of the package imports MuJoCo: MUJOCO_GL checked, MuJoCo's log routed.
_prepare_engine()
