"""The blob table of a replay page: how recorded commands refer to the meshes stored once beside them.

:class:`~clik_pin.viewer.recorder.RecordingWindow` writes a reference ``clik-pin-blob:N`` in place
of a mesh file's contents; :mod:`clik_pin.viewer.page` keeps the blobs a page's commands refer to
and embeds meshcat's viewer script.
"""

from __future__ import annotations

import re
from pathlib import Path

from clik_pin.viewer._meshcat import require_meshcat

#: How a ``set_object`` command refers to a mesh in the page's blob table.
BLOB_PREFIX = "clik-pin-blob:"
_BLOB_REFERENCE = re.compile(rb"clik-pin-blob:([0-9]+)")


def referenced_blobs(commands: list[bytes]) -> set[int]:
    """Return the blob indices the packed ``commands`` refer to."""
    return {int(m.group(1)) for c in commands for m in _BLOB_REFERENCE.finditer(c)}


def viewer_js_path() -> Path:
    """Return the path of meshcat's bundled viewer script ``main.min.js``."""
    meshcat = require_meshcat()
    return Path(str(meshcat.__file__)).parent / "viewer" / "dist" / "main.min.js"
