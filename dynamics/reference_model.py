"""The Pinocchio model of a platform, parsed once per robot structure and given each platform's values.

Writing and parsing a platform's URDF (:func:`dynamics.urdf.urdf_text`) costs about a
millisecond, which a design sweep paid at every new pair of link lengths. Platforms of the
same joint tree differ only in the numbers of :func:`dynamics.urdf.robot_parts`: joint
placements, link inertias and joint limits. So the URDF of the first platform of a
structure is parsed once into a template, and every platform gets a copy of that template
with its own numbers put in. The numbers come from the same parts the URDF is written
from, never from the CasADi model: the Pinocchio reference stays the independent check.

The template is never changed after it is parsed (each platform's model is a deep copy),
so threads may share it; each process parses its own.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from .keyed import Keyed
from .platform import Platform
from .urdf import JointPart, LinkPart, robot_parts, urdf_text

#: Joint the URDF parser makes of the floating base link (it carries the body's inertia).
ROOT_JOINT = "root_joint"
_TEMPLATES = 4


def structure_key(joints: tuple[JointPart, ...]) -> tuple[tuple[str, str, str, str], ...]:
    """What fixes the parsed model's tree: each joint's name, type, parent and child link."""
    return tuple((j.name, j.kind, j.parent, j.child) for j in joints)


def parsed_model(platform: Platform) -> pin.Model:
    """The model Pinocchio parses from the platform's URDF, on a free-flyer base."""
    return pin.buildModelFromXML(urdf_text(platform), pin.JointModelFreeFlyer())


@functools.lru_cache(maxsize=_TEMPLATES)
def _template(keyed: Keyed[Platform]) -> pin.Model:
    # Read only once cached: every caller copies it.
    return parsed_model(keyed.value)


def platform_model(platform: Platform) -> pin.Model:
    """A Pinocchio model of the platform, equal to :func:`parsed_model`'s, without a URDF parse.

    Parameters
    ----------
    platform
        The platform to model.

    Returns
    -------
    pin.Model
        A model of its own (the caller may change it): a copy of the template of the
        platform's structure, with the platform's placements, inertias and limits.
    """
    links, joints = robot_parts(platform)
    model = _template(Keyed(platform, structure_key(joints))).copy()
    set_values(model, links, joints)
    model.name = platform.name
    return model


def set_values(model: pin.Model, links: tuple[LinkPart, ...], joints: tuple[JointPart, ...]) -> None:
    """Put the numbers of a robot's parts into a model parsed from a URDF of the same structure.

    Parameters
    ----------
    model
        A model whose tree is that of ``joints`` (changed in place).
    links, joints
        The parts (:func:`dynamics.urdf.robot_parts`).

    Notes
    -----
    The URDF parser places each joint at its origin in the parent link frame, gives the
    joint the inertia of its child link (the root link's goes to the free flyer) and puts
    the limits of a revolute joint in the position limits. Its link and joint frames sit at
    the joint frame whatever the numbers (no fixed joints), so no frame changes.
    """
    joint_of_link = {j.child: model.getJointId(j.name) for j in joints}
    # The limit vectors are read and written whole (the bindings may hand out copies).
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for joint in joints:
        jid = model.getJointId(joint.name)
        model.jointPlacements[jid] = pin.SE3(pin.rpy.rpyToMatrix(*joint.rpy_rad), np.array(joint.xyz_m))
        if joint.limits_rad is not None:
            idx_q = model.joints[jid].idx_q
            lower[idx_q], upper[idx_q] = joint.limits_rad
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    for link in links:
        jid = joint_of_link.get(link.name, model.getJointId(ROOT_JOINT))
        model.inertias[jid] = pin.Inertia(link.mass_kg, np.array(link.com_m), np.diag(link.principal_kg_m2))
