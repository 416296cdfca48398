"""The Meshcat server process of a :class:`~cdpr_pin.viewer.session.Viewer`.

Started by the viewer (:func:`cdpr_pin.viewer.session.start_server` runs this file in an
isolated interpreter), never by hand. It imports nothing from cdpr_pin (it starts fast and
does not load Pinocchio). It is Meshcat's ZMQ/websocket bridge with three changes:

- the web server listens on ``--host`` only (default 127.0.0.1; Meshcat's own server listens
  on every interface), the ZMQ socket always on 127.0.0.1;
- the served page carries the scene's 2-D HTML overlay (legend, colour bar), set by the
  ``cdpr_overlay`` ZMQ command;
- it exits as soon as its standard input reaches end of file, i.e. when the parent process
  closes the pipe or ends for any reason (SIGINT, SIGTERM, SIGKILL, crash).

It prints ``zmq_url=...`` and ``web_url=...`` on stdout once it listens.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

OVERLAY_COMMAND = b"cdpr_overlay"
WILDCARD_HOSTS = ("", "0.0.0.0", "::")


def _watch_parent() -> None:
    """Exit the process when stdin closes (the parent is gone or closed the viewer)."""
    try:
        while sys.stdin.buffer.read(4096):
            pass
    finally:
        os._exit(0)


def live_index_html(viewer_root: str | Path, overlay: str) -> str:
    """Meshcat's served ``index.html`` with ``overlay`` inserted before ``</body>``."""
    with open(os.path.join(viewer_root, "index.html"), encoding="utf-8") as f:
        page = f.read()
    return page.replace("</body>", f"{overlay}\n</body>", 1)


def make_bridge(host: str, port: int | None) -> Any:
    """Meshcat's ZMQWebSocketBridge listening on ``host`` (web) and 127.0.0.1 (ZMQ)."""
    import warnings

    import tornado.web

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers.zmqserver import (
            VIEWER_ROOT,
            StaticFileHandlerNoCache,
            WebSocketHandler,
            ZMQWebSocketBridge,
        )

    class App(tornado.web.Application):
        def listen(self, port: Any, address: Any = None, **kwargs: Any) -> Any:
            return super().listen(port, address=host, **kwargs)

    class IndexHandler(tornado.web.RequestHandler):
        def initialize(self, bridge: Any) -> None:
            self.bridge = bridge

        def get(self) -> None:
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(live_index_html(VIEWER_ROOT, self.bridge.overlay))

    class Bridge(ZMQWebSocketBridge):
        overlay = ""

        def make_app(self) -> Any:
            static = {"path": VIEWER_ROOT, "default_filename": "index.html"}
            return App(
                [
                    (r"/static/(?:index\.html)?", IndexHandler, {"bridge": self}),
                    (r"/static/(.*)", StaticFileHandlerNoCache, static),
                    (r"/", WebSocketHandler, {"bridge": self}),
                ]
            )

        def handle_zmq(self, frames: Any) -> None:
            if frames[0] == OVERLAY_COMMAND:
                self.overlay = frames[-1].decode("utf-8")
                self.zmq_socket.send(b"ok")
            else:
                super().handle_zmq(frames)

    bridge = Bridge(host="127.0.0.1", port=port)
    shown = socket.gethostname() if host in WILDCARD_HOSTS else host
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    return bridge


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="web server address")
    parser.add_argument("--port", type=int, default=None, help="web port (default: 7000 or next)")
    args = parser.parse_args(argv)
    threading.Thread(target=_watch_parent, daemon=True).start()
    bridge = make_bridge(args.host, args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
