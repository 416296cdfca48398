"""Sensitivity maps: the vectorized batch equals the per-point loop; I/O; workspace input."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import random_poses

from cdpr_pin import sensitivity
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.sensitivity.maps import FIELDS


@pytest.mark.parametrize("measured", ["lengths", "swivel"])
def test_map_equals_per_point_loop(robot_rpy, rng, measured):
    zetas = random_poses(robot_rpy, rng, 25)
    smap = sensitivity.sensitivity_map(
        robot_rpy, zetas, measured=measured, measurement_bound=0.01, tilt_bound=0.003
    )
    assert len(smap) == 25
    for k, zeta in enumerate(zetas):
        if measured == "swivel" and robot_rpy.name == "offset":
            assert smap.singular[k] and np.isnan(smap.position[k])
            continue
        idx = sensitivity.indices(robot_rpy, zeta, measured)
        for name, value in idx.as_dict().items():
            assert getattr(smap, name)[k] == pytest.approx(value, rel=1e-9, abs=1e-14)
        pos, yaw = sensitivity.max_errors(
            robot_rpy, zeta, measured, measurement_bound=0.01, tilt_bound=0.003
        )
        assert smap.position_error[k] == pytest.approx(pos, rel=1e-9)
        assert smap.yaw_error[k] == pytest.approx(yaw, rel=1e-9)


def test_chunks_and_progress(robot_rpy, rng, monkeypatch):
    monkeypatch.setattr(sensitivity.maps, "CHUNK", 7)
    zetas = random_poses(robot_rpy, rng, 30)
    calls = []
    chunked = sensitivity.sensitivity_map(robot_rpy, zetas, progress=lambda s, t: calls.append(s))
    monkeypatch.setattr(sensitivity.maps, "CHUNK", 4096)
    whole = sensitivity.sensitivity_map(robot_rpy, zetas)
    assert calls == [7, 14, 21, 28, 30]
    np.testing.assert_allclose(chunked.position, whole.position, rtol=1e-12)


def test_workspace_input_keeps_feasible_points(robot_rpy, rng):
    zetas = random_poses(robot_rpy, rng, 10)
    feasible = np.arange(10) % 3 != 0
    stable = np.arange(10) % 2 == 0
    ws = SimpleNamespace(zeta=zetas, feasible=feasible, stable=stable, tensions=None)
    smap = sensitivity.sensitivity_map(robot_rpy, ws)
    np.testing.assert_array_equal(smap.zeta, zetas[feasible])
    np.testing.assert_array_equal(smap.stable, stable[feasible])
    only_stable = sensitivity.sensitivity_map(robot_rpy, ws, require_stable=True)
    np.testing.assert_array_equal(only_stable.zeta, zetas[feasible & stable])
    with pytest.raises(ConfigurationError):
        sensitivity.sensitivity_map(
            robot_rpy, SimpleNamespace(zeta=zetas, feasible=~feasible & False)
        )


def test_with_bounds_and_ranges(robot_rpy, rng):
    smap = sensitivity.sensitivity_map(robot_rpy, random_poses(robot_rpy, rng, 12))
    assert np.all(smap.position_error == 0.0)
    acc = smap.with_bounds(0.02, np.radians(0.2))
    np.testing.assert_allclose(
        acc.position_error, smap.position * 0.02 + smap.position_tilt * np.radians(0.2)
    )
    lo, hi = acc.ranges()["position"]
    assert lo == smap.position.min() and hi == smap.position.max()
    with pytest.raises(ConfigurationError):
        smap.values("tension")


def test_csv_and_npz_round_trip(robot_rpy, rng, tmp_path):
    smap = sensitivity.sensitivity_map(
        robot_rpy, random_poses(robot_rpy, rng, 5), measurement_bound=0.01
    )
    data = np.load(smap.to_npz(tmp_path / "map.npz"))
    for name in FIELDS:
        np.testing.assert_array_equal(data[name], smap.values(name))
    assert str(data["measured"]) == "lengths"
    with smap.to_csv(tmp_path / "map.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert "position_m_per_m" in rows[0] and "position_error_m" in rows[0]
    assert len(rows) == 6
    meta = json.loads((tmp_path / "map.meta.json").read_text())
    assert meta["metadata"]["measured"] == "lengths" and meta["rows"] == 5
    col = rows[0].index("position_m_per_m")
    np.testing.assert_allclose([float(r[col]) for r in rows[1:]], smap.position, rtol=1e-15)


def test_bad_measured_is_rejected(robot_rpy):
    with pytest.raises(ConfigurationError):
        sensitivity.sensitivity_map(robot_rpy, [robot_rpy.home_pose], measured="lengthz")
    with pytest.raises(ConfigurationError):
        sensitivity.sensitivity_map(robot_rpy, np.zeros((3, 5)))


def test_map_over_the_static_workspace():
    """Wired to cdpr_pin.statics: equilibrium tilt off-centre, thesis-range values at centre."""
    import cdpr_pin
    from cdpr_pin import statics

    robot = cdpr_pin.thesis_robot()
    grid = statics.workspace_grid(robot, shape=(5, 3, 3, 1))
    ws = statics.static_workspace(robot, grid)
    smap = sensitivity.sensitivity_map(robot, ws, measurement_bound=0.02)
    assert len(smap) == ws.feasible.sum() > 0
    off_centre = np.abs(smap.zeta[:, 0]) > 0.5
    assert np.all(np.abs(smap.zeta_rpy[off_centre, 3:5]).max(axis=1) > np.radians(1.0))
    centre = np.argmin(np.linalg.norm(smap.zeta[:, :3] - [0.0, 0.0, -1.0], axis=1))
    assert 1.78 <= smap.position[centre] <= 6.19
    assert smap.position_error[centre] == pytest.approx(0.02 * smap.position[centre])
