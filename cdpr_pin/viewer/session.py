"""Meshcat sessions: an in-memory scene (HTML export, no server) and a served viewer.

- :func:`draw` draws a robot (and optional coloured workspace points) into a
  :class:`~cdpr_pin.viewer.recorder.SceneRecorder`; :func:`export_html` writes it as one
  standalone page. Neither starts a server or opens a socket.
- :class:`Viewer` starts one Meshcat server process (:mod:`cdpr_pin.viewer.server`), bound
  to ``host`` (default 127.0.0.1), prints "You can open the visualizer by visiting the
  following URL:" once, on stderr, and ends the process in :meth:`Viewer.close`. The server
  also exits by itself when this process ends, whatever the cause (it watches the pipe of
  its standard input), so SIGINT, SIGTERM or a crash never leave it running.
- :func:`serve` serves a scene until Ctrl-C, SIGTERM or a time limit (the CLI's ``--view``).
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.viewer import camera, overlay, scene
from cdpr_pin.viewer.colors import ColorScale
from cdpr_pin.viewer.recorder import SceneRecorder, import_meshcat
from cdpr_pin.viewer.server import OVERLAY_COMMAND

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


DEFAULT_HOST = "127.0.0.1"
START_TIMEOUT = 60.0  # [s] for the server process to report its URLs (loaded machines)
SERVER_FILE = str(Path(__file__).with_name("server.py"))


class ViewerError(CdprError):
    """The Meshcat server could not be started or reached."""


def _visualizer(window: Any) -> Any:
    import_meshcat()
    import meshcat

    return meshcat.Visualizer(window=window)


class _Stop(Exception):
    """Raised by the SIGTERM handler of :meth:`Viewer.wait`."""


class _LiveWindow:
    """A meshcat window that sends every command to the server and to a local recorder."""

    def __init__(self, zmq_url: str, recorder: SceneRecorder) -> None:
        import zmq

        self.recorder = recorder
        self.context: Any = zmq.Context.instance()
        self.socket = self.context.socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.RCVTIMEO, int(START_TIMEOUT * 1000))
        self.socket.connect(zmq_url)

    def _request(self, frames: Any) -> bytes:
        import zmq

        try:
            self.socket.send_multipart(frames)
            return self.socket.recv()
        except zmq.ZMQError as exc:
            raise ViewerError(f"the Meshcat server does not answer: {exc}") from exc

    def send(self, command: Any) -> None:
        import umsgpack

        data = command.lower()
        self.send_packed(data["type"], data["path"], umsgpack.packb(data))

    def send_packed(self, kind: str, path: str, packed: bytes) -> None:
        self.recorder.send_packed(kind, path, packed)
        self._request([kind.encode(), path.encode(), packed])

    def set_overlay(self, html: str) -> None:
        self.recorder.overlay = html
        self._request([OVERLAY_COMMAND, b"", html.encode("utf-8")])

    def get_scene(self) -> str:
        return self.recorder.html()

    def close(self) -> None:
        self.socket.close(linger=0)


def _kill(proc: Any, *files: Any) -> None:
    proc.kill()
    proc.wait()
    for f in (proc.stdin, proc.stdout, *files):
        f.close()


def _read_urls(fd: int, deadline: float) -> dict:
    """``{"zmq_url": ..., "web_url": ...}`` from the server's first stdout lines (unbuffered
    reads, so that no line waits in a buffer while ``select`` waits on the pipe)."""
    urls: dict[str, str] = {}
    buffer = b""
    while len(urls) < 2:
        if b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            key, _, value = line.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            continue
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
            break  # nothing within the time limit
        chunk = os.read(fd, 4096)
        if not chunk:
            break  # the server exited
        buffer += chunk
    return urls


def start_server(
    host: str = DEFAULT_HOST, port: int | None = None
) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start the server process; returns ``(process, zmq_url, web_url)``.

    The server file runs in an isolated interpreter (``-I``: no current directory, user site
    or PYTHON* variables on its path) and reads its standard input until end of file.
    """
    args = ["--host", host] + ([] if port is None else ["--port", str(int(port))])
    code = f"import runpy, sys; sys.argv = {[SERVER_FILE, *args]!r}; " + (
        f"runpy.run_path({SERVER_FILE!r}, run_name='__main__')"
    )
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-I", "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=log,
        start_new_session=True,
    )
    urls = _read_urls(proc.stdout.fileno(), time.monotonic() + START_TIMEOUT)  # type: ignore[union-attr]
    if len(urls) < 2:
        log.seek(0)
        detail = log.read().decode("utf-8", "replace").strip().splitlines()[-3:]
        _kill(proc, log)
        raise ViewerError(f"the Meshcat server did not start on {host}: {' / '.join(detail)}")
    log.close()
    return proc, urls["zmq_url"], urls["web_url"]


