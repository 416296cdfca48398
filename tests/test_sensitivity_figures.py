"""Figures 4.1-4.5 from a small map; report units."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.sensitivity import figures, units


def grid_map(robot, measured="lengths"):
    x, y, z = np.meshgrid(np.linspace(-0.8, 0.8, 5), np.linspace(-0.4, 0.4, 3),
                          np.linspace(-1.4, -0.6, 4), indexing="ij")  # fmt: skip
    zeta = np.zeros((x.size, 6))
    zeta[:, 0], zeta[:, 1], zeta[:, 2] = x.ravel(), y.ravel(), z.ravel()
    return sensitivity.sensitivity_map(robot, zeta, measured)


def test_thesis_figures_are_written(tmp_path):
    smap = grid_map(cdpr_pin.thesis_robot())
    paths = figures.thesis_figures(smap, tmp_path)
    assert sorted(paths) == ["4.1", "4.2", "4.3", "4.4", "4.5"]
    for path in paths.values():
        assert path.read_bytes().startswith(b"\x89PNG")
    assert paths["4.3"].name == "fig4_3_accuracy_20mm.png"


def test_slice_mask_picks_the_middle_plane():
    pts = np.array([[0, -1.0, 0], [0, 0.0, 0], [1, 0.0, 1], [0, 1.0, 0]])
    np.testing.assert_array_equal(figures.slice_mask(pts), [False, True, True, False])
    np.testing.assert_array_equal(figures.slice_mask(pts, value=0.9), [False, False, False, True])


def test_figures_refuse_unsuitable_maps(tmp_path):
    offset = cdpr_pin.embedded_robot("offset")
    swivel = grid_map(offset, "swivel")  # all singular: vertical swivel axes
    with pytest.raises(ConfigurationError):
        figures.plot_fields(swivel, ("position",), ("x",), tmp_path / "x.png")
    with pytest.raises(ConfigurationError):
        figures.thesis_figures(swivel, tmp_path)


def test_report_units():
    assert units.to_report("lengths", "yaw", np.radians(1.0) / 1e-3) == pytest.approx(1.0)
    assert units.to_report("lengths", "position_tilt", 1e-3 / np.radians(1.0)) == pytest.approx(1.0)
    assert units.to_report("swivel", "position", 1e-3 / np.radians(1.0)) == pytest.approx(1.0)
    assert units.to_report("lengths", "position_error", 0.04) == pytest.approx(40.0)
    assert units.report_unit("lengths", "yaw") == "deg/mm"
    assert "[mm/deg]" in units.label("swivel", "position")
