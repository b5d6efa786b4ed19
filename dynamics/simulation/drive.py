"""Wheel speed control within the gearmotor's torque-speed line (the thesis's drive, 5.4).

Each wheel is driven by a brushed gearmotor whose torque at wheel speed ``w`` (rad/s) and
voltage ``V`` is ``tau = tau_s (V / V_s) - tau_s w / w_f``: the straight line through the
stall torque ``tau_s`` and the free speed ``w_f`` at the supply voltage ``V_s``. The
speed controller (a Kangaroo PID in the thesis; proportional-integral here) sets the
voltage, at most ``supply_fraction`` of the supply, so the torque always stays inside
``[-tau_max - b w, tau_max - b w]`` with ``tau_max = supply_fraction tau_s`` and the
back-EMF slope ``b = tau_s / w_f`` (:func:`dynamics.simulation.parameters.drive_envelope`).

The controller is explicit: it reads the wheel rates at the start of a step and holds
the torque over the step. The integral stops growing while the voltage saturates
(anti-windup), so a wheel that slips or stalls does not store a surge.
"""

from __future__ import annotations

import numpy as np

from .parameters import SimulationParameters, drive_envelope


class SpeedController:
    """Proportional-integral wheel speed control inside the torque-speed line.

    Parameters
    ----------
    params
        Drive parameters: gains, envelope, command and run time.
    n_wheels
        Number of driven wheels.
    run_time_s, command_rad_s
        Time the command holds (``math.inf``: until the run ends) and the wheel speed
        command, rad/s; ``None`` for the parameters' ``drive.run_time_s`` and
        ``drive.speed_command_rad_s`` (the thesis's protocol).

    Notes
    -----
    Wheel joints turn about -y, so rolling forward is a negative joint rate: the target
    joint rate is ``-speed_command_rad_s`` while ``t < run_time_s`` and zero after (the
    thesis's stop).
    """

    def __init__(self, params: SimulationParameters, n_wheels: int, run_time_s: float | None = None,
                 command_rad_s: float | None = None) -> None:
        self.gain = params["drive.speed_gain_N_m_s"]
        self.integral_time = params["drive.integral_time_s"]
        self.tau_max, self.back_emf = drive_envelope(params)
        self.command = params["drive.speed_command_rad_s"] if command_rad_s is None else command_rad_s
        self.run_time = params["drive.run_time_s"] if run_time_s is None else run_time_s
        self.integral = [0.0] * n_wheels

    def target(self, t: float) -> float:
        """Target wheel joint rate at time ``t`` (s), rad/s."""
        return -self.command if t < self.run_time else 0.0

    def voltage(self, t: float, rate: np.ndarray, dt: float) -> list[float]:
        """The voltage commands of the step starting at ``t`` with wheel joint rates ``rate``
        (rad/s), as the stall torques they would give (N m), within ``+-tau_max``: the
        MJCF's drive ``ctrl``, to which the actuator adds the back-EMF term ``-b w``
        (:mod:`dynamics.simulation.mjcf`)."""
        # Plain floats: for four wheels numpy's per-call overhead is ten times the arithmetic.
        target, limit, out = self.target(t), self.tau_max, []
        for i, w in enumerate(rate.tolist()):
            error = target - w
            command = self.gain * (error + self.integral[i] / self.integral_time)
            saturated = abs(command) >= limit
            # Integrate only where the voltage is not saturated, or where integrating unwinds it.
            if not saturated or (error > 0.0) != (command > 0.0):
                self.integral[i] += error * dt
            out.append(max(-limit, min(limit, command)))
        return out

    def torque(self, t: float, rate: np.ndarray, dt: float) -> list[float]:
        """Wheel torques (N m) of :meth:`voltage` at the rates ``rate``: the command minus ``b w``."""
        return [c - self.back_emf * w for c, w in zip(self.voltage(t, rate, dt), rate.tolist())]


class ServoDeadband:
    """Position servos with a dead zone: no restoring torque within ``deadband_rad`` of the target.

    The servo actuators are MuJoCo's linear position servos ``kp (ctrl - q)``; before each
    step their command is set to ``q + dz(target - q)`` with ``dz(e) = sign(e) max(|e| - d, 0)``,
    so the torque is ``kp dz(target - q)``: zero inside the dead zone, and the servo's
    line shifted by ``d`` outside it (the HerkuleX's *dead zone*: the error below which the
    servo takes itself to be at its goal and drops its drive).

    Parameters
    ----------
    targets
        Position target of each servo, rad.
    qpos_addresses
        ``qpos`` address of each servo's joint, same order.
    deadband_rad
        Half-width ``d`` of the dead zone, rad.
    """

    def __init__(self, targets: np.ndarray, qpos_addresses: np.ndarray, deadband_rad: float) -> None:
        self.targets = np.asarray(targets, dtype=float)
        self.qpos_addresses = np.asarray(qpos_addresses, dtype=int)
        self.deadband = float(deadband_rad)

    def command(self, qpos: np.ndarray) -> np.ndarray:
        """Servo commands (rad) for the joint positions of ``qpos``."""
        q = qpos[self.qpos_addresses]
        error = self.targets - q
        return q + np.sign(error) * np.maximum(np.abs(error) - self.deadband, 0.0)
