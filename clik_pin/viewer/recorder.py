"""An in-memory meshcat "window": records the scene without any server.

meshcat's ``Visualizer.static_html()`` asks a running meshcat server for its scene
tree and wraps it, with the viewer's JavaScript, into one HTML page. For offline
export we need no server at all: :class:`RecordingWindow` takes the same commands a
``meshcat.Visualizer`` sends, keeps them in a tree with the server's rules (a new
object clears the node's properties, ``delete`` drops a subtree, the last transform
wins) and writes the same kind of page with :meth:`RecordingWindow.static_html`.

Mesh files are kept once per page: the recorder takes the file contents out of every
``set_object`` command into a table of unique blobs (:meth:`RecordingWindow.blobs`) and
leaves a reference (``"clik-pin-blob:<index>"``) in their place, which the page resolves
before it hands the command to meshcat; three arms of the same robot embed each mesh once.
"""

from __future__ import annotations

import hashlib
from typing import Any

from clik_pin.viewer.blobs import BLOB_PREFIX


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
        self._blobs: list[tuple[str, bytes]] = []
        self._blob_index: dict[bytes, int] = {}
        self._uuids: dict[str, str] = {}

    def send(self, command: Any) -> None:
        """Record one meshcat command (anything with a ``lower()`` method)."""
        import umsgpack  # installed with meshcat

        data = command.lower()
        kind = data["type"]
        if kind == "set_object":
            self._take_meshes(data.get("object", {}))
            data = self._numbered_uuids(data)
        packed = umsgpack.packb(data)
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

    def _numbered_uuids(self, data: Any) -> Any:
        """Replace meshcat's time-based uuids by numbered ones, so that a page is the same every time."""
        found: list[str] = []

        def collect(item: Any) -> None:
            if isinstance(item, dict):
                if isinstance(item.get("uuid"), str):
                    found.append(item["uuid"])
                for value in item.values():
                    collect(value)
            elif isinstance(item, list):
                for value in item:
                    collect(value)

        collect(data)
        for uuid in found:
            self._uuids.setdefault(uuid, f"00000000-0000-4000-8000-{len(self._uuids) + 1:012x}")

        def replace(item: Any) -> Any:
            if isinstance(item, dict):
                return {key: replace(value) for key, value in item.items()}
            if isinstance(item, list):
                return [replace(value) for value in item]
            if isinstance(item, str):
                return self._uuids.get(item, item)
            return item

        return replace(data)

    def _take_meshes(self, obj: dict) -> None:
        """Move mesh file contents out of a lowered object into the blob table.

        meshcat hands a mesh file over in one of three ways (``meshcat.geometry`` and
        pinocchio's ``meshcat_visualizer``): OBJ and DAE as text (``str``), STL as a msgpack
        extension of type :data:`UINT8_EXT` holding the file's bytes, binary or ASCII alike
        (the viewer's STL loader reads ``data.buffer``, an ``ArrayBuffer``). Text becomes a
        ``"text"`` blob the page decodes to a string; the bytes of an STL become a
        ``"binary"`` blob the page hands over as a ``Uint8Array``, as msgpack would have.
        """
        items = list(obj.get("geometries", []))
        if isinstance(obj.get("object"), dict):
            items.append(obj["object"])
        for item in items:
            if item.get("type") in MESH_FILE_TYPES and "data" in item:
                blob = _mesh_blob(item["data"], str(item.get("format", "")))
                if blob is not None:
                    item["data"] = self._blob_reference(*blob)

    def _blob_reference(self, kind: str, raw: bytes) -> str:
        key = hashlib.sha256(kind.encode() + b"\0" + raw).digest()
        if key not in self._blob_index:
            self._blob_index[key] = len(self._blobs)
            self._blobs.append((kind, raw))
        return f"{BLOB_PREFIX}{self._blob_index[key]}"

    def blobs(self) -> list[tuple[str, bytes]]:
        """Return the unique mesh file contents, ``(kind, bytes)`` with kind ``"text"`` or ``"binary"``.

        The index in this list is the one in the ``"clik-pin-blob:<index>"`` references.
        """
        return list(self._blobs)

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

        The page embeds meshcat's viewer script, every command (msgpack) and every mesh
        once, compressed; it loads nothing from the network. A URL fragment ``#t=1.5``
        opens the page paused at 1.5 s of the animation; without it the animation plays.
        See :func:`clik_pin.viewer.page.page_html` for the replay page with its legend,
        time readout and error plot.

        Args:
            title: The page title.

        Returns:
            The page as a string.
        """
        from clik_pin.viewer.page import page_html

        return page_html(self, None, title=title)


#: The lowered geometry and object types that carry a mesh file's contents in ``data``.
MESH_FILE_TYPES = ("_meshfile", "_meshfile_geometry", "_meshfile_object")
#: msgpack extension type of a ``Uint8Array`` in meshcat's protocol (``meshcat.geometry.threejs_type``).
UINT8_EXT = 0x12


def _mesh_blob(content: Any, mesh_format: str) -> tuple[str, bytes] | None:
    """The blob ``(kind, bytes)`` of a mesh file's ``data``, or ``None`` to leave it in the command.

    Args:
        content: The ``data`` of a lowered mesh: ``str`` (OBJ, DAE), ``umsgpack.Ext`` (STL), or
            ``bytes``.
        mesh_format: Its ``format`` (``"stl"``, ``"obj"``, ``"dae"``).

    Returns:
        ``("text", utf-8 bytes)`` for text, ``("binary", bytes)`` for the bytes of an STL (also
        when handed over as text: the viewer's STL loader needs a buffer), ``None`` for an
        extension type the page cannot rebuild (kept inline, packed as meshcat packs it).
    """
    import umsgpack  # installed with meshcat

    if isinstance(content, umsgpack.Ext):
        return ("binary", bytes(content.data)) if content.type == UINT8_EXT else None
    if isinstance(content, str):
        return ("binary" if mesh_format == "stl" else "text"), content.encode("utf-8")
    if isinstance(content, (bytes, bytearray, memoryview)):
        return "binary", bytes(content)
    return None
