"""An in-memory meshcat "window": records the scene without any server.

meshcat's ``Visualizer.static_html()`` asks a running meshcat server for its scene
tree and wraps it, with the viewer's JavaScript, into one HTML page. For offline
export we need no server at all: :class:`RecordingWindow` takes the same commands a
``meshcat.Visualizer`` sends, keeps them in a tree with the server's rules (a new
object clears the node's properties, ``delete`` drops a subtree, the last transform
wins) and writes the same kind of page with :meth:`RecordingWindow.static_html`.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

from clik_pin.viewer._meshcat import require_meshcat


class _Node:
    __slots__ = ("children", "object", "transform", "properties")

    def __init__(self) -> None:
        self.children: dict[str, _Node] = {}
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []

    def find(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def walk(self):
        yield self
        for child in self.children.values():
            yield from child.walk()


def _split(path: str) -> list[str]:
    return [p for p in path.split("/") if p]


def viewer_js_path() -> Path:
    """Return the path of meshcat's bundled viewer script ``main.min.js``."""
    meshcat = require_meshcat()
    return Path(str(meshcat.__file__)).parent / "viewer" / "dist" / "main.min.js"


class RecordingWindow:
    """A drop-in for ``meshcat.visualizer.ViewerWindow`` that only records.

    Use it as ``meshcat.Visualizer(window=RecordingWindow())``.

    Attributes:
        animation: The last ``set_animation`` command, packed, or ``None``.
        web_url: Always ``None``: nothing is served.
    """

    def __init__(self) -> None:
        self._tree = _Node()
        self.animation: bytes | None = None
        self.web_url = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (anything with a ``lower()`` method)."""
        import umsgpack  # installed with meshcat

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = _split(data.get("path", ""))
        if kind == "set_animation":
            self.animation = packed
        elif kind == "set_object":
            node = self._tree.find(path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            self._tree.find(path).transform = packed
        elif kind == "set_property":
            self._tree.find(path).properties.append(packed)
        elif kind == "delete":
            if path:
                self._tree.find(path[:-1]).children.pop(path[-1], None)
            else:
                self._tree = _Node()
        else:
            raise ValueError(f"RecordingWindow cannot record a {kind!r} command")

    def commands(self) -> list[bytes]:
        """Return the packed commands that rebuild the scene, in replay order."""
        out: list[bytes] = []
        for node in self._tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def paths(self) -> list[str]:
        """Return the scene-tree paths that hold an object, e.g. ``/meshcat/clik_pin/...``."""
        found: list[str] = []

        def visit(node: _Node, prefix: str) -> None:
            if node.object is not None:
                found.append(prefix or "/")
            for name, child in node.children.items():
                visit(child, f"{prefix}/{name}")

        visit(self._tree, "")
        return found

    def static_html(self, title: str = "clik_pin replay") -> str:
        """Return one self-contained HTML page that shows the recorded scene.

        The page embeds meshcat's viewer script and every command (base64 msgpack,
        decoded synchronously, so the animation exists once the page has loaded).
        It loads nothing from the network. A URL fragment ``#t=1.5`` opens the page
        paused at 1.5 s of the animation; without it the animation plays.

        Args:
            title: The page title.

        Returns:
            The page as a string.
        """
        js = viewer_js_path().read_text(encoding="utf-8")
        # A literal "</script" inside the bundle would end the script element early.
        js = js.replace("</script", "<\\/script")
        cmds = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in self.commands())
        return _PAGE.format(title=html.escape(title), mainminjs=js, commands=cmds)


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var clikPinCommands = [
{commands}
];
for (var i = 0; i < clikPinCommands.length; i++) {{
  var raw = atob(clikPinCommands[i]);
  var bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) {{ bytes[j] = raw.charCodeAt(j); }}
  viewer.handle_command_bytearray(bytes);
}}
// clik_pin: "#t=SECONDS" opens the replay paused at that time (used by tests).
function clikPinSeekFromHash() {{
  var m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (m && viewer.animator) {{
    viewer.animator.pause();
    var t = parseFloat(m[1]);
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  }}
  document.body.setAttribute("data-clik-pin-ready", "1");
}}
clikPinSeekFromHash();
window.addEventListener("hashchange", clikPinSeekFromHash);
</script>
</body>
</html>
"""
