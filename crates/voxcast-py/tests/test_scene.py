"""Scenes: every option under its schema name, JSON round trips, transfer functions, cameras,
display hooks, turntables, errors."""

import json
from pathlib import Path
import sys

import numpy as np
import pytest

import voxcast
from conftest import REPO, read_png

SIZE = dict(width=48, height=40)


@pytest.fixture(scope="module")
def ml():
    return voxcast.Volume.synthetic("marschner-lobb", size=(32, 32, 32))


def test_every_schema_option_is_reachable(ml):
    scene = voxcast.Scene(
        ml,
        voxcast.TransferFunction.preset("marschner-lobb", unit_distance=2.0, gradient_opacity=[(0, 0.5), (1, 1)]),
        camera=voxcast.Camera(projection="orthographic", fov_y_deg=40, direction=(0, -1, 0), distance_factor=3,
                              up=(0, 0, 1), azimuth=10, elevation=5),
        width=40, height=30, background=(0.1, 0.2, 0.3), composite_background=True,
        mode="isosurface", step=0.25, interpolation="catmull-rom", iso_value=0.5,
        shading={"ambient": 0.1, "diffuse": 0.6, "specular": 0.5, "shininess": 20, "light": "directional",
                 "light_direction": (1, 0, 0)},
        classification="pre", compositing="back-to-front", early_termination=0.95, jitter=True, seed=3,
        refinement="bisection",
    )
    d = scene.to_dict()
    assert d["image"] == {"width": 40, "height": 30, "background": [0.1, 0.2, 0.3], "composite_background": True}
    r = d["render"]
    assert (r["mode"], r["step"], r["interpolation"], r["iso_value"]) == ("isosurface", 0.25, "catmull-rom", 0.5)
    assert (r["classification"], r["compositing"], r["early_termination"]) == ("pre", "back-to-front", 0.95)
    assert (r["jitter"], r["seed"], r["refinement"]) == (True, 3, "bisection")
    assert r["shading"] == {"enabled": True, "ambient": 0.1, "diffuse": 0.6, "specular": 0.5, "shininess": 20.0,
                            "light": "directional", "light_direction": [1.0, 0.0, 0.0]}
    c = d["camera"]
    assert (c["projection"], c["fov_y_deg"], c["direction"], c["distance_factor"]) == ("orthographic", 40.0, [0.0, -1.0, 0.0], 3.0)
    assert (c["azimuth"], c["elevation"]) == (10.0, 5.0)
    assert d["transfer_function"] == {"preset": "marschner-lobb", "unit_distance": 2.0,
                                      "gradient_opacity": [[0.0, 0.5], [1.0, 1.0]]}
    # Options are attributes too, checked on assignment.
    assert scene.mode == "isosurface" and scene.width == 40 and scene.seed == 3
    scene.mode = "mip"
    assert scene.to_dict()["render"]["mode"] == "mip"
    assert scene.render().shape == (30, 40, 4)


