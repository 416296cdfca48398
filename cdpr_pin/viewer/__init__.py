"""Meshcat view of a cable robot and of workspace maps (headless server, HTML export)."""

from cdpr_pin.viewer.colors import ColorScale
from cdpr_pin.viewer.session import Viewer, export_html, show

__all__ = ["ColorScale", "Viewer", "export_html", "show"]