class Viewer:
    """A Meshcat viewer served by its own server process (headless: no browser is opened).

    Parameters
    ----------
    host : str
        Address the web page is served on (default 127.0.0.1: this machine only; "0.0.0.0"
        for every interface).
    port : int, optional
        Web port (default: 7000 or the next free one).
    announce : bool
        Print "You can open the visualizer by visiting the following URL:" and the URL on
        stderr (once, here).
    """

    def __init__(
        self, host: str = DEFAULT_HOST, port: int | None = None, announce: bool = True
    ) -> None:
        self.recorder = SceneRecorder()
        self._proc, zmq_url, self._url = start_server(host, port)
        self._closed = False
        self.window = _LiveWindow(zmq_url, self.recorder)
        self.vis = _visualizer(self.window)
        if announce:
            sys.stderr.write(
                f"You can open the visualizer by visiting the following URL:\n{self._url}\n"
            )
            sys.stderr.flush()

    @property
    def url(self) -> str:
        """URL of the served page."""
        return self._url

    @property
    def server_process(self) -> subprocess.Popen:
        return self._proc

    def set_overlay(self, html: str) -> None:
        """2-D HTML drawn over the 3-D pane (served page and saved HTML)."""
        self.window.set_overlay(html)

    def display(self, recorder: SceneRecorder) -> None:
        """Serve an in-memory scene (e.g. from :func:`draw`) as it is."""
        import umsgpack

        for blob in recorder.packed_commands():
            data = umsgpack.unpackb(blob)
            self.window.send_packed(data["type"], data["path"], blob)
        self.set_overlay(recorder.overlay)

    def wait(self, seconds: float | None = None) -> None:
        """Block until Ctrl-C, SIGTERM or ``seconds`` [s], then close the viewer."""

        def stop(signum: int, frame: Any) -> None:
            raise _Stop

        deadline = None if seconds is None else time.monotonic() + seconds
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, stop) if main else None
        try:
            with contextlib.suppress(KeyboardInterrupt, _Stop):
                while deadline is None or time.monotonic() < deadline:
                    time.sleep(0.05)
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)
            self.close()

    def static_html(self) -> str:
        """The scene as one standalone HTML page (three.js, scene and overlay inlined)."""
        return self.recorder.html()

    def save_html(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.static_html(), encoding="utf-8")
        return path

    def close(self) -> None:
        """Close the socket and end the server process (idempotent)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self.window.close()
        proc = self._proc
        with contextlib.suppress(Exception):
            proc.stdin.close()  # type: ignore[union-attr]  # the server exits on end of file
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        if proc.stdout is not None:
            proc.stdout.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def draw(
    robot: Robot,
    zeta: ArrayLike,
    points: NDArray[np.float64] | None = None,
    values: NDArray[np.float64] | None = None,
    label: str = "",
    cmap: str = "viridis",
    scale: ColorScale | None = None,
    target: Viewer | SceneRecorder | None = None,
    point_size: float = 0.03,
    title: str | None = None,
) -> Viewer | SceneRecorder:
    """Draw the robot at pose ``zeta`` and optional points coloured by ``values``.

    Parameters
    ----------
    robot : Robot
    zeta : array_like (6,)
        Platform pose [m, rad] (robot parametrization).
    points : array_like (N, 3), optional
        Workspace points [m]; ``values`` (N,) colours them (NaN drawn grey) on ``scale``
        (default: the range of the finite values); the colour bar, titled ``label``
        (matplotlib mathtext allowed), is a 2-D HTML overlay.
    target : Viewer or SceneRecorder, optional
        Where to draw; a new in-memory :class:`SceneRecorder` by default (no server).
    title : str, optional
        Overlay heading (default: the robot name).

    Returns
    -------
    Viewer or SceneRecorder
        ``target``; ``.html()`` / ``.static_html()`` give the standalone page.
    """
    if (points is None) != (values is None):
        raise ConfigurationError("give both points and values, or neither")
    target = SceneRecorder() if target is None else target
    vis = target.vis if isinstance(target, Viewer) else _visualizer(target)
    scene.draw_platform(vis, robot, zeta)
    scene.draw_cables(vis, robot, zeta)
    scene.draw_pulleys(vis, robot, zeta)
    scene.draw_pulley_frames(vis, robot)
    if points is not None:
        scale = scale or ColorScale.of(values, label, cmap)  # type: ignore[arg-type]
        scene.draw_points(vis, points, values, scale, size=point_size)  # type: ignore[arg-type]
    else:
        scale = None
        vis[f"{scene.ROOT}/points"].delete()
    view = camera.fit(scene.key_points(robot, zeta, points), legend=scale is not None)
    camera.apply(vis, view)
    html = overlay.overlay_html(title or robot.name, scale)
    if isinstance(target, Viewer):
        target.set_overlay(html)
    else:
        target.overlay = html
    return target


def show(
    robot: Robot,
    zeta: ArrayLike,
    points: NDArray[np.float64] | None = None,
    values: NDArray[np.float64] | None = None,
    label: str = "",
    viewer: Viewer | None = None,
    host: str = DEFAULT_HOST,
    **kwargs: Any,
) -> Viewer:
    """:func:`draw` into a served :class:`Viewer` (a new one on ``host`` if none is given)."""
    viewer = viewer if viewer is not None else Viewer(host)
    draw(robot, zeta, points, values, label, target=viewer, **kwargs)
    return viewer


def export_html(
    robot: Robot,
    zeta: ArrayLike,
    path: str | Path,
    points: NDArray[np.float64] | None = None,
    values: NDArray[np.float64] | None = None,
    label: str = "",
    **kwargs: Any,
) -> Path:
    """Standalone HTML of :func:`draw` written to ``path`` (no server is started)."""
    recorder = draw(robot, zeta, points, values, label, **kwargs)
    path = Path(path)
    path.write_text(recorder.html(), encoding="utf-8")  # type: ignore[union-attr]
    return path


def serve(
    recorder: SceneRecorder,
    host: str = DEFAULT_HOST,
    port: int | None = None,
    seconds: float | None = None,
) -> str:
    """Serve ``recorder``'s scene until Ctrl-C, SIGTERM or ``seconds``; returns the URL.

    One server is started (its URL printed once, on stderr) and ended before returning.
    """
    with Viewer(host, port) as viewer:
        viewer.display(recorder)
        viewer.wait(seconds)
        return viewer.url
