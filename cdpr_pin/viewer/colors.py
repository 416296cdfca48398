"""Colour scale of a scalar field: per-point RGB and a colour-bar legend image (PNG)."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import ConfigurationError


@dataclass(frozen=True)
class ColorScale:
    """Linear map ``[vmin, vmax] -> colormap``; NaN values get ``nan_rgb``."""

    vmin: float
    vmax: float
    cmap: str = "viridis"
    label: str = ""
    nan_rgb: tuple = (0.6, 0.6, 0.6)

    @classmethod
    def of(cls, values: ArrayLike, label: str = "", cmap: str = "viridis") -> ColorScale:
        """Scale spanning the finite values (a constant field gets a unit-wide range)."""
        finite = np.asarray(values, dtype=float)
        finite = finite[np.isfinite(finite)]
        if finite.size == 0:
            raise ConfigurationError("no finite value to colour")
        lo, hi = float(finite.min()), float(finite.max())
        if hi <= lo:
            lo, hi = lo - 0.5, hi + 0.5
        return cls(lo, hi, cmap, label)

    def normalized(self, values: ArrayLike) -> np.ndarray:
        return np.clip(
            (np.asarray(values, dtype=float) - self.vmin) / (self.vmax - self.vmin), 0, 1
        )

    def rgb(self, values: ArrayLike) -> np.ndarray:
        """(N, 3) RGB in [0, 1]."""
        from matplotlib import colormaps

        values = np.asarray(values, dtype=float)
        out = colormaps[self.cmap](self.normalized(values))[:, :3]
        out[~np.isfinite(values)] = self.nan_rgb
        return out

    def legend_png(self, width_px: int = 150, height_px: int = 340) -> bytes:
        """A vertical colour bar with ticks and the label (matplotlib mathtext), PNG bytes."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        dpi = 100
        fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
        fig.patch.set_alpha(0.0)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0.08, 0.04, 0.16, 0.92))
        bar = fig.colorbar(ScalarMappable(Normalize(self.vmin, self.vmax), self.cmap), cax=ax)
        bar.set_label(self.label, fontsize=12)
        bar.ax.tick_params(labelsize=10)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=dpi, transparent=True)
        return buffer.getvalue()
