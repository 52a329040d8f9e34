"""``voxcast.Viewer``: the interactive viewer of ``voxcast view`` as a Jupyter widget.

The kernel holds a viewer session (the Rust ``voxcast-view`` session: message checks, the
one-deep inbox, progressive passes, slices, probes) that renders with the engine on its own
thread, the GIL released. The front end runs the viewer page's very own script and style
(built into the extension), mounted in the widget's element: its messages come to the kernel
as custom widget messages, frames and slices go back with one binary buffer each, forwarded
by a pump thread.

``viewer.scene`` and the page stay in step through the ``view`` trait (transfer function,
camera, image, render settings): a settled interaction in the page updates the ``Scene``; a
change of the ``Scene`` from a cell is pushed to the page, whose controls follow.
"""

import base64
import json
import re
import threading
import weakref
from pathlib import Path
from typing import Any, Dict, List, Optional

try:
    import anywidget
    import traitlets
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError(
        "voxcast.Viewer (scene.show()) needs anywidget: pip install 'voxcast[jupyter]'"
    ) from e

from . import _voxcast as _native
from ._scene import Scene

# Render requests the kernel makes itself (the still image of a notebook's output) get ids
# from here up; the page's own ids count from 1, so its frames and the kernel's never mix.
KERNEL_IDS = 1 << 40
# How long a cell waits for the still image after changing the scene, seconds.
STILL_TIMEOUT_S = 60.0


def _scoped_css(css: str, scope: str = ".voxcast-viewer") -> str:
    """The page's stylesheet confined to the widget: each selector under ``scope``, and the
    page-wide ones (``:root``, ``body``) on ``scope`` itself, so the notebook keeps its look."""
    rules = []
    # Comments would be taken for part of the next selector.
    css = re.sub(r"/\*.*?\*/", "", css, flags=re.S)
    for m in re.finditer(r"([^{}]+)\{([^{}]*)\}", css):
        selectors = []
        for sel in m.group(1).split(","):
            sel = sel.strip()
            if sel in (":root", "html", "body"):
                selectors.append(scope)
            elif sel == "*":
                selectors.append(f"{scope} *")
            else:
                selectors.append(f"{scope} {sel}")
        rules.append(f"{', '.join(selectors)} {{{m.group(2)}}}")
    return "\n".join(rules)


def _markup(html: str) -> str:
    """The page's body: its layout, without the script."""
    body = html.split("<body>", 1)[1]
    return body.split("<script>", 1)[0].strip()


def _assets() -> Dict[str, str]:
    assets = _native.viewer_assets()
    adapter = (Path(__file__).parent / "_widget.js").read_text(encoding="utf-8")
    markup = json.dumps(_markup(assets["html"]))
    esm = f"{assets['script']}\nconst VOXCAST_MARKUP = {markup};\n{adapter}"
    return {"esm": esm, "css": _scoped_css(assets["css"])}


_ASSETS = _assets()


def split_binary(message: bytes) -> "tuple[Dict[str, Any], bytes]":
    """A binary viewer message as (JSON header, payload): ``u32`` LE header length first."""
    n = int.from_bytes(message[:4], "little")
    return json.loads(message[4 : 4 + n].decode("utf-8")), message[4 + n :]


def _view_of(scene: Scene) -> Dict[str, Any]:
    """The part of a scene the page controls, with the transfer function's points explicit
    (the page sends points, not files)."""
    d = scene._d
    tf = d["transfer_function"]
    if tf.get("preset_file") is not None or tf.get("colormap") is not None:
        tf = json.loads(_native.resolve_transfer_function(json.dumps(tf)))
    return json.loads(
        json.dumps(
            {"transfer_function": tf, "camera": d["camera"], "image": d["image"], "render": d["render"]}
        )
    )