def test_defaults_are_the_engines(ml):
    d = voxcast.Scene(ml).to_dict()
    assert d["render"]["mode"] == "composite" and d["render"]["interpolation"] == "trilinear"
    assert d["image"]["width"] == 512 and d["transfer_function"] == {"preset": "grayscale"}
    assert voxcast.Camera().distance_factor == d["camera"]["distance_factor"]


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(mode="volumetric"), "render.mode: unknown variant"),
        (dict(interpolation="cubic"), "render.interpolation: unknown variant"),
        (dict(step=-1), "render.step"),
        (dict(mode="isosurface"), "render.iso_value: is required"),
        (dict(width=0), "image"),
        (dict(background=(2, 0, 0)), "image.background"),
        (dict(shading={"light": "directional"}), "render.shading.light_direction"),
        (dict(classification="pre", interpolation="tricubic"), "render.classification"),
        (dict(camera=voxcast.Camera(fov_y_deg=200)), "camera.fov_y_deg"),
        (dict(camera=voxcast.Camera(projection="fisheye")), "camera.projection"),
    ],
)
def test_bad_options_raise_value_error_naming_the_key(ml, options, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        voxcast.Scene(ml, **options)


def test_unknown_keywords_and_failed_assignment_leave_the_scene_intact(ml):
    with pytest.raises(TypeError, match="unknown option 'colour'"):
        voxcast.Scene(ml, colour="red")
    scene = voxcast.Scene(ml, **SIZE)
    with pytest.raises(ValueError, match="render.step"):
        scene.step = 0
    assert scene.step == 0.5
    with pytest.raises(ValueError, match="unknown key"):
        scene.shading = {"glossiness": 3}


def test_transfer_functions():
    assert set(voxcast.presets()) >= {"grayscale", "ct-bone", "ct-soft-tissue", "mr-brain", "marschner-lobb"}
    bone = voxcast.TransferFunction.preset("ct-bone")
    assert bone.space == "data" and bone.opacity[0] == (-1024.0, 0.0)
    pts = voxcast.TransferFunction([(0, 0), (1, 0.5)], [(0, (0, 0, 1)), (1, (1, 1, 0))], space="normalized")
    assert pts.to_dict() == {"space": "normalized", "opacity": [[0.0, 0.0], [1.0, 0.5]],
                             "color": [[0.0, [0.0, 0.0, 1.0]], [1.0, [1.0, 1.0, 0.0]]]}
    with pytest.raises(ValueError, match=r"unknown preset 'ct-bones' \(known: grayscale"):
        voxcast.TransferFunction.preset("ct-bones")
    with pytest.raises(ValueError, match=r"transfer_function\.opacity\[1\]"):
        voxcast.TransferFunction([(0, 0), (1, 1.5)], [(0, (1, 1, 1))])
    with pytest.raises(ValueError, match="must be sorted"):
        voxcast.TransferFunction([(1, 0), (0, 1)], [(0, (1, 1, 1))])
    with pytest.raises(ValueError, match=r"transfer_function\.color"):
        voxcast.TransferFunction([(0, 0), (1, 1)])
    with pytest.raises(ValueError, match="pairs"):
        voxcast.TransferFunction([(0, 0, 0)], [(0, (1, 1, 1))])


def test_colormap_transfer_function(ml):
    pytest.importorskip("matplotlib")
    tf = voxcast.TransferFunction.from_colormap("viridis", 0.3, samples=8)
    assert len(tf.color) == 8 and tf.opacity == [(0.0, 0.0), (1.0, 0.3)] and tf.space == "normalized"
    import matplotlib

    np.testing.assert_allclose(tf.color[-1][1], matplotlib.colormaps["viridis"](1.0)[:3])
    data = voxcast.TransferFunction.from_colormap("magma", [(0, 0), (1000, 0.5)], range=(0, 1000))
    assert data.space == "data" and data.color[-1][0] == 1000.0
    with pytest.raises(ValueError, match="unknown matplotlib colormap"):
        voxcast.TransferFunction.from_colormap("no-such-map")
    img = voxcast.Scene(ml, tf, **SIZE).render()
    assert np.asarray(img)[..., 3].max() > 0


def test_colormap_without_matplotlib_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match="pip install matplotlib"):
        voxcast.TransferFunction.from_colormap("viridis")
    # A callable colormap needs no matplotlib.
    tf = voxcast.TransferFunction.from_colormap(lambda t: np.stack([t, t, t, t], axis=1), samples=4)
    assert tf.color[1] == (1 / 3, (1 / 3, 1 / 3, 1 / 3))


def test_camera_orbit_and_look_at(ml):
    base = voxcast.Scene(ml, "marschner-lobb", **SIZE)
    orbit0 = base.replace(camera=voxcast.Camera.orbit()).render()
    np.testing.assert_array_equal(orbit0, base.render())
    turned = base.replace(camera=voxcast.Camera.orbit(azimuth=90, elevation=20)).render()
    assert not np.array_equal(turned, orbit0)
    # The orbit's default eye, given explicitly, is the same view.
    c = voxcast.Camera()
    lo, hi = np.array(ml.bounds)
    d = np.array(c.direction) / np.linalg.norm(c.direction)
    eye = (lo + hi) / 2 + d * c.distance_factor * np.linalg.norm(hi - lo)
    explicit = np.asarray(base.replace(camera=voxcast.Camera.look_at(eye)).render()).astype(int)
    assert np.abs(explicit - np.asarray(orbit0)).max() <= 2 and (explicit == np.asarray(orbit0)).mean() > 0.99


def test_json_round_trip_through_files(ml, tmp_path):
    scene = voxcast.Scene(ml, "marschner-lobb", camera=voxcast.Camera.orbit(azimuth=45), mode="mip",
                          interpolation="catmull-rom", **SIZE)
    text = scene.to_json(tmp_path / "scene.json")
    on_disk = json.loads((tmp_path / "scene.json").read_text())
    assert on_disk == json.loads(text)
    assert on_disk["volume"] == {"source": "marschner-lobb", "size": [32, 32, 32], "dtype": "float32"}
    again = voxcast.Scene.from_json(tmp_path / "scene.json")
    assert again.to_dict() == scene.to_dict()
    np.testing.assert_array_equal(again.render(), scene.render())
    # JSON text works too.
    assert voxcast.Scene.from_json(text).to_dict() == scene.to_dict()


