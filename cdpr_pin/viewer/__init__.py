"""Meshcat view of a cable robot and of workspace maps: in-memory scenes exported as
standalone HTML (no server), and a served viewer on 127.0.0.1 (see docs/sensitivity.md)."""

from cdpr_pin.viewer.colors import ColorScale
from cdpr_pin.viewer.recorder import SceneRecorder
from cdpr_pin.viewer.session import Viewer, ViewerError, draw, export_html, serve, show

__all__ = [
    "ColorScale",
    "SceneRecorder",
    "Viewer",
    "ViewerError",
    "draw",
    "export_html",
    "serve",
    "show",
]
