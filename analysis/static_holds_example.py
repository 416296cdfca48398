"""Write the example static-hold log ``tests/data/irma4u_static_holds8.csv`` (issue 16).

8 simulated holds of IRMA4U, 5 samples each, incremental swivel encoders, load cells and
AHRS (``cdpr_pin.experiments.static_holds``, seed 0); the sidecar names the true l0.
``tests/test_calibration_static_holds.py`` checks that the committed file is what this
writes. Run: ``python analysis/static_holds_example.py``.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import cdpr_pin
from cdpr_pin.experiments.logs import MeasurementLog, write_log
from cdpr_pin.experiments.static_holds import HoldTruth, simulate_static_holds

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"


def example() -> tuple[MeasurementLog, HoldTruth]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the IRMA4U pulley-frame warning (docs/bologna_json.md)
        robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json")
    log, truth = simulate_static_holds(robot, 8, 5, seed=0, swivel="incremental")
    l0 = ", ".join(f"{x:.6f}" for x in truth.initial_lengths)
    note = (f"simulate_static_holds(robot, 8, 5, seed=0, swivel='incremental'); true l0 = "
            f"[{l0}] m, yaw offset {truth.yaw_offset:.6f} rad")  # fmt: skip
    return dataclasses.replace(log, comments=(*log.comments, note)), truth


if __name__ == "__main__":
    log, _ = example()
    print(write_log(DATA / "irma4u_static_holds8.csv", log))
