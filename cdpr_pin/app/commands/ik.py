"""``cdpr ik``: cable lengths, swivel and tangency angles and Jacobians at a pose."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.app.commands import add_robot_arguments, print_json, robot_from_args

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


NAME = "ik"
HELP = "inverse kinematics: lengths, swivel/tangency angles and Jacobians at a pose"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    parser.add_argument(
        "--pose",
        nargs=6,
        type=float,
        metavar=("X", "Y", "Z", "E1", "E2", "E3"),
        help="pose [m, rad] (default: the robot's home pose)",
    )


def run(args: argparse.Namespace) -> int:
    robot = robot_from_args(args)
    zeta = np.array(args.pose) if args.pose is not None else robot.home_pose
    ik, jac = robot.kinematics(zeta)
    payload = {
        "robot": robot.name,
        "orientation": robot.orientation.name,
        "pose": zeta,
        "coordinates": robot.coordinate_names,
        "cables": robot.pulleys.names,
        "lengths": ik.lengths,
        "swivel": ik.swivel,
        "tangency": ik.tangency,
        "J_lengths": jac.lengths,
        "J_swivel": jac.swivel,
        "J_tangency": jac.tangency,
    }
    if args.json:
        print_json(payload)
        return 0
    _print_human(robot, zeta, ik, jac)
    return 0


def _print_human(robot: Robot, zeta: NDArray[np.float64], ik: Any, jac: Any) -> None:
    names = robot.coordinate_names
    print(f"robot {robot.name!r}: {robot.n_cables} cables, orientation {robot.orientation.name}")
    print(
        "pose: "
        + ", ".join(
            f"{n} = {v * 1e3:.1f} mm" if i < 3 else f"{n} = {np.degrees(v):.2f} deg"
            for i, (n, v) in enumerate(zip(names, zeta))
        )
    )
    print(f"{'cable':>10} {'length [mm]':>12} {'swivel [deg]':>13} {'tangency [deg]':>15}")
    for k, name in enumerate(robot.pulleys.names):
        print(
            f"{name:>10} {ik.lengths[k] * 1e3:12.2f} {np.degrees(ik.swivel[k]):13.3f} "
            f"{np.degrees(ik.tangency[k]):15.3f}"
        )
    header = "".join(f"{n:>11}" for n in names)
    for label, J in (
        ("J_lengths [m/unit]", jac.lengths),
        ("J_swivel [rad/unit]", jac.swivel),
        ("J_tangency [rad/unit]", jac.tangency),
    ):
        print(f"\n{label} (d/d zeta, columns: {', '.join(names)})")
        print(f"{'':>10}{header}")
        for k, name in enumerate(robot.pulleys.names):
            print(f"{name:>10}" + "".join(f"{x:11.5f}" for x in J[k]))
