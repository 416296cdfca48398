"""
Quick start: cable variables and Jacobians
==========================================

Loads the embedded 4-cable robot of the thesis (Tables 3.1, 3.2), evaluates the inverse
kinematics (lengths, Eq. 2.23; swivel angles, Eq. 2.10; tangency angles, Eq. 2.18) and the
proper Jacobians (Eqs. 2.51-2.53), and checks one Jacobian against finite differences.

Run: ``python examples/quickstart.py``
"""

import numpy as np

import cdpr_pin


def main():
    robot = cdpr_pin.thesis_robot(orientation="rpy")
    zeta = np.array([0.1, 0.05, -1.0, 0.02, -0.03, 0.1])  # [m, m, m, rad, rad, rad]
    ik, jac = robot.kinematics(zeta)
    print(robot)
    print("lengths [mm]:", np.round(ik.lengths * 1e3, 2))
    print("swivel [deg]:", np.round(np.degrees(ik.swivel), 3))
    print("tangency [deg]:", np.round(np.degrees(ik.tangency), 3))
    h = 1e-6
    zeta_dot = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # pure yaw rate
    fd = (
        robot.inverse_kinematics(zeta + h * zeta_dot).lengths
        - robot.inverse_kinematics(zeta - h * zeta_dot).lengths
    ) / (2 * h)
    print("dl/dyaw, Jacobian [m/rad]:", np.round(jac.lengths @ zeta_dot, 6))
    print("dl/dyaw, finite diff.    :", np.round(fd, 6))
    split = robot.free_controlled(zeta)
    print(
        "free coordinates:",
        [robot.coordinate_names[i] for i in robot.free],
        f"(cond J_c = {split.condition:.1f})",
    )


if __name__ == "__main__":
    main()
