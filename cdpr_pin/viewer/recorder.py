"""A Meshcat scene kept in memory (no server, no socket) and its standalone HTML page.

:class:`SceneRecorder` is a meshcat "window": ``meshcat.Visualizer(window=recorder)`` draws
into it exactly as into a server, and :meth:`SceneRecorder.html` packs the scene tree into one
page with three.js inlined, as the Meshcat server's ``get_scene`` does, plus an optional 2-D
HTML overlay (legend, colour bar). A live :class:`~cdpr_pin.viewer.session.Viewer` keeps one
too, so that what it serves and what it saves are the same scene.
"""

from __future__ import annotations

import base64
import warnings
from pathlib import Path
from typing import Any

HTML_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
<style>
body {{margin: 0;}}
#meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
</style>
{overlay}
</body>
</html>
"""
COMMAND = """fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
"""


def import_meshcat() -> Any:
    """meshcat and its server module, without pyzmq's ``zmq.eventloop.ioloop`` warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated", DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver

    return meshcat


def viewer_assets() -> Path:
    """Folder of Meshcat's JavaScript viewer (``index.html``, ``main.min.js``)."""
    import_meshcat()
    from meshcat.servers.zmqserver import VIEWER_ROOT

    return Path(VIEWER_ROOT)


def _node(tree: Any, path: str) -> Any:
    from meshcat.servers.tree import find_node

    return find_node(tree, [p for p in path.split("/") if p])


class SceneRecorder:
    """The scene tree of the Meshcat server, kept in this process.

    ``send(command)`` applies a meshcat command (``SetObject``, ``SetTransform``,
    ``SetProperty``, ``Delete``) with the server's semantics; ``overlay`` is HTML drawn over
    the 3-D pane (position it with CSS, e.g. ``position: absolute``).
    """

    def __init__(self) -> None:
        import_meshcat()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.overlay = ""
        self.title = "cdpr_pin scene"

    def send(self, command: Any) -> None:
        """Apply a meshcat command object."""
        import umsgpack

        data = command.lower()
        self.send_packed(data["type"], data["path"], umsgpack.packb(data))

    def send_packed(self, kind: str, path: str, packed: bytes) -> None:
        """Apply a command given as its type, path and msgpack blob (the server's frames)."""
        if kind == "set_object":
            node = _node(self.tree, path)
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            _node(self.tree, path).transform = packed
        elif kind == "set_property":
            _node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            _node(self.tree, path).animation = packed
        elif kind == "delete":
            parts = [p for p in path.split("/") if p]
            if parts:
                parent = _node(self.tree, "/".join(parts[:-1]))
                parent.pop(parts[-1], None)
            else:
                from meshcat.servers.tree import SceneTree

                self.tree = SceneTree()

    def packed_commands(self) -> list[bytes]:
        """The scene as msgpack blobs, in the order the server replays them."""
        from meshcat.servers.tree import walk

        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def html(self) -> str:
        """Standalone page: three.js, the scene and the overlay inlined (works offline)."""
        mainminjs = (viewer_assets() / "main.min.js").read_text(encoding="utf-8")
        commands = "".join(
            COMMAND.format(base64.b64encode(blob).decode("ascii"))
            for blob in self.packed_commands()
        )
        return HTML_PAGE.format(
            title=self.title, mainminjs=mainminjs, commands=commands, overlay=self.overlay
        )

    # the meshcat "window" interface
    def get_scene(self) -> str:
        return self.html()
