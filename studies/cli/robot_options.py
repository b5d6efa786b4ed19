"""``--robot`` of every subcommand: the 3-D options of a command that takes any robot card,
and the one-line refusal of a command that cannot apply to another robot than the thesis
platform, or to any single robot, naming the robot and why (argparse: exit 2).

Declared with the standard library only, as :mod:`studies.cli.commands` is.
"""

from __future__ import annotations

import argparse

#: The commands that take any robot card, named in a refusal.
ANY_ROBOT = ("evaluate, optimise, sweep, design and benchmark take any robot card, simulate, mjcf, validate and "
             "schedule-study any that rests on its wheels")
#: Why a command computed from the thesis's published data takes no other robot.
PUBLISHED = "works from the thesis's published measurements of its own platform, and robot {robot} has none"


def add_thesis_robot_option(parser: argparse.ArgumentParser, command: str, why: str = PUBLISHED) -> None:
    """``--robot``, which ``command`` accepts only as the thesis platform: any other robot
    is refused in one line (exit 2) saying ``why`` (``{robot}``: the robot given)."""
    def thesis_only(text: str) -> str:
        if text != "thesis_platform":
            raise argparse.ArgumentTypeError(f"{command} {why.format(robot=repr(text[:60]))}; {ANY_ROBOT}")
        return text

    parser.add_argument("--robot", type=thesis_only, help="only thesis_platform (another robot is refused)")


def refuse_robot_option(parser: argparse.ArgumentParser, command: str, why: str) -> None:
    """``--robot``, which ``command`` refuses for every robot in one line (exit 2): it is a
    fixed study of named robots (``why``)."""
    def refused(text: str) -> str:
        raise argparse.ArgumentTypeError(f"{command} takes no robot {text[:60]!r}: {why}; {ANY_ROBOT}")

    parser.add_argument("--robot", type=refused, help=f"not taken: {why}")


def add_robot_options(parser: argparse.ArgumentParser, optimise: bool = False) -> None:
    """Add the 3-D options to an ``evaluate`` or ``optimise`` parser."""
    parser.add_argument("--robot", help="robot card TOML file or built-in name (thesis_platform, rocker_bogie, "
                                        "upkie); default: the thesis platform, its planar model when the case is "
                                        "symmetric")
    parser.add_argument("--yaw", type=float, default=0.0, help="yaw of the slope's fall line from the travel "
                                                               "direction, degrees, positive to the left (default 0)")
    parser.add_argument("--side", choices=("both", "left", "right"), default="both",
                        help="the slope lies under the left or right wheels only, or both (default)")
    parser.add_argument("--passive", help="joints free at impact, comma-separated (e.g. differential_left)")
    parser.add_argument("--locked", help="joints locked at impact, comma-separated")
    if optimise:
        parser.add_argument("--asymmetric", action="store_true",
                            help="let left and right joints differ even on a symmetric slope")
