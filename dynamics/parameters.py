"""Names of a platform's quantities, and the ranges a physical platform stays within.

The parameter vector ``p`` that the symbolic model takes lists the body, then per limb
(rear, front) the upper link, the lower link and the wheel, in :data:`PARAMETER_NAMES`
order; every name states its SI unit.
"""

from __future__ import annotations

PROVENANCES = ("published", "estimated", "calibrated")
LIMBS = ("rear", "front")
SEGMENTS = ("upper", "lower")
JOINTS = ("RE", "RS", "FS", "FE")

LINK_FIELDS = ("length_m", "mass_kg", "com_m", "inertia_kg_m2")
WHEEL_FIELDS = ("radius_m", "mass_kg", "inertia_kg_m2")
BODY_FIELDS = (
    "mass_kg",
    "com_x_m",
    "com_z_m",
    "pitch_inertia_kg_m2",
    "rear_shoulder_x_m",
    "front_shoulder_x_m",
    "shoulder_z_m",
)

#: Names of the model parameters, in the order of the parameter vector ``p``.
PARAMETER_NAMES: tuple[str, ...] = (
    *(f"body.{f}" for f in BODY_FIELDS),
    *(
        name
        for limb in LIMBS
        for name in (
            *(f"{limb}.{seg}.{f}" for seg in SEGMENTS for f in LINK_FIELDS),
            *(f"{limb}.wheel.{f}" for f in WHEEL_FIELDS),
        )
    ),
)
PARAMETER_INDEX: dict[str, int] = {name: i for i, name in enumerate(PARAMETER_NAMES)}

#: Suffixes of quantities that must be positive.
POSITIVE_SUFFIXES = ("mass_kg", "inertia_kg_m2", "length_m", "radius_m")

#: Lengths and radii of a physical wheeled robot, m: from a millimetre to ten metres.
LENGTH_RANGE_M = (1e-3, 10.0)
#: Joint limits, degrees: one turn, from -180 to 180.
JOINT_LIMIT_RANGE_DEG = (-180.0, 180.0)
#: How far the body COM and the shoulder axes may lie outside the bounding box of the
#: body outline, m.
COM_OUTSIDE_OUTLINE_M = 0.1
#: Mass of a robot and of each of its parts (a URDF link may also have none), kg.
MASS_RANGE_KG = (1e-3, 1e4)
#: Approach speeds the impact model is meant for, m/s (beyond about 100 m/s a wheeled
#: robot is a projectile and the rigid-contact impact model no longer describes it).
SPEED_LIMIT_M_S = 100.0
#: Slowest approach speed, m/s (slower, the impact's energies vanish into rounding).
SPEED_MIN_M_S = 1e-3
#: Obstacle angles the model is meant for, degrees: a slope of 0 deg is no obstacle, one of
#: 90 deg a wall, and near either end the stability constraints grow without bound (tan).
ANGLE_RANGE_DEG = (0.1, 89.9)
#: A vertical face, degrees: a step, which the 3-D model evaluates (it checks no static
#: stability at an evaluation); the planar model and every optimisation stop at 89.9.
STEP_ANGLE_DEG = 90.0
#: Radius of gyration sqrt(I / m) of every part, m: an inertia outside this range is not
#: a physical part's (and a near-zero one leaves the mass matrix singular in rounding).
GYRATION_RANGE_M = (1e-4, 10.0)
#: Margins of the feasibility constraints, m.
MARGIN_RANGE_M = (0.0, 1.0)

#: How the wheel spins enter the impact: locked (held by the drive, part of A_act) or free.
WHEEL_SPIN_CHOICES = ("locked", "free")
