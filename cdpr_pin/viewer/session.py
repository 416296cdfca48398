"""A headless Meshcat session: the zmq + web server on localhost, standalone HTML export.

``meshcat.Visualizer()`` starts ``meshcat.servers.zmqserver`` as a subprocess (web page on
``http://127.0.0.1:7000/static/`` or the next free port). :class:`Viewer` owns that process and
kills it in :meth:`Viewer.close` (also on garbage collection / ``with`` exit).
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from pathlib import Path

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.viewer import scene
from cdpr_pin.viewer.colors import ColorScale


def _import_meshcat():
    """meshcat, importing pyzmq's deprecated ``zmq.eventloop.ioloop`` without a warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated", DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver

    return meshcat


class Viewer:
    """A meshcat visualizer with its own server process (headless: no browser is opened)."""

    def __init__(self, zmq_url: str | None = None):
        meshcat = _import_meshcat()
        # meshcat prints the URL on stdout; keep stdout clean for --json output
        with contextlib.redirect_stdout(sys.stderr):
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._closed = False

    @property
    def url(self) -> str:
        """URL of the served page (localhost)."""
        return self.vis.url()

    @property
    def server_process(self):
        return self.vis.window.server_proc

    def static_html(self) -> str:
        """The scene as one standalone HTML page (three.js and the scene inlined)."""
        return self.vis.static_html()

    def save_html(self, path) -> Path:
        path = Path(path)
        path.write_text(self.static_html(), encoding="utf-8")
        return path

    def close(self) -> None:
        """Close the zmq socket and kill the server process (idempotent)."""
        if self._closed:
            return
        self._closed = True
        window = self.vis.window
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        proc = window.server_proc
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()


def show(
    robot,
    zeta,
    points=None,
    values=None,
    label: str = "",
    cmap: str = "viridis",
    scale: ColorScale | None = None,
    viewer: Viewer | None = None,
    point_size: float = 0.035,
) -> Viewer:
    """Draw the robot at pose ``zeta`` and optional points coloured by ``values``.

    Parameters
    ----------
    robot : Robot
    zeta : array_like (6,)
        Platform pose [m, rad] (robot parametrization).
    points : array_like (N, 3), optional
        Workspace points [m]; ``values`` (N,) colours them (NaN drawn grey) on ``scale``
        (default: the range of the finite values) with a colour-bar legend titled ``label``.
    viewer : Viewer, optional
        Reuse a session; a new headless server is started otherwise.

    Returns
    -------
    Viewer
        The session (``.url``, ``.save_html(path)``, ``.close()``).
    """
    if (points is None) != (values is None):
        raise ConfigurationError("give both points and values, or neither")
    viewer = viewer or Viewer()
    vis = viewer.vis
    scene.draw_platform(vis, robot, zeta)
    scene.draw_cables(vis, robot, zeta)
    scene.draw_pulleys(vis, robot, zeta)
    lo, hi = scene.scene_bounds(robot, zeta, points)
    if points is not None:
        scale = scale or ColorScale.of(values, label, cmap)
        scene.draw_points(vis, points, values, scale, size=point_size)
        height = 0.6 * float(hi[2] - lo[2]) or 1.0
        centre = np.array(
            [hi[0] + 0.25 + 0.2 * height, 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])]
        )
        scene.draw_legend(vis, scale, centre, height)
        hi = np.maximum(hi, centre + 0.2 * height)
    scene.set_camera(vis, lo, hi)
    return viewer


def export_html(robot, zeta, path, points=None, values=None, label: str = "", **kwargs) -> Path:
    """Standalone HTML of :func:`show` written to ``path`` (the server is closed afterwards)."""
    with Viewer() as viewer:
        show(robot, zeta, points, values, label, viewer=viewer, **kwargs)
        return viewer.save_html(path)
