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


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_3d_axis_labels_do_not_overlap_their_tick_labels():
    smap = grid_map(cdpr_pin.thesis_robot())
    fig = figures.fields_figure(smap, ("position", "yaw"), ("a", "b"))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes3d = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(axes3d) == 2
    for ax in axes3d:
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            label, ticks = _drawn_extents(axis, renderer)
            assert len(ticks) >= 3 and label.width > 0
            assert not any(_overlaps(label, t) for t in ticks), axis.label.get_text()


def _drawn_extents(axis, renderer):
    """(label bbox, tick label bboxes) where a 3-D axis draws them (what get_tightbbox uses;
    Axis3D repositions its texts while drawing, so get_window_extent alone is stale)."""
    if not hasattr(axis, "_update_all_positions"):
        pytest.skip("matplotlib's Axis3D internals changed")
    label, ticks = None, []
    for updated in axis._update_all_positions():
        if updated.ticks is not None:
            for boxes in axis._get_ticklabel_bboxes(updated.ticks, renderer):
                ticks.extend(b for b in boxes if b.width > 0)
        if updated.label is not None:
            label = updated.label.get_window_extent(renderer)
    return label, ticks


def _texts(fig):
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text) if t.get_text()]


def test_titles_and_labels_use_mathtext_not_code_notation():
    smap = grid_map(cdpr_pin.thesis_robot()).with_bounds(0.02, np.radians(0.2))
    fig = figures.fields_figure(smap, ("position_error", "yaw_tilt"), ("a", "b"),
                                figures.accuracy_title(smap))  # fmt: skip
    fig.canvas.draw()
    texts = _texts(fig)
    assert any(r"\zeta_{f,\max}" in t for t in texts)
    for text in texts:
        plain = "".join(text.split("$")[::2])  # outside $...$
        for code in ("zeta", "_max", "psi", "sigma", "^{"):
            assert code not in plain, text
    assert any(t.startswith("$x$") for t in texts) and any("slice $y$ = 0 mm" == t for t in texts)
