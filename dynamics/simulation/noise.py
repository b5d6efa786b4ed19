"""The thesis's measurement of a climb, with the errors of its stated sources (5.2-5.4).

The thesis names its sources of error and some of their sizes; each number of
:class:`MeasurementNoise` carries where it comes from (:data:`PROVENANCE`). Published:
the tracking precision (+-0.75 mm), the video's 5000 fps and the current sensing's 180 Hz.
Not published, and chosen here as stated, conservative values (never fitted to the
thesis's results): how tracking's "+-" reads as a standard deviation (as one, the larger
reading), the encoder's sampling rate (the current's), the error of the impact instant
read from the video (uniform within +-1 ms, five frames), the window over which
velocities were differentiated (10 ms), the window in which the front wheel's peak
vertical velocity was sought (50 ms after impact), and the frames averaged for the height
at rest (50 ms).

Two measurements, as the thesis made them:

- :func:`measure_onset` (5.3): the energy just after impact, the rigid-body kinetic energy
  of the tracked body (total mass, pitch inertia and centre-of-mass offset of the
  configuration at rest) at the front wheel's peak vertical velocity, corrected for the
  potential energy gained and the wheel work done since the impact;
- :func:`measure_manoeuvre` (5.4): U_g from the tracked centre of mass's rise from rest to
  its highest point, and W_f, the drive torque times the encoder speed summed over the run.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .signals import ClimbSignals, rotate

STANDARD_GRAVITY = 9.81

#: Where each number of :class:`MeasurementNoise` comes from.
PROVENANCE: dict[str, str] = {
    "tracking_sigma_m": "published: +-0.75 mm tracking noise (5.3), read as one standard deviation per coordinate "
                        "of every tracked point and frame (the larger of the two readings of '+-')",
    "frame_rate_hz": "published: 5000 fps high-speed video (5.2-5.3); the same camera assumed for 5.4, whose frame "
                     "rate is not stated",
    "current_rate_hz": "published: 180 Hz current sensing (5.3)",
    "encoder_rate_hz": "not published: the encoder speed read with each current sample, as the mean speed since "
                       "the previous one (the current's 180 Hz)",
    "impact_time_error_s": "not published: the impact instant read from the video within +-1 ms (five frames), "
                           "uniform",
    "velocity_window_s": "not published: velocities by a local quadratic fit over 10 ms of frames",
    "peak_search_s": "not published: the front wheel's peak vertical velocity sought within 50 ms of the impact "
                     "(the thesis: velocities changed over 15-40 ms)",
    "rest_window_s": "not published: the height at rest averaged over the first 50 ms of frames",
}


@dataclasses.dataclass(frozen=True)
class MeasurementNoise:
    """The measurement's error sources (see :data:`PROVENANCE` for each number's source).

    Attributes
    ----------
    tracking_sigma_m
        Standard deviation of each tracked coordinate, m.
    frame_rate_hz
        Video frame rate, Hz.
    current_rate_hz, encoder_rate_hz
        Sampling rates of the drive current (torque) and the encoder speed, Hz.
    impact_time_error_s
        Half-width of the uniform error of the impact instant, s.
    velocity_window_s
        Width of the differentiation window, s.
    peak_search_s
        Time after the impact within which the front wheel's peak vertical speed is sought, s.
    rest_window_s
        Time at the start over which the height at rest is averaged, s.
    """

    tracking_sigma_m: float = 0.75e-3
    frame_rate_hz: float = 5000.0
    current_rate_hz: float = 180.0
    encoder_rate_hz: float = 180.0
    impact_time_error_s: float = 1e-3
    velocity_window_s: float = 0.01
    peak_search_s: float = 0.05
    rest_window_s: float = 0.05

    def noiseless(self) -> "MeasurementNoise":
        """The same procedure without random error (no tracking noise, the true impact instant)."""
        return dataclasses.replace(self, tracking_sigma_m=0.0, impact_time_error_s=0.0)


@dataclasses.dataclass(frozen=True)
class Track:
    """The tracked side view at the video's frames.

    Attributes
    ----------
    t
        Frame times, s, shape (f,).
    pose
        Body x, z (m) and pitch (rad) fitted to the tracked body points, shape (f, 3).
    com
        Centre of mass from the fitted pose and the at-rest offset, m, shape (f, 2).
    front_wheel, rear_wheel
        Tracked centre of the camera-side (left) front and rear wheel, m, shape (f, 2).
    """

    t: np.ndarray
    pose: np.ndarray
    com: np.ndarray
    front_wheel: np.ndarray
    rear_wheel: np.ndarray


def _interp(t: np.ndarray, t_src: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Columns of ``values`` (n, ...) linearly interpolated to ``t``; shape (f, ...)."""
    flat = values.reshape(len(t_src), -1)
    out = np.column_stack([np.interp(t, t_src, flat[:, j]) for j in range(flat.shape[1])])
    return out.reshape((len(t),) + values.shape[1:])