class Viewer(anywidget.AnyWidget):
    """The interactive viewer of a :class:`Scene` in a notebook (JupyterLab, Notebook 7, VS Code).

    ``Viewer(scene, backend=None, threads=0)`` (or ``scene.show()``): drag to orbit, shift or
    right drag to pan, wheel to zoom; the transfer-function editor, rendering controls,
    slices and probe of ``voxcast view``. Frames render in the kernel, progressively (coarse
    while the mouse moves, the full-quality frame once it stops). ``viewer.scene`` is the
    scene shown: interaction updates it, and changing it (``viewer.scene.camera = ...``,
    ``viewer.scene = other``) updates the view. ``backend``: cpu, gpu or auto (default: the
    scene's ``render.backend``). The output also carries the latest full frame as a PNG, which
    a notebook exported to HTML shows.
    """

    _esm = _ASSETS["esm"]
    _css = _ASSETS["css"]
    view = traitlets.Dict().tag(sync=True)
    _hello = traitlets.Unicode("").tag(sync=True)

    def __init__(self, scene: Scene, *, backend: Optional[str] = None, threads: int = 0) -> None:
        if not isinstance(scene, Scene):
            raise TypeError(f"Viewer(scene): expected a voxcast.Scene, got {type(scene).__name__}")
        self._backend = backend
        self._threads = int(threads)
        self._from_page = False
        self._from_kernel = False
        self._closed = False
        self._lock = threading.Lock()
        self._still = threading.Condition(self._lock)
        self._still_count = 0
        self._kernel_id = KERNEL_IDS
        self._last_png: Optional[bytes] = None
        self._handles: List[Any] = []
        #: Headers of the frames the session sent (the newest last; at most 200 kept).
        self.frames: List[Dict[str, Any]] = []
        #: The session's error messages (bad page messages among them).
        self.errors: List[Dict[str, Any]] = []
        self._scene = scene
        self._session = self._open(scene)
        super().__init__(view=_view_of(scene), _hello=self._session.hello())
        self._watch(scene)
        self.on_msg(self._on_page_message)
        self._pump_thread = threading.Thread(target=self._pump, name="voxcast-widget", daemon=True)
        self._pump_thread.start()
        self._request_still(wait=True)

    # ---- the session -----------------------------------------------------------------------
    def _open(self, scene: Scene) -> Any:
        backend = self._backend if self._backend is not None else scene._d["render"]["backend"]
        d = json.loads(json.dumps(scene._d))
        d["volume"] = scene._volume_section(None, None)
        self._session_volume = scene._native_volume()
        return _native.ViewSession(json.dumps(d), self._session_volume, backend, self._threads)

    def _pump(self) -> None:
        """Forwards the session's frames and slices to the front end; keeps the newest full
        frame of the scene's size for the notebook's still image."""
        session = self._session
        while not self._closed:
            m = session.recv(0.25)
            if session is not self._session:  # replaced by a scene with another volume
                session = self._session
            if m is None:
                continue
            if isinstance(m, str):
                self._on_text(m)
                continue
            header, payload = split_binary(m)
            kernel = int(header.get("id") or 0) >= KERNEL_IDS
            if header.get("type") == "frame":
                self._on_frame(header, payload)
            if not kernel:
                self.send({"kind": "binary"}, buffers=[m])

    def _on_text(self, text: str) -> None:
        message = json.loads(text)
        if message.get("type") == "error":
            self.errors.append(message)
            del self.errors[:-200]
        if int(message.get("id") or 0) < KERNEL_IDS:
            self.send({"kind": "text", "text": text})

    def _on_frame(self, header: Dict[str, Any], payload: bytes) -> None:
        self.frames.append(header)
        del self.frames[:-200]
        image = self._scene._d["image"]
        same_size = (header.get("width"), header.get("height")) == (image["width"], image["height"])
        if header.get("final") and header.get("format") == "png" and same_size:
            with self._still:
                self._last_png = payload
                self._still_count += 1
                self._still.notify_all()

    def _on_page_message(self, _widget: Any, content: Dict[str, Any], _buffers: Any) -> None:
        """A message from the page (a custom widget message): checked and acted on by the
        session. (The page's settled state arrives through the ``view`` trait.)"""
        self.receive(content)

    def receive(self, message: Any) -> Optional[Dict[str, Any]]:
        """Hands one page message (a dict, or JSON text) to the session, as the front end
        does; returns the direct reply (``error``, ``probe``, ``scene``) or None. Frames
        follow on the pump thread. Bad messages get an ``error`` reply, never an exception."""
        text = message if isinstance(message, str) else json.dumps(message)
        reply = self._session.send(text)
        if reply is None:
            return None
        self._on_text(reply)
        return json.loads(reply)

    # ---- the scene, both ways -----------------------------------------------------------------
    @property
    def scene(self) -> Scene:
        """The scene shown (interaction in the page updates it; changing it updates the page)."""
        return self._scene

    @scene.setter
    def scene(self, scene: Scene) -> None:
        if not isinstance(scene, Scene):
            raise TypeError(f"viewer.scene: expected a voxcast.Scene, got {type(scene).__name__}")
        self._unwatch(self._scene)
        self._scene = scene
        self._watch(scene)
        self._scene_changed()

    def _watch(self, scene: Scene) -> None:
        ref = weakref.WeakMethod(self._scene_changed)

        def changed() -> None:
            method = ref()
            if method is not None:
                method()

        self._watcher = changed
        scene._watchers.append(changed)

    def _unwatch(self, scene: Scene) -> None:
        if self._watcher in scene._watchers:
            scene._watchers.remove(self._watcher)

    def _scene_changed(self) -> None:
        """The scene changed in the kernel: the page follows, and the still image is
        rendered anew (the cell waits for it, so an executed notebook keeps the last one)."""
        if self._from_page or self._closed:
            return
        if self._scene._native_volume() is not self._session_volume:
            # Another volume: a new session, whose hello makes the page start again.
            session, self._session = self._session, self._open(self._scene)
            session.close()
            self._from_kernel = True
            try:
                self.view = _view_of(self._scene)
                self._hello = self._session.hello()
            finally:
                self._from_kernel = False
            self._request_still(wait=True)
            return
        self._from_kernel = True
        try:
            self.view = _view_of(self._scene)
        finally:
            self._from_kernel = False
        self._request_still(wait=True)

    @traitlets.observe("view")
    def _view_from_page(self, change: Dict[str, Any]) -> None:
        if self._from_kernel or not change["new"]:
            return
        self._from_page = True
        try:
            self._scene._apply_view(change["new"])
        except ValueError as e:
            self.errors.append({"type": "error", "id": None, "message": f"view from the page: {e}"})
        finally:
            self._from_page = False

    # ---- the still image ----------------------------------------------------------------------
    def _request_still(self, wait: bool) -> None:
        """Asks the session for the full frame of the scene (not shown in the page) and, with
        ``wait``, waits for a full frame of the current view to arrive and updates the
        displayed outputs' PNG."""
        with self._still:
            self._kernel_id += 1
            count = self._still_count
        request = {"type": "render", "id": self._kernel_id, "interactive": False, "view": _view_of(self._scene)}
        reply = self._session.send(json.dumps(request))
        if reply is not None or not wait:
            return
        with self._still:
            self._still.wait_for(lambda: self._still_count > count or self._closed, STILL_TIMEOUT_S)
        self._update_displays()

    @property
    def last_png(self) -> Optional[bytes]:
        """The newest full-quality frame of the scene's size, PNG bytes (None before the first)."""
        return self._last_png

    def _bundle(self) -> "tuple[Dict[str, Any], Dict[str, Any]]":
        """The output's data (the widget view, text, and the still as PNG) and metadata."""
        base = super()._repr_mimebundle_()
        data, metadata = base if isinstance(base, tuple) else (base or {}, {})
        data = dict(data)
        if self._last_png is not None:
            data["image/png"] = base64.b64encode(self._last_png).decode("ascii")
        return data, dict(metadata or {})

    def _repr_mimebundle_(self, **kwargs: Any) -> "tuple[Dict[str, Any], Dict[str, Any]]":
        return self._bundle()

    def _ipython_display_(self) -> None:
        """Displays the widget with a display id, so its still image can be updated."""
        from IPython.display import display

        data, metadata = self._bundle()
        handle = display(data, metadata=metadata, raw=True, display_id=True)
        if handle is not None:
            self._handles.append(handle)

    def _update_displays(self) -> None:
        if not self._handles or self._last_png is None:
            return
        data, metadata = self._bundle()
        for handle in self._handles:
            handle.update(data, metadata=metadata, raw=True)

    def close(self) -> None:
        """Ends the session (its render thread and renderer) and closes the widget."""
        if self._closed:
            return
        self._closed = True
        with self._still:
            self._still.notify_all()
        self._unwatch(self._scene)
        self._session.close()
        if threading.current_thread() is not self._pump_thread:
            self._pump_thread.join(5)
        super().close()

    def __repr__(self) -> str:
        return f"voxcast.Viewer({self._scene!r})"
