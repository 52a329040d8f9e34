"""The scene: volume, transfer function, camera, image and render settings — the CLI's scene files."""

from __future__ import annotations

import errno
import json
import math
import os
import threading
import warnings
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _progress
from . import _voxcast as _native
from ._progress import ProgressArg
from ._camera import DEFAULTS, Camera
from ._image import Image
from ._channels import channels_section
from ._transfer import TransferFunction
from ._volume import Volume, _triple, load

PathLike = Union[str, "os.PathLike[str]"]

#: `render` keys of the scene schema (besides `shading`).
RENDER_KEYS = ("mode", "step", "interpolation", "iso_value", "classification", "compositing",
               "early_termination", "jitter", "seed", "refinement", "acceleration",
               "roulette_threshold", "roulette_survival", "presence_threshold",
               "homogeneity_threshold", "beta_threshold", "backend", "clip")
#: `image` keys of the scene schema.
IMAGE_KEYS = ("width", "height", "background", "composite_background")
#: `render.shading` keys of the scene schema.
SHADING_KEYS = ("enabled", "ambient", "diffuse", "specular", "shininess", "light", "light_direction")
#: The `volume.source` a scene file gets for a numpy-backed volume written without its data.
ARRAY_PLACEHOLDER = "<array>"

_DTYPES = {"uint8": "8", "float32": "32"}
#: The backends a scene renders on (`render.backend`).
BACKENDS = ("cpu", "gpu", "auto")


def _shading_dict(shading: Any) -> Dict[str, Any]:
    if isinstance(shading, bool):
        return {"enabled": shading}
    if isinstance(shading, dict):
        unknown = set(shading) - set(SHADING_KEYS)
        if unknown:
            raise ValueError(f"render.shading: unknown key(s) {sorted(unknown)} (known: {', '.join(SHADING_KEYS)})")
        out = dict(shading)
        out.setdefault("enabled", True)
        return out
    raise TypeError(f"shading must be True/False or a dict of {', '.join(SHADING_KEYS)}, not {type(shading).__name__}")


def _labels_section(labels: Any, volume: Volume) -> Tuple[Optional[Dict[str, Any]], Optional[np.ndarray]]:
    """The scene's ``labels`` section and the label array, from what ``labels=`` was given."""
    if labels is None:
        return None, None
    if isinstance(labels, np.ndarray):
        labels = {"array": labels}
    elif isinstance(labels, (str, os.PathLike)):
        labels = {"source": labels}
    if not isinstance(labels, dict):
        raise TypeError(
            f"labels must be a label file's path, a numpy array or a dict of the scene's labels key, not {type(labels).__name__}"
        )
    section = dict(labels)
    array = section.pop("array", None)
    if array is not None:
        if "source" in section:
            raise ValueError("labels: give either source (a file) or array, not both")
        array = np.asarray(array)
        if array.shape != volume.shape:
            raise ValueError(f"labels: the array's shape {array.shape} is not the volume's {volume.shape}")
        if array.dtype.kind not in "ui":
            raise ValueError(f"labels: label ids must be integers, not {array.dtype}")
        array = np.ascontiguousarray(array)
    elif "source" in section and "fetch" not in section:
        section["source"] = str(Path(os.fspath(section["source"])).resolve())
    return section, array


def _normalize(d: Dict[str, Any]) -> Dict[str, Any]:
    """The scene checked by the engine, with every default filled in."""
    return json.loads(_native.normalize_scene(json.dumps(d)))


