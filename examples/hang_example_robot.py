"""
Hang a Solo-12 quadruped from four cables
=========================================

The quadruped's URDF (from ``example-robot-data``) is the platform: its leg joints are
locked at a folded configuration (``locked_joints`` in the embedded
``urdf/solo12/pulleys.yaml``, whose ``urdf:`` key reads
``example-robot-data://solo_description/robots/solo12.urdf``), so mass, centre of gravity
and inertia come from the URDF. Anchors are points in ``base_link``. The script prints the
lumped mass properties, then the cable lengths, swivel and tangency angles at the home
pose, the static equilibrium (tensions, roll and pitch) and its natural frequencies.

Run: ``python examples/hang_example_robot.py``
"""

import numpy as np

import cdpr_pin
from cdpr_pin import statics


def main():
    robot = cdpr_pin.embedded_robot("solo12")
    plat = robot.platform
    print(robot)
    print(f"mass {plat.mass:.3f} kg, COG in P {np.round(plat.p_PG * 1e3, 1)} mm")
    print(f"inertia about COG [kg m^2]:\n{np.round(plat.I_G, 5)}")
    ik = robot.inverse_kinematics(robot.home_pose)
    for name, l, s, t in zip(robot.pulleys.names, ik.lengths, ik.swivel, ik.tangency):
        print(
            f"{name:>12}: l = {l * 1e3:8.2f} mm, swivel = {np.degrees(s):8.3f} deg, "
            f"tangency = {np.degrees(t):8.3f} deg"
        )
    eq = statics.inverse_geometrico_static(robot, robot.home_pose[list(robot.controlled)])
    print(f"equilibrium: converged={eq.converged}, stable={eq.stable}")
    print(f"  roll, pitch = {np.degrees(eq.zeta[list(robot.free)]).round(3)} deg")
    print(f"  tensions = {eq.tensions.round(2)} N")
    if eq.converged and eq.stable:
        freqs = statics.natural_frequencies(robot, eq.zeta)
        print(f"  natural frequencies = {np.round(freqs, 3)} Hz")


if __name__ == "__main__":
    main()