def test_numpy_volume_json_placeholder(tmp_path):
    array = np.random.default_rng(0).random((10, 12, 14), dtype=np.float32)
    scene = voxcast.Scene(array, mode="mip", **SIZE)
    with pytest.raises(ValueError, match="volume_file"):
        scene.to_json(tmp_path / "s.json")
    text = scene.to_json()
    assert json.loads(text)["volume"] == {"source": "<array>", "spacing": [1.0, 1.0, 1.0]}
    with pytest.raises(ValueError, match="<array>"):
        voxcast.Scene.from_json(text)
    again = voxcast.Scene.from_json(text, volume=voxcast.Volume(array))
    np.testing.assert_array_equal(again.render(), scene.render())


def test_bench_scenes_parse_and_bad_scene_files_raise(tmp_path):
    import os

    data = Path(os.environ.get("VOXCAST_DATA") or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "voxcast" / "data")
    for path in sorted((REPO / "bench" / "scenes").glob("*.json")):
        volume = json.loads(path.read_text())["volume"]
        if "fetch" in volume and not (data / volume["fetch"] / volume["source"]).exists():
            with pytest.raises(FileNotFoundError, match="fetch-data"):
                voxcast.Scene.from_json(path)
        else:
            voxcast.Scene.from_json(path)
    with pytest.raises(FileNotFoundError):
        voxcast.Scene.from_json(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text('{"volume": {"source": "sphere"}, "transfer_function": {}, "render": {"mode": 3}}')
    with pytest.raises(ValueError, match="render.mode"):
        voxcast.Scene.from_json(tmp_path / "bad.json")
    (tmp_path / "file.json").write_text('{"volume": {"source": "ct.nii.gz"}, "transfer_function": {"preset": "ct-bone"}}')
    (tmp_path / "ct.nii.gz").write_bytes(b"")
    with pytest.raises(OSError, match="ct.nii.gz"):
        voxcast.Scene.from_json(tmp_path / "file.json")


def test_repr_png_of_scene_and_image(ml):
    from PIL import Image as PILImage
    import io

    scene = voxcast.Scene(ml, "marschner-lobb", **SIZE)
    png = scene._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    img = scene.render()
    assert img._repr_png_() == png
    decoded = np.asarray(PILImage.open(io.BytesIO(png)))
    np.testing.assert_array_equal(decoded, img)
    assert img[0]._repr_png_() is None  # a row is no image
    assert "voxcast.Scene(" in repr(scene) and "marschner-lobb" in repr(scene)


def test_orbit_frames_and_gif(tmp_path):
    # Not Marschner–Lobb: it is symmetric about z, so every azimuth shows the same picture.
    z, y, x = np.indices((20, 24, 28))
    scene = voxcast.Scene((x + 2 * y * y + 3 * z).astype(np.float32), "grayscale", **SIZE)
    frames = scene.orbit(4, degrees=360, path=tmp_path / "turn.gif", fps=10)
    assert len(frames) == 4 and all(f.shape == (40, 48, 4) for f in frames)
    np.testing.assert_array_equal(frames[0], scene.render())
    np.testing.assert_array_equal(frames[1], scene.replace(camera=scene.camera.replace(azimuth=90)).render())
    assert not np.array_equal(frames[0], frames[2])
    from PIL import Image as PILImage

    with PILImage.open(tmp_path / "turn.gif") as gif:
        assert gif.n_frames == 4 and gif.size == (48, 40)
    # An explicit-eye camera turns about up too: a half turn of the eye is the opposite view.
    eyed = scene.replace(camera=voxcast.Camera.look_at((0, -4, 0)))
    half = eyed.orbit(2, degrees=360)
    cx, cy, _ = scene.volume.center  # the default target: the eye turns about its vertical
    opposite = np.asarray(eyed.replace(camera=voxcast.Camera.look_at((2 * cx, 2 * cy + 4, 0))).render()).astype(int)
    assert np.abs(np.asarray(half[1]).astype(int) - opposite).max() <= 2 and not np.array_equal(half[0], half[1])
    with pytest.raises(ValueError, match="unknown animation format"):
        voxcast.save_animation(frames, tmp_path / "turn.avi")


def test_orbit_mp4(ml, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    scene = voxcast.Scene(ml, "marschner-lobb", width=33, height=21)
    scene.orbit(3, path=tmp_path / "turn.mp4")
    assert (tmp_path / "turn.mp4").stat().st_size > 0


def test_replace_leaves_the_original_alone(ml):
    scene = voxcast.Scene(ml, **SIZE)
    other = scene.replace(mode="mip", shading=True, transfer_function="marschner-lobb")
    assert scene.mode == "composite" and not scene.shading["enabled"]
    assert other.mode == "mip" and other.shading["enabled"] and other.volume is scene.volume
