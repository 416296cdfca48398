"""The 2-D HTML overlay of a scene: title, colour bar of the points, key of the colours.

A fixed panel at the top right of the page (below Meshcat's "Open Controls" bar), drawn by
the browser over the 3-D pane, so it stays upright and readable whatever the camera does.
"""

from __future__ import annotations

import base64
import html
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cdpr_pin.viewer.colors import ColorScale


PANEL_STYLE = (
    "position: absolute; top: 34px; right: 10px; z-index: 10; padding: 8px 10px;"
    " background: rgba(255, 255, 255, 0.88); border-radius: 6px;"
    " font: 13px/1.35 sans-serif; color: #222; pointer-events: none; max-width: 190px;"
)


def _swatch(rgb: int, text: str) -> str:
    return (
        f'<div><span style="display: inline-block; width: 22px; height: 4px;'
        f' margin: 0 6px 3px 0; background: #{rgb:06x};"></span>{text}</div>'
    )


def overlay_html(title: str, scale: ColorScale | None = None) -> str:
    """HTML of the panel: ``title``, the colour bar of ``scale`` (a ColorScale) if given,
    and the colour key of the cables and the pulley frames (x_i, y_i, z_i)."""
    from cdpr_pin.viewer.scene import AXIS_RGB, CABLE_RGB

    parts = [f'<div style="font-weight: bold; margin-bottom: 4px;">{html.escape(title)}</div>']
    if scale is not None:
        png = base64.b64encode(scale.legend_png()).decode("ascii")
        parts.append(
            f'<img alt="colour bar" src="data:image/png;base64,{png}"'
            ' style="display: block; width: 150px; height: 340px;">'
        )
    parts.append(_swatch(CABLE_RGB, "cables B<sub>i</sub> A<sub>i</sub>"))
    names = ("x<sub>i</sub>", "y<sub>i</sub>", "z<sub>i</sub> (swivel axis)")
    for rgb, name in zip(AXIS_RGB, names):
        parts.append(_swatch(rgb, f"pulley axis {name}"))
    body = "\n".join(parts)
    return f'<div id="cdpr-overlay" style="{PANEL_STYLE}">\n{body}\n</div>'