class Scene:
    """One rendering, described completely: what ``voxcast render SCENE.json`` reads.

    ``Scene(volume, transfer_function, camera=..., **options)``: ``volume`` is a
    :class:`Volume` (or a 3-D numpy array, wrapped without a copy where possible);
    ``transfer_function`` a :class:`TransferFunction` or a preset name (default: the
    ``grayscale`` preset, at full opacity for the projection modes — see
    :func:`default_transfer_function`). Every other scene option
    is a keyword with the scene schema's name: image keys (``width``, ``height``,
    ``background``, ``composite_background``), render keys (``mode``, ``step``,
    ``interpolation``, ``iso_value``, ``classification``, ``compositing``,
    ``early_termination``, ``jitter``, ``seed``, ``refinement``, ``acceleration``, ``clip`` — a dict
    of ``crop`` ``{"space": "world"|"index", "bounds": [x0, x1, y0, y1, z0, z1]}``, ``planes``
    ``[[nx, ny, nz, d], ...]`` keeping n·p + d ≥ 0, ``cut_faces``, ``cut_face_width``) and ``shading`` (True/False or
    a dict of ``enabled``, ``ambient``, ``diffuse``, ``specular``, ``shininess``, ``light``,
    ``light_direction``). Options not given take the engine's defaults. The engine checks the
    scene on construction and on every change (``ValueError`` naming the key). Options are also
    attributes (``scene.mode = "mip"``).
    """

    # The scene options as attributes (properties installed after the class), declared here
    # for type checkers and autocompletion.
    width: int
    height: int
    background: List[float]
    composite_background: bool
    mode: str
    step: float
    interpolation: str
    iso_value: Optional[float]
    classification: str
    compositing: str
    early_termination: float
    jitter: bool
    seed: int
    refinement: str
    acceleration: Any
    roulette_threshold: float
    roulette_survival: float
    presence_threshold: float
    homogeneity_threshold: float
    beta_threshold: float
    backend: str
    clip: Optional[Dict[str, Any]]

    def __init__(
        self,
        volume: Union[Volume, np.ndarray],
        transfer_function: Optional[Union[TransferFunction, str, Dict[str, Any]]] = None,
        *,
        camera: Optional[Union[Camera, Dict[str, Any]]] = None,
        shading: Optional[Union[bool, Dict[str, Any]]] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        background: Optional[Sequence[float]] = None,
        composite_background: Optional[bool] = None,
        mode: Optional[str] = None,
        step: Optional[float] = None,
        interpolation: Optional[str] = None,
        iso_value: Optional[float] = None,
        classification: Optional[str] = None,
        compositing: Optional[str] = None,
        early_termination: Optional[float] = None,
        jitter: Optional[bool] = None,
        seed: Optional[int] = None,
        refinement: Optional[str] = None,
        acceleration: Optional[Union[str, Dict[str, Any]]] = None,
        roulette_threshold: Optional[float] = None,
        roulette_survival: Optional[float] = None,
        presence_threshold: Optional[float] = None,
        homogeneity_threshold: Optional[float] = None,
        beta_threshold: Optional[float] = None,
        backend: Optional[str] = None,
        clip: Optional[Dict[str, Any]] = None,
        labels: Optional[Any] = None,
        channels: Optional[Sequence[Any]] = None,
        **unknown: Any,
    ) -> None:
        if unknown:
            known = ", ".join(IMAGE_KEYS + RENDER_KEYS + ("camera", "shading", "labels", "channels"))
            raise TypeError(f"Scene() got an unknown option '{next(iter(unknown))}' (scene options: {known})")
        given = dict(
            width=width, height=height, background=background, composite_background=composite_background,
            mode=mode, step=step, interpolation=interpolation, iso_value=iso_value,
            classification=classification, compositing=compositing, early_termination=early_termination,
            jitter=jitter, seed=seed, refinement=refinement, acceleration=acceleration,
            roulette_threshold=roulette_threshold, roulette_survival=roulette_survival,
            presence_threshold=presence_threshold, homogeneity_threshold=homogeneity_threshold,
            beta_threshold=beta_threshold, backend=backend, clip=clip,
        )
        options = {k: v for k, v in given.items() if v is not None}
        self._volume = volume if isinstance(volume, Volume) else Volume(volume)
        channel_section = channels_section(channels)
        auto_tf = transfer_function is None and channel_section is None
        mode = options.get("mode", "composite")
        if channel_section is not None and transfer_function is None:
            tf_section: Dict[str, Any] = {}
        else:
            tf_section = (default_transfer_function(mode) if auto_tf else _tf(transfer_function)).to_dict()
        d: Dict[str, Any] = {
            "volume": {"source": ARRAY_PLACEHOLDER},
            "transfer_function": tf_section,
            "camera": _camera(camera).to_dict(),
            "image": {},
            "render": {},
        }
        if shading is not None:
            d["render"]["shading"] = _shading_dict(shading)
        section, label_array = _labels_section(labels, self._volume)
        if section is not None:
            d["labels"] = section
        if channel_section is not None:
            d["channels"] = channel_section
        for k, v in options.items():
            if k in IMAGE_KEYS:
                d["image"][k] = list(v) if k == "background" else v
            else:
                d["render"][k] = v
        self._init(_normalize(d), self._volume)
        self._label_array = label_array
        self._auto_tf = auto_tf
        self._check_camera()

    def _init(self, d: Dict[str, Any], volume: Volume) -> None:
        self._volume = volume
        self._d = d
        self._lock = threading.Lock()
        self._cache: Optional[Tuple[Tuple[str, int], Any]] = None
        self._auto_tf = False
        self._label_array: Optional[np.ndarray] = None
        self._labelled: Optional[Tuple[Tuple[int, int], Any]] = None
        # Called after every change of the scene's options (a widget showing it follows).
        self._watchers: List[Callable[[], None]] = []

    def _notify(self) -> None:
        for watcher in list(self._watchers):
            watcher()

    def _check_camera(self) -> None:
        """Places the camera around the volume now, so a camera that cannot render (the eye on
        its target, ``up`` along the view) raises ``ValueError`` when it is set, not at render."""
        d = json.loads(json.dumps(self._d))
        d["volume"] = {"source": ARRAY_PLACEHOLDER}
        _native.check_camera(json.dumps(d), self._volume._native)

    # ---- construction from scene files ---------------------------------------------------
    @classmethod
    def from_dict(cls, d: Dict[str, Any], volume: Optional[Volume] = None, *, base_dir: Optional[PathLike] = None) -> "Scene":
        """From a scene dict (the JSON's structure). Without ``volume`` the scene's
        ``volume`` section is built (generator) or read (file, relative to ``base_dir``)."""
        text = json.dumps(d)
        base = Path(base_dir if base_dir is not None else os.getcwd()) / "<dict>"
        normalized, volume_path = _native.parse_scene_text(text, str(base))
        return cls._from_parsed(json.loads(normalized), volume_path, volume)

    @classmethod
    def from_json(cls, source: Union[PathLike, str], *, volume: Optional[Volume] = None) -> "Scene":
        """Reads a scene file (or JSON text, if ``source`` starts with ``{``), as the CLI does.

        The volume comes from the scene's ``volume`` section (a generator, or a file relative to
        the scene file) unless ``volume`` is given, which replaces it (needed for scenes written
        from numpy-backed volumes without their data: ``"source": "<array>"``).
        """
        if isinstance(source, str) and source.lstrip().startswith("{"):
            normalized, volume_path = _native.parse_scene_text(source, str(Path(os.getcwd()) / "<string>"))
        else:
            normalized, volume_path = _native.load_scene(os.fspath(source))
        return cls._from_parsed(json.loads(normalized), volume_path, volume)

    @classmethod
    def _from_parsed(cls, d: Dict[str, Any], volume_path: Optional[str], volume: Optional[Volume]) -> "Scene":
        if volume is None:
            spec = d["volume"]
            if spec["source"] == ARRAY_PLACEHOLDER:
                raise ValueError(
                    "volume.source: '<array>' stands for a numpy array that was not saved with the scene: "
                    "pass it as Scene.from_json(..., volume=voxcast.Volume(array))"
                )
            if volume_path is None:
                volume = Volume._from_spec(spec)
            else:
                if not os.path.exists(volume_path):
                    hint = ""
                    if "fetch" in spec:
                        hint = f" (data set '{spec['fetch']}': run `scripts/fetch-data {spec['fetch']}`, or set VOXCAST_DATA)"
                    raise FileNotFoundError(errno.ENOENT, f"volume.source: the file does not exist{hint}", os.fspath(volume_path))
                volume = load(volume_path, spacing=spec.get("spacing"))
                if "fetch" in spec:
                    volume._source = {k: spec[k] for k in ("source", "fetch", "spacing") if k in spec}
            if d.get("channels") is not None:
                # The scene's channels, from the volume file's own and their files (as the CLI).
                native = _native.attach_channels(json.dumps(d), volume._native)
                volume = Volume._wrap(native, None, False, volume._source)
        elif not isinstance(volume, Volume):
            volume = Volume(volume)
        self = cls.__new__(cls)
        self._init(d, volume)
        return self

    @classmethod
    def demo(cls) -> "Scene":
        """The built-in demo: Marschner–Lobb 128³ with two shaded shells (``voxcast render --demo``)."""
        return cls.from_json(_native.demo_scene())

    # ---- the parts ------------------------------------------------------------------------
    @property
    def volume(self) -> Volume:
        """The volume rendered."""
        return self._volume

    @volume.setter
    def volume(self, volume: Union[Volume, np.ndarray]) -> None:
        new = volume if isinstance(volume, Volume) else Volume(volume)
        old, self._volume = self._volume, new
        try:
            self._check_camera()
        except ValueError:
            self._volume = old
            raise
        self._cache = None
        self._notify()

    @property
    def transfer_function(self) -> TransferFunction:
        """The transfer function (a copy; assign to change it)."""
        return TransferFunction.from_dict(self._d["transfer_function"])

    @transfer_function.setter
    def transfer_function(self, tf: Union[TransferFunction, str, Dict[str, Any]]) -> None:
        self._update({"transfer_function": _tf(tf).to_dict()})
        self._auto_tf = False

    @property
    def camera(self) -> Camera:
        """The camera (a copy; assign to change it)."""
        return Camera.from_dict({k: v for k, v in self._d["camera"].items()})

    @camera.setter
    def camera(self, camera: Union[Camera, Dict[str, Any]]) -> None:
        self._update({"camera": _camera(camera).to_dict()})

    @property
    def labels(self) -> Optional[Dict[str, Any]]:
        """The scene's ``labels`` (a copy; ``None`` without a label map). Assign a label file's
        path, a 3-D integer numpy array of the volume's shape (uint8/uint16 shared, not copied),
        a dict of the scene key (``mode``, ``interpolation``, ``unit_distance``, ``entries``,
        ``default``; ``source`` a file or ``array`` a numpy array), or ``None``."""
        section = self._d.get("labels")
        if section is None:
            return None
        out = json.loads(json.dumps(section))
        if self._label_array is not None:
            out["source"] = ARRAY_PLACEHOLDER
        return out

    @labels.setter
    def labels(self, labels: Any) -> None:
        section, array = _labels_section(labels, self._volume)
        d = json.loads(json.dumps(self._d))
        if section is None:
            d.pop("labels", None)
        else:
            d["labels"] = section
        self._d = _normalize(d)
        self._label_array = array
        self._cache = None
        self._notify()

    @property
    def channels(self) -> Optional[List[Dict[str, Any]]]:
        """The scene's ``channels`` (a copy; ``None`` for a single-channel scene): per channel
        of the volume, a dict of ``transfer_function`` (a dict), ``visible``, ``name``. Assign a
        sequence with one entry per channel — TransferFunctions, preset names or such dicts."""
        section = self._d.get("channels")
        return None if section is None else json.loads(json.dumps(section))

    @channels.setter
    def channels(self, channels: Optional[Sequence[Any]]) -> None:
        section = channels_section(channels)
        d = json.loads(json.dumps(self._d))
        if section is None:
            d.pop("channels", None)
        else:
            d["channels"] = section
            d["transfer_function"] = {}
        self._d = _normalize(d)
        self._auto_tf = False
        self._cache = None
        self._notify()

    def _native_volume(self) -> Any:
        """The volume handed to the engine: with the label array attached when there is one."""
        if self._label_array is None:
            return self._volume._native
        key = (id(self._volume._native), id(self._label_array))
        if self._labelled is None or self._labelled[0] != key:
            self._labelled = (key, self._volume._native.with_labels(self._label_array))
        return self._labelled[1]

    @property
    def shading(self) -> Dict[str, Any]:
        """``render.shading`` (a copy; assign True/False or a dict of its keys to change it)."""
        return dict(self._d["render"]["shading"])

    @shading.setter
    def shading(self, shading: Union[bool, Dict[str, Any]]) -> None:
        merged = dict(self._d["render"]["shading"])
        merged.update(_shading_dict(shading))
        self._update({"render": {"shading": merged}})

    def _update(self, patch: Dict[str, Any]) -> None:
        d = json.loads(json.dumps(self._d))
        for section, values in patch.items():
            if section in ("transfer_function", "camera"):
                d[section] = values
            else:
                for k, v in values.items():
                    if v is None:
                        d[section].pop(k, None)
                    else:
                        d[section][k] = v
        if self._auto_tf and "transfer_function" not in patch:
            d["transfer_function"] = default_transfer_function(d["render"].get("mode", "composite")).to_dict()
        normalized = _normalize(d)
        old, self._d = self._d, normalized
        if "camera" in patch or "image" in patch:
            try:
                self._check_camera()
            except ValueError:
                self._d = old
                raise
        self._notify()

    def _apply_view(self, view: Dict[str, Any]) -> None:
        """Takes the page's part of a scene (transfer function, camera, image, render; a
        viewer page's state) as it is; the backend stays the scene's."""
        d = json.loads(json.dumps(self._d))
        for section in ("transfer_function", "camera", "image", "render"):
            d[section] = json.loads(json.dumps(view[section]))
        d["render"]["backend"] = self._d["render"]["backend"]
        self._d = _normalize(d)
        self._auto_tf = False
        self._notify()

    def show(self, *, backend: Optional[str] = None, threads: int = 0) -> Any:
        """The interactive viewer of this scene as a notebook widget (:class:`voxcast.Viewer`;
        needs ``pip install 'voxcast[jupyter]'``): it renders in the kernel, and stays in step
        with this scene both ways."""
        from ._widget import Viewer

        return Viewer(self, backend=backend, threads=threads)

    def replace(self, **changes: Any) -> "Scene":
        """A copy with some parts or options changed (same keywords as the constructor, plus
        ``volume``); the volume's voxels are shared, never copied."""
        new = Scene.__new__(Scene)
        new._init(json.loads(json.dumps(self._d)), self._volume)
        new._auto_tf = self._auto_tf
        new._label_array = self._label_array
        for k, v in changes.items():
            if k in ("volume", "transfer_function", "camera", "shading", "labels", "channels") or k in RENDER_KEYS or k in IMAGE_KEYS:
                setattr(new, k, v)
            else:
                raise TypeError(f"replace() got an unknown option '{k}'")
        return new

    # ---- scene files ------------------------------------------------------------------------
    def to_dict(self) -> Dict[str, Any]:
        """The scene as a dict with every key (the structure of the JSON files). A numpy-backed
        volume appears as ``{"source": "<array>", "spacing": [...]}``."""
        d = json.loads(json.dumps(self._d))
        d["volume"] = self._volume_section(None, None)
        if self._label_array is not None:
            d["labels"]["source"] = ARRAY_PLACEHOLDER
        return d

    def _volume_section(self, json_dir: Optional[Path], volume_file: Optional[PathLike]) -> Dict[str, Any]:
        vol = self._volume
        if volume_file is not None:
            target = Path(os.fspath(volume_file))
            where = target if target.is_absolute() or json_dir is None else json_dir / target
            np.save(where, np.ascontiguousarray(vol.to_numpy()), allow_pickle=False)
            return {"source": os.fspath(target), "spacing": list(vol.spacing)}
        src = vol.source
        if src is None:
            return {"source": ARRAY_PLACEHOLDER, "spacing": list(vol.spacing)}
        if "fetch" not in src and "size" not in src:
            # Absolute, so the scene file still finds its volume after it is moved or copied
            # elsewhere (a file written with `volume_file=` travels with it: relative there).
            src["source"] = str(Path(src["source"]).resolve())
        if "size" not in src:  # a file: its spacing is part of what the scene renders
            src["spacing"] = list(vol.spacing)
        return src

    def to_json(self, path: Optional[PathLike] = None, *, volume_file: Optional[PathLike] = None) -> str:
        """The scene as JSON (the engine's own formatting); written to ``path`` when given.

        A synthetic or file volume is written as its ``volume`` section; a file's path is
        written absolute, so the scene still resolves after the JSON is moved. A numpy-backed volume has no file: give ``volume_file="name.npy"``
        to save its voxels there (relative to ``path``'s folder) and reference it; writing a
        file without it raises ``ValueError``, and the returned text alone holds
        ``"source": "<array>"`` (read it back with ``Scene.from_json(text, volume=...)``).
        """
        json_dir = Path(os.fspath(path)).resolve().parent if path is not None else None
        if path is not None and volume_file is None and self._volume.source is None:
            raise ValueError(
                "this scene's volume is a numpy array, which a scene file cannot hold: pass "
                "volume_file='volume.npy' to save the voxels beside the scene, or call to_json() without a "
                "path for the text (with \"source\": \"<array>\")"
            )
        if path is not None and self._label_array is not None:
            raise ValueError(
                "this scene's labels are a numpy array, which a scene file cannot hold: save them as a "
                "file (e.g. NRRD) and assign its path to scene.labels"
            )
        d = json.loads(json.dumps(self._d))
        d["volume"] = self._volume_section(json_dir, volume_file)
        if volume_file is not None and d.get("channels"):
            # Channels 1.. beside channel 0's file: name.c1.npy, name.c2.npy, …
            target = Path(os.fspath(volume_file))
            for i, entry in enumerate(d["channels"][1:], start=1):
                name = target.with_name(f"{target.stem}.c{i}{target.suffix}")
                where = name if name.is_absolute() or json_dir is None else json_dir / name
                np.save(where, np.ascontiguousarray(self._volume.channel(i).to_numpy()), allow_pickle=False)
                entry["source"] = os.fspath(name)
                entry.pop("channel", None)
            d["channels"][0].pop("source", None)
            d["channels"][0].pop("channel", None)
        if self._label_array is not None:
            d["labels"]["source"] = ARRAY_PLACEHOLDER
        text = _native.normalize_scene(json.dumps(d))
        if path is not None:
            Path(os.fspath(path)).write_text(text + "\n", encoding="utf-8")
        return text

    # ---- rendering ---------------------------------------------------------------------------
    def _renderer(
        self, width: Optional[int], height: Optional[int], threads: int, backend: Optional[str] = None
    ) -> Tuple[Any, bool]:
        d = self._d
        if width is not None or height is not None or backend is not None:
            d = json.loads(json.dumps(d))
            if width is not None:
                d["image"]["width"] = int(width)
            if height is not None:
                d["image"]["height"] = int(height)
            if backend is not None:
                if backend not in BACKENDS:
                    raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
                d["render"]["backend"] = backend
        text = json.dumps(d)
        threads = int(threads)
        if threads < 0:
            raise ValueError(f"threads must be ≥ 0 (0 = one per core), got {threads}")
        native = self._native_volume()
        key = (text, threads, id(native))
        with self._lock:
            cached = self._cache
        if cached is not None and cached[0] == key:
            return cached[1], d["image"]["composite_background"]
        renderer = _native.NativeRenderer(text, native, threads)
        for note in renderer.notes:
            if note.startswith(("warning:", "note:")):
                warnings.warn(f"voxcast: {note}", RuntimeWarning, stacklevel=3)
        with self._lock:
            self._cache = (key, renderer)
        return renderer, d["image"]["composite_background"]

    def render(
        self,
        width: Optional[int] = None,
        height: Optional[int] = None,
        *,
        dtype: Any = "uint8",
        threads: int = 0,
        premultiplied: bool = False,
        backend: Optional[str] = None,
        progress: ProgressArg = None,
    ) -> Image:
        """Renders the scene; returns an (H, W, 4) :class:`Image` (a numpy array).

        ``width``/``height`` override the scene's image size for this call. ``dtype``: uint8
        (the PNG's values, bit for bit) or float32 (0..1; ``premultiplied=True`` gives the
        engine's raw opacity-weighted colour). With ``composite_background`` the colour is over
        the background and alpha is opaque. ``threads`` caps the engine's threads (0 = one per
        core). ``backend`` (``"cpu"``, ``"gpu"``, ``"auto"``) overrides the scene's
        ``render.backend`` for this call: ``"gpu"`` renders on a GPU adapter (Mesa's software
        Vulkan driver counts) or raises ``RuntimeError``; ``"auto"`` takes a hardware GPU when
        there is one and warns when it falls back to the CPU. The GIL is released while the
        engine renders; Ctrl-C (``KeyboardInterrupt``) stops a CPU frame within a tile.
        ``progress``: ``None`` draws a bar (terminal or notebook) once a frame takes over a
        second, ``True`` always, ``False`` never; a callable gets ``(tiles done, tiles)``.
        """
        name = np.dtype(dtype).name
        if name not in _DTYPES:
            raise ValueError(f"dtype must be uint8 or float32, not {name}")
        if premultiplied and name != "float32":
            raise ValueError("premultiplied=True needs dtype=float32")
        renderer, composited = self._renderer(width, height, threads, backend)
        if premultiplied:
            kind = "premultiplied32"
        else:
            kind = ("over" if composited else ("rgba" if name == "uint8" else "straight")) + _DTYPES[name]
        bar = _progress.callback(progress)
        try:
            array, _samples = renderer.render(kind, bar)
        finally:
            if isinstance(bar, _progress.Bar):
                bar.close()
        image = array.view(Image)
        image.composited = bool(composited) and not premultiplied
        image.premultiplied = premultiplied
        return image

    @property
    def backend_in_use(self) -> str:
        """What the last render ran on: ``"cpu"`` or ``"gpu:<adapter>"`` (renders once if none has)."""
        renderer, _ = self._renderer(None, None, 0)
        return str(renderer.backend)

    def save(
        self,
        path: PathLike,
        width: Optional[int] = None,
        height: Optional[int] = None,
        *,
        threads: int = 0,
        backend: Optional[str] = None,
        progress: ProgressArg = None,
    ) -> None:
        """Renders and writes a PNG, byte for byte what ``voxcast render SCENE.json -o PATH``
        writes (RGB over the background with ``composite_background``, else RGBA), atomically.
        Other suffixes (``.jpg``, ``.tif``, ``.webp``, ``.bmp``) go through
        :meth:`Image.save` (Pillow), formats without alpha over the scene's background."""
        suffix = Path(os.fspath(path)).suffix.lower()
        if suffix != ".png":
            image = self.render(width, height, threads=threads, backend=backend, progress=progress)
            image.save(path, background=self._d["image"]["background"])
            return
        renderer, _ = self._renderer(width, height, threads, backend)
        bar = _progress.callback(progress)
        try:
            renderer.write_png(os.fspath(path), bar)
        finally:
            if isinstance(bar, _progress.Bar):
                bar.close()

    def _repr_png_(self) -> bytes:
        """Jupyter's display hook: the rendered scene as PNG."""
        return self.render().png_bytes()

    # ---- turntables ------------------------------------------------------------------------
    def orbit(
        self,
        frames: int = 36,
        *,
        degrees: float = 360.0,
        path: Optional[PathLike] = None,
        fps: float = 15.0,
        width: Optional[int] = None,
        height: Optional[int] = None,
        dtype: Any = "uint8",
        threads: int = 0,
    ) -> List[Image]:
        """A turntable: ``frames`` renders with the camera turned about ``up`` by
        ``degrees`` in all (from the current view; the last frame stops one step short of a
        full turn). Returns the images; with ``path`` also writes them as an animated GIF
        (``.gif``, needs Pillow) or an MP4 (``.mp4``, needs imageio-ffmpeg) at ``fps``."""
        if frames < 1:
            raise ValueError(f"frames must be at least 1, got {frames}")
        cam = self.camera
        images = []
        for i in range(frames):
            angle = degrees * i / frames
            if cam.eye is not None:
                target = cam.target if cam.target is not None else self._volume.center
                eye = _rotate(np.subtract(cam.eye, target), cam.up, angle) + np.asarray(target)
                frame_cam = cam.replace(eye=list(eye))
            else:
                frame_cam = cam.replace(azimuth=cam.azimuth + angle)
            images.append(self.replace(camera=frame_cam).render(width, height, dtype=dtype, threads=threads))
        if path is not None:
            from ._animation import save_animation

            save_animation(images, path, fps=fps, background=self._d["image"]["background"])
        return images

    def __repr__(self) -> str:
        r, im = self._d["render"], self._d["image"]
        tf = self.transfer_function
        return (
            f"voxcast.Scene({self._volume!r}, {tf!r}, mode={r['mode']!r}, interpolation={r['interpolation']!r}, "
            f"shading={r['shading']['enabled']}, image={im['width']}x{im['height']})"
        )


