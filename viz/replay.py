"""A self-contained HTML replay of a run: one file, no server, no network.

The scene (:class:`~furuta_pin.viz.scene.FurutaScene`) is drawn into a
recording window instead of a meshcat server: it keeps the scene tree exactly
as meshcat's server does (``meshcat.servers.zmqserver``: the last object,
transform and animation of each path, and its properties in order) and then
writes what the server's ``get_scene`` / ``Visualizer.static_html()`` writes:
meshcat's viewer bundle (three.js included) inlined in a ``<script>``, followed
by the drawing commands. The commands are embedded as base64 msgpack and
decoded synchronously (the server's page fetches ``data:`` URLs instead), so the
file asks for nothing from anywhere. The run is a meshcat animation
(``meshcat.animation.Animation``) with the viewer's own time slider and
play/pause/reset controls under "Animations" in its control panel.

The page sets ``document.body.dataset.sceneReady = "1"`` once every command ran,
and leaves the viewer in the global ``viewer``: ``viewer.animator.seek(t)`` shows
run time ``t0 + t``.
"""

from __future__ import annotations

import base64
import html
import logging
import re
from pathlib import Path
from typing import Any, cast

from furuta_pin.errors import FurutaError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.viz.scene import FurutaScene, SceneStyle, import_meshcat
from furuta_pin.viz.trajectory import Trajectory

__all__ = [
    "ExportError",
    "RecordingWindow",
    "network_urls",
    "render_html",
    "write_html",
]

_log = logging.getLogger(__name__)

#: URLs that appear in the viewer bundle as XML namespace names, never fetched.
_NAMESPACE_URLS = frozenset(
    {
        "http://www.w3.org/1999/xhtml",
        "http://www.w3.org/2000/svg",
        "http://www.w3.org/1998/Math/MathML",
        "http://www.w3.org/1999/xlink",
        "http://www.w3.org/XML/1998/namespace",
        "http://www.w3.org/2000/xmlns/",
    }
)
# An absolute URL naming a host (``ws://${location.host}``, the live viewer's own
# page host in a template string, names none and is never used by the replay).
_URL_RE = re.compile(r"""(?:https?|wss?|ftp)://[A-Za-z0-9\[][^\s"'`<>()\\]*""", re.IGNORECASE)


class ExportError(FurutaError, OSError):
    """The HTML replay cannot be written (the output path is not writable)."""


class _Node(dict[str, "_Node"]):
    """One path of the recorded scene tree (meshcat.servers.tree.TreeNode without defaultdict)."""

    __slots__ = ("object", "transform", "properties", "animation")

    def __init__(self) -> None:
        super().__init__()
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []
        self.animation: bytes | None = None

    def find(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.setdefault(name, _Node())
        return node

    def walk(self) -> Any:
        yield self
        for child in self.values():
            yield from child.walk()


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that records the scene instead of sending it.

    ``meshcat.Visualizer(window=RecordingWindow())`` accepts every drawing command
    (``set_object``, ``set_transform``, ``set_property``, ``set_animation``, ``delete``)
    and keeps the tree the meshcat server would keep.
    """

    def __init__(self) -> None:
        self.tree = _Node()
        self.commands = 0

    def send(self, command: Any) -> None:
        """Record one lowered meshcat command."""
        import umsgpack  # a dependency of meshcat

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in str(data["path"]).split("/") if p]
        self.commands += 1
        if kind == "delete":
            if path:
                self.tree.find(path[:-1]).pop(path[-1], None)
            else:
                self.tree = _Node()
            return
        node = self.tree.find(path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"RecordingWindow: unsupported meshcat command {kind!r}")

    def blobs(self) -> list[bytes]:
        """The commands that rebuild the scene: the server's tree walk, animations last.

        The server sends each node's animation with the node, so the root's animation
        (``set_animation`` has path ``""``) comes before every object; the viewer then
        binds the clips to placeholder groups, and a track of a mesh's material (the
        mode colour) finds no material. Sent last, every clip binds to the final objects.
        """
        out: list[bytes] = []
        animations: list[bytes] = []
        for node in self.tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations


def _viewer_bundle() -> str:
    """meshcat's viewer (three.js included), as shipped in the meshcat package."""
    mc = import_meshcat()
    path = Path(cast(str, mc.__file__)).parent / "viewer" / "dist" / "main.min.js"
    try:
        js = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExportError(f"{path}: cannot read meshcat's viewer bundle ({exc})") from None
    # A literal "</script" would end the inline script early.
    return js.replace("</script", "<\\/script")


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
{bundle}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
  document.body.dataset.sceneReady = "1";
}})();
</script>
</body>
</html>
"""


def page_from_window(window: RecordingWindow, title: str = "furuta_pin") -> str:
    """The self-contained HTML page of a recorded scene."""
    commands = ",\n".join(f'    "{base64.b64encode(b).decode("ascii")}"' for b in window.blobs())
    return _PAGE.format(title=html.escape(title), bundle=_viewer_bundle(), commands=commands)


def render_html(
    model: FurutaModel,
    log: Any,
    *,
    fps: float = 30.0,
    style: SceneStyle | None = None,
    play: bool = True,
    title: str | None = None,
) -> str:
    """The HTML replay of a run, as text.

    Args:
        model: the rig's model.
        log: the run: a :class:`~furuta_pin.viz.trajectory.Trajectory` or any object
            with ``t``, ``x`` and optional ``tau``, ``mode`` (the simulator's log).
        fps: animation frames per second of run time.
        style: what to draw.
        play: start playing when the page opens.
        title: the page title (default: the rig's URDF source).

    Returns:
        The HTML page.
    """
    mc = import_meshcat()
    traj = Trajectory.from_log(log)
    window = RecordingWindow()
    viewer = mc.Visualizer(window=window)
    hint = None if traj.tau is None else float(max(abs(traj.tau).max(), 0.0)) or None
    scene = FurutaScene(model, viewer, style, torque_hint=hint)
    scene.pose(traj.at(float(traj.t[0])))
    viewer.set_animation(scene.animation(traj, fps=fps), play=play, repetitions=1)
    name = title if title is not None else f"furuta_pin replay: {model.description.source}"
    page = page_from_window(window, title=name)
    _log.info("replay: %d samples, %.3f s, %d recorded commands, %d bytes", len(traj), traj.duration,
              window.commands, len(page))  # fmt: skip
    return page


def write_html(
    model: FurutaModel,
    log: Any,
    path: str | Path,
    *,
    fps: float = 30.0,
    style: SceneStyle | None = None,
    play: bool = True,
) -> Path:
    """Write the self-contained HTML replay of a run (see :func:`render_html`).

    Raises:
        ExportError: the file cannot be written (missing folder, no permission, a directory).
        DataError: the log is malformed.

    Returns:
        The path written.
    """
    out = Path(path)
    if out.is_dir():
        raise ExportError(f"{out}: is a directory; give a file name such as {out / 'replay.html'}")
    if not out.parent.is_dir():
        raise ExportError(f"{out}: folder {out.parent} does not exist")
    page = render_html(model, log, fps=fps, style=style, play=play)
    try:
        out.write_text(page, encoding="utf-8")
    except OSError as exc:
        raise ExportError(f"{out}: cannot write the HTML replay ({exc.strerror or exc})") from None
    return out


def network_urls(page: str) -> list[str]:
    """Absolute URLs in a page other than XML namespace names (an offline page has none).

    Any such URL could be a resource the page needs from the network (a script,
    a style sheet, a font, a texture, a websocket).
    """
    return sorted({u for u in _URL_RE.findall(page) if u not in _NAMESPACE_URLS})
