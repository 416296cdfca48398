"""Issue 16: DK errors against Vicon over time on the real IRMA4U FreeMotion02 log, per sample
and smoothed (docs/figures/dk_real_errors.png, shown in docs/direct_kinematics.md).

Per sample: :func:`cdpr_pin.dk.direct_kinematics_series` (lengths + swivel + roll/pitch,
fixed roll/pitch, default sd). Smoothed: :func:`cdpr_pin.dk.direct_kinematics_smooth` with its
defaults given what the robot logs (the inclinometer's yaw as a drifting heading, the load
cells): the drifting roll/pitch bias and the compliance are then estimated automatically
(the Vicon-fitted compliance is not used), and the 2-sd band allows for correlated errors.

Data: ``$CDPR_REAL_DATA`` (default ``/work/shared/data/irma4u_freemotion02``, see its README).
Usage: ``python analysis/dk_smoother_real.py``; ``--test-data`` writes
``tests/data/freemotion02_swing4_vicon.csv`` instead: the Vicon pose and the inclinometer's
raw yaw at the rows of ``tests/data/freemotion02_swing4.csv`` (every 4th row).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import cdpr_pin
from cdpr_pin.dk import direct_kinematics_series, direct_kinematics_smooth

DATA = Path(os.environ.get("CDPR_REAL_DATA", "/work/shared/data/irma4u_freemotion02"))
OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "dk_real_errors.png"
SWING4 = Path(__file__).resolve().parents[1] / "tests" / "data" / "freemotion02_swing4_vicon.csv"


def errors(zeta, truth):
    """(N, 6) errors [mm, deg], angles wrapped."""
    e = zeta - truth
    e[:, 3:] = (e[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    return e * np.array([1e3] * 3 + [np.degrees(1.0)] * 3)


def main() -> None:
    rows = np.loadtxt(DATA / "freemotion02.csv", delimiter=",", comments="#", skiprows=9)
    npz = np.load(DATA / "freemotion02_vicon.npz")
    robot = cdpr_pin.load_grab_json(DATA / "robot.json", far_side_wrap=True)
    meas = {"swivel": rows[:, 2:6], "lengths": rows[:, 6:10], "roll_pitch": rows[:, 10:12]}
    t, truth, segment = npz["t"], npz["zeta"], rows[:, 1].astype(int)
    per = direct_kinematics_series(robot, truth[0], **meas, segment=segment)
    sm = direct_kinematics_smooth(robot, truth[0], **meas, t=t, segment=segment,
                                  heading=npz["yaw_inclinometer_raw"],
                                  tensions=npz["tau"])  # fmt: skip
    e0, e1 = errors(per.zeta_rpy, truth), errors(sm.zeta_rpy, truth)
    sd = sm.std * np.array([1e3] * 3 + [np.degrees(1.0)] * 3)
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    panels = [("position error [mm]", np.linalg.norm(e0[:, :3], axis=1),
               np.linalg.norm(e1[:, :3], axis=1), None),
              ("y error [mm]", e0[:, 1], e1[:, 1], sd[:, 1]),
              ("roll error [deg]", e0[:, 3], e1[:, 3], sd[:, 3]),
              ("yaw error [deg]", e0[:, 5], e1[:, 5], sd[:, 5])]  # fmt: skip
    for ax, (label, a, b, s) in zip(axes, panels):
        ax.plot(
            t, a, lw=0.5, color="0.6", label=f"per sample (median |e| {np.median(np.abs(a)):.2f})"
        )
        ax.plot(t, b, lw=0.7, color="C0", label=f"smoothed (median |e| {np.median(np.abs(b)):.2f})")
        if s is not None:
            ax.fill_between(t, -2 * s, 2 * s, color="C1", alpha=0.3, lw=0, label="smoothed 2 sd")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[0].set_ylim(0, np.percentile(np.linalg.norm(e0[:, :3], axis=1), 99.5))
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("IRMA4U FreeMotion02: DK against Vicon (lengths + swivel + roll/pitch; smoothed, "
                 "defaults: + inclinometer yaw, load cells)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}; compliance [mm/100 N] {np.round(1e5 * sm.compliance, 2)}; {sm.choices}")


def write_test_data() -> None:
    """The truth of the swing4 excerpt (module doc)."""
    npz = np.load(DATA / "freemotion02_vicon.npz")
    rows = np.arange(0, len(npz["t"]), 4)
    table = np.column_stack([npz["t"][rows], npz["zeta"][rows], npz["yaw_inclinometer_raw"][rows]])
    header = ("IRMA4U FreeMotion02 (University of Bologna, public repository "
              "fzoffoli/UACDPR_SelfCalibration): every 4th row, the rows of "
              "freemotion02_swing4.csv\n"
              "x..yaw_vicon: the Vicon pose (RPY, robot frame = Vicon frame) [m, rad]; "
              "yaw_inclinometer: the inclinometer's raw yaw (any zero) [rad]\n"
              "written by python analysis/dk_smoother_real.py --test-data\n"
              "t,x_vicon,y_vicon,z_vicon,roll_vicon,pitch_vicon,yaw_vicon,"
              "yaw_inclinometer")  # fmt: skip
    np.savetxt(SWING4, table, delimiter=",", header=header, fmt="%.9f")
    print(f"wrote {SWING4} ({len(rows)} rows)")


if __name__ == "__main__":
    import sys

    write_test_data() if "--test-data" in sys.argv[1:] else main()