def _rotate(v: np.ndarray, axis: Sequence[float], degrees: float) -> np.ndarray:
    """``v`` turned by ``degrees`` about ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    t = math.radians(degrees)
    v = np.asarray(v, dtype=np.float64)
    return v * math.cos(t) + np.cross(k, v) * math.sin(t) + k * np.dot(k, v) * (1 - math.cos(t))


#: Modes that show one value per ray (no compositing), for which the default window differs.
PROJECTIONS = ("mip", "minip", "average")


def default_transfer_function(mode: str) -> TransferFunction:
    """The function a scene gets when none is given: the ``grayscale`` preset (its opacity ramp
    suits compositing) — and for the projections (MIP, MinIP, average), which show colour ×
    opacity of one value, the same grey ramp at full opacity, so the brightest voxel is white
    rather than the preset's 20 % grey."""
    if mode in PROJECTIONS:
        return TransferFunction.preset("grayscale", opacity=[(0.0, 1.0), (1.0, 1.0)])
    return TransferFunction.preset("grayscale")


def _tf(tf: Union[TransferFunction, str, Dict[str, Any]]) -> TransferFunction:
    if isinstance(tf, TransferFunction):
        return tf
    if isinstance(tf, str):
        return TransferFunction.preset(tf)
    if isinstance(tf, dict):
        return TransferFunction.from_dict(tf)
    raise TypeError(f"transfer_function must be a TransferFunction, a preset name or a dict, not {type(tf).__name__}")


def _camera(camera: Optional[Union[Camera, Dict[str, Any]]]) -> Camera:
    if camera is None:
        return Camera()
    if isinstance(camera, Camera):
        return camera
    if isinstance(camera, dict):
        return Camera.from_dict(camera)
    raise TypeError(f"camera must be a Camera or a dict, not {type(camera).__name__}")


def _option_property(section: str, key: str) -> property:
    def get(self: Scene) -> Any:
        return self._d[section].get(key)

    def set_(self: Scene, value: Any) -> None:
        if key == "background" and value is not None:
            value = list(value)
        self._update({section: {key: value}})

    return property(get, set_, doc=f"The scene's ``{section}.{key}``.")


for _k in RENDER_KEYS:
    setattr(Scene, _k, _option_property("render", _k))
for _k in IMAGE_KEYS:
    setattr(Scene, _k, _option_property("image", _k))
del _k