def fit_pose(reference: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Least-squares planar rigid pose of tracked points.

    Parameters
    ----------
    reference
        The points in the body frame, m, shape (k, 2).
    observed
        The points seen in each frame, m, shape (f, k, 2).

    Returns
    -------
    np.ndarray
        Body origin x, z (m) and pitch (rad) per frame, shape (f, 3).
    """
    ref_c = reference - reference.mean(axis=0)
    obs_mean = observed.mean(axis=1)
    obs_c = observed - obs_mean[:, None, :]
    dot = np.einsum("fkj,kj->f", obs_c, ref_c)
    cross = np.einsum("fk,k->f", obs_c[:, :, 1], ref_c[:, 0]) - np.einsum("fk,k->f", obs_c[:, :, 0], ref_c[:, 1])
    pitch = np.arctan2(cross, dot)
    origin = obs_mean - rotate(pitch, reference.mean(axis=0)[None, :].repeat(len(pitch), 0)[:, None, :])[:, 0]
    return np.column_stack([origin, pitch])


def track(signals: ClimbSignals, noise: MeasurementNoise, rng: np.random.Generator) -> Track:
    """The climb as the camera saw it: frames at ``frame_rate_hz`` (random phase), noisy points."""
    dt = 1.0 / noise.frame_rate_hz
    t = np.arange(signals.t[0] + rng.uniform(0.0, dt), signals.t[-1], dt)
    pose = _interp(t, signals.t, signals.body_pose)
    wheels = _interp(t, signals.t, signals.wheels)
    points = pose[:, None, :2] + rotate(pose[:, 2], np.broadcast_to(signals.body_points, (len(t), 3, 2)))
    sigma = noise.tracking_sigma_m
    points = points + rng.normal(0.0, sigma, points.shape) if sigma else points
    seen = wheels[:, [2, 0]] + rng.normal(0.0, sigma, (len(t), 2, 2)) if sigma else wheels[:, [2, 0]]
    fitted = fit_pose(signals.body_points, points)
    com = fitted[:, :2] + rotate(fitted[:, 2], np.broadcast_to(signals.com_in_body, (len(t), 1, 2)))[:, 0]
    return Track(t, fitted, com, seen[:, 0], seen[:, 1])


def derivative(values: np.ndarray, dt: float, window_s: float) -> np.ndarray:
    """Time derivative of ``values`` (f, ...) by a centred quadratic fit over ``window_s``.

    A quadratic's slope at the centre of a symmetric window is that of the straight-line
    fit (Savitzky-Golay): weights ``i / sum(i^2)`` for ``i = -h..h``. The first and last
    ``h`` frames take the nearest full window's value."""
    h = max(1, int(round(0.5 * window_s / dt)))
    i = np.arange(-h, h + 1, dtype=float)
    weights = i / (np.sum(i * i) * dt)
    flat = values.reshape(len(values), -1)
    out = np.empty_like(flat)
    for j in range(flat.shape[1]):
        inner = np.convolve(flat[:, j], weights[::-1], mode="valid")
        out[:, j] = np.concatenate([np.full(h, inner[0]), inner, np.full(h, inner[-1])])
    return out.reshape(values.shape)


def sampled_work(signals: ClimbSignals, noise: MeasurementNoise, rng: np.random.Generator,
                 t_from: float, t_to: float) -> float:
    """Wheel work from ``t_from`` to ``t_to`` (s) as the logger had it, J.

    At each sample (``current_rate_hz``, one random phase) the logger reads the torque
    (the current through the datasheet line) at that instant and the encoder's speed,
    the mean over the interval since the last sample; their product, held over the
    interval, is summed over the four wheels and the samples."""
    period = 1.0 / noise.current_rate_hz
    edges = np.arange(t_from + rng.uniform(0.0, period), t_to, period)
    if len(edges) < 2:
        return 0.0
    torque = _interp(edges[1:], signals.t, signals.wheel_torque)
    angle = np.concatenate([[np.zeros(signals.wheel_rate.shape[1])],
                            np.cumsum(signals.wheel_rate[:-1] * np.diff(signals.t)[:, None], axis=0)])
    rate = np.diff(_interp(edges, signals.t, angle), axis=0) / period
    power = np.sum(torque * rate, axis=1)
    # The partial intervals at both ends are counted at the nearest sample's power.
    return float(power.sum() * period + power[0] * (edges[0] - t_from) + power[-1] * (t_to - edges[-1]))


@dataclasses.dataclass(frozen=True)
class OnsetMeasurement:
    """The energy just after impact, measured as in 5.3 and the simulation's true value.

    Attributes
    ----------
    energy_J
        Measured: rigid-body kinetic energy at the front wheel's peak vertical velocity,
        plus the potential energy gained and minus the wheel work since the impact, J.
    true_J
        The simulation's kinetic energy at the same instant, with the same corrections
        from its true potential energy, drive and servo work, J.
    t_measured_s, t_impact_estimate_s
        The instant the energy was taken and the impact instant read from the video, s.
    """

    energy_J: float
    true_J: float
    t_measured_s: float
    t_impact_estimate_s: float


def measure_onset(signals: ClimbSignals, noise: MeasurementNoise, rng: np.random.Generator) -> OnsetMeasurement:
    """The 5.3 measurement of one run (see the module docstring)."""
    seen = track(signals, noise, rng)
    dt = 1.0 / noise.frame_rate_hz
    t_impact = signals.t_impact_s + rng.uniform(-1.0, 1.0) * noise.impact_time_error_s
    vel = derivative(np.column_stack([seen.com, seen.pose[:, 2], seen.front_wheel[:, 1]]), dt,
                     noise.velocity_window_s)
    after = np.flatnonzero((seen.t >= t_impact) & (seen.t <= t_impact + noise.peak_search_s))
    k = int(after[np.argmax(vel[after, 3])])
    kinetic = 0.5 * signals.mass_kg * (vel[k, 0] ** 2 + vel[k, 1] ** 2) + 0.5 * signals.pitch_inertia_kg_m2 * vel[k, 2] ** 2
    k0 = int(np.argmin(np.abs(seen.t - t_impact)))
    gained = signals.mass_kg * STANDARD_GRAVITY * (seen.com[k, 1] - seen.com[k0, 1])
    work = sampled_work(signals, noise, rng, t_impact, float(seen.t[k]))
    true = _true_energy(signals, signals.t_impact_s, float(seen.t[k]))
    return OnsetMeasurement(float(kinetic + gained - work), true, float(seen.t[k]), float(t_impact))


def _true_energy(signals: ClimbSignals, t_from: float, t_to: float) -> float:
    """The simulation's kinetic energy at ``t_to`` plus the potential energy gained and minus
    the actuators' work since ``t_from``, J."""
    def at(values: np.ndarray, t: float) -> float:
        return float(np.interp(t, signals.t, values))

    work = signals.work_drive + signals.work_servo
    return (at(signals.kinetic, t_to) + at(signals.potential, t_to) - at(signals.potential, t_from)
            - (at(work, t_to) - at(work, t_from)))


@dataclasses.dataclass(frozen=True)
class ManoeuvreMeasurement:
    """U_g and W_f of one run, measured as in 5.4.

    Attributes
    ----------
    U_g_J
        ``m g dh``, dh the tracked centre of mass's rise from rest to its highest point, J.
    W_f_J
        Wheel work summed over the whole run from the sampled torque and speed, J.
    """

    U_g_J: float
    W_f_J: float


def measure_manoeuvre(signals: ClimbSignals, noise: MeasurementNoise,
                      rng: np.random.Generator) -> ManoeuvreMeasurement:
    """The 5.4 measurement of one run (see the module docstring)."""
    seen = track(signals, noise, rng)
    dt = 1.0 / noise.frame_rate_hz
    rest = seen.com[seen.t <= seen.t[0] + noise.rest_window_s, 1].mean()
    # The highest point of the height smoothed over the differentiation window: the
    # largest of many noisy frames would add the noise's extreme to it.
    h = max(1, int(round(0.5 * noise.velocity_window_s / dt)))
    smooth = np.convolve(seen.com[:, 1], np.full(2 * h + 1, 1.0 / (2 * h + 1)), mode="valid")
    rise = float(np.max(smooth) - rest)
    work = sampled_work(signals, noise, rng, float(signals.t[0]), float(signals.t[-1]))
    return ManoeuvreMeasurement(signals.mass_kg * STANDARD_GRAVITY * rise, work)


def position_error_sigma(noise: MeasurementNoise) -> float:
    """Standard deviation of a tracked coordinate, m (the model's stated precision)."""
    return noise.tracking_sigma_m


def velocity_error_sigma(noise: MeasurementNoise, points: int = 1) -> float:
    """Standard deviation of a velocity differentiated from the mean of ``points`` tracked
    points, m/s (white tracking noise through :func:`derivative`'s weights)."""
    dt = 1.0 / noise.frame_rate_hz
    h = max(1, int(round(0.5 * noise.velocity_window_s / dt)))
    i = np.arange(-h, h + 1, dtype=float)
    return noise.tracking_sigma_m / math.sqrt(points) / (math.sqrt(np.sum(i * i)) * dt)
