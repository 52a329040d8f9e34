"""numpy → render → numpy, bit for bit against the CLI's PNG of the same scene file."""

import numpy as np
import pytest

import voxcast
from conftest import REPO, read_png, run_cli

ML = dict(name="marschner-lobb", size=(40, 36, 44))  # not a cube: catches axis-order mistakes
SIZE = dict(width=72, height=56)  # not square either

SCENES = {
    "composite-shaded": dict(transfer_function="marschner-lobb", shading=True),
    "mip": dict(transfer_function="grayscale", mode="mip",
                camera=voxcast.Camera.orbit(azimuth=30, elevation=20)),
    "iso-tricubic": dict(transfer_function=voxcast.TransferFunction.preset("marschner-lobb", opacity=[(0, 1), (1, 1)]),
                         mode="isosurface", iso_value=0.5, interpolation="tricubic", shading=True),
    "opaque-catmull-preint": dict(transfer_function="marschner-lobb", interpolation="catmull-rom",
                                  classification="preintegrated", composite_background=True,
                                  background=(0.1, 0.2, 0.3), step=0.7),
    "ortho-eye-jitter": dict(transfer_function="marschner-lobb", jitter=True, seed=7,
                             camera=voxcast.Camera.look_at((3.0, -2.5, 1.5), up=(0, 0, 1), projection="orthographic")),
    "directional-uint8": dict(transfer_function="marschner-lobb",
                              shading={"light": "directional", "light_direction": (0, 0, 1), "specular": 0.6}),
}


def make_scene(name, volume):
    return voxcast.Scene(volume, **SCENES[name], **SIZE)


def expected_cli(cli, scene, tmp_path):
    """The CLI's image of `scene` (its JSON written by to_json) and the PNG's bytes."""
    scene.to_json(tmp_path / "scene.json")
    run_cli(cli, "render", tmp_path / "scene.json", "-o", tmp_path / "cli.png")
    return read_png(tmp_path / "cli.png"), (tmp_path / "cli.png").read_bytes()


def as_cli_pixels(img):
    """The PNG's channels of a render: RGB when the scene composites over its background."""
    return np.asarray(img)[..., :3] if img.composited else np.asarray(img)


@pytest.mark.parametrize("name", sorted(SCENES))
def test_render_equals_cli_png(cli, tmp_path, name):
    dtype = "uint8" if name == "directional-uint8" else "float32"
    scene = make_scene(name, voxcast.Volume.synthetic(**ML, dtype=dtype))
    img = scene.render()
    assert isinstance(img, np.ndarray) and img.shape == (56, 72, 4) and img.dtype == np.uint8
    cli_pixels, cli_bytes = expected_cli(cli, scene, tmp_path)
    assert cli_pixels.shape[:2] == (56, 72)
    assert np.asarray(img)[..., 3].max() > 0, "the scene renders something"
    np.testing.assert_array_equal(as_cli_pixels(img), cli_pixels)
    # save() writes the CLI's bytes, and so does Image.save (same encoder settings).
    scene.save(tmp_path / "py.png")
    assert (tmp_path / "py.png").read_bytes() == cli_bytes
    img.save(tmp_path / "img.png")
    assert (tmp_path / "img.png").read_bytes() == cli_bytes


@pytest.mark.parametrize("dtype", ["float32", "uint16"])
def test_numpy_array_round_trip_equals_cli(cli, tmp_path, dtype):
    """The generator's voxels, handed over as a plain numpy array, render as the CLI renders
    the generator scene: the zero-copy path reads the same values in the same order."""
    synthetic = voxcast.Volume.synthetic(**ML, dtype=dtype)
    array = np.array(synthetic.to_numpy())  # a fresh C-contiguous array [z, y, x]
    assert array.shape == (44, 36, 40) and array.dtype == np.dtype(dtype)
    vol = voxcast.Volume(array, spacing=synthetic.spacing, origin=synthetic.origin)
    assert vol.is_view and vol._data_ptr == array.ctypes.data
    for name in ("composite-shaded", "mip"):
        cli_pixels, _ = expected_cli(cli, make_scene(name, synthetic), tmp_path)
        img = make_scene(name, vol).render()
        np.testing.assert_array_equal(as_cli_pixels(img), cli_pixels)


def test_numpy_volume_scene_file_with_npy(tmp_path):
    """to_json(volume_file=) saves the voxels beside the scene; from_json reads them back."""
    rng = np.random.default_rng(1)
    array = rng.random((20, 24, 28), dtype=np.float32)
    scene = voxcast.Scene(voxcast.Volume(array, spacing=(1.0, 0.5, 2.0)), "grayscale", mode="mip", **SIZE)
    scene.to_json(tmp_path / "s.json", volume_file="vol.npy")
    again = voxcast.Scene.from_json(tmp_path / "s.json")
    assert again.volume.spacing == (1.0, 0.5, 2.0)
    np.testing.assert_array_equal(again.volume.to_numpy(), array)
    np.testing.assert_array_equal(again.render(), scene.render())


def test_cli_scene_files_render_the_same_from_python(cli, tmp_path):
    """Scene.from_json reads the CLI's own benchmark scenes; the images are the CLI's."""
    path = REPO / "bench" / "scenes" / "ml41-iso.json"
    scene = voxcast.Scene.from_json(path)
    run_cli(cli, "render", path, "-o", tmp_path / "cli.png")
    np.testing.assert_array_equal(as_cli_pixels(scene.render()), read_png(tmp_path / "cli.png"))


def test_demo_matches_cli_demo(cli, tmp_path):
    run_cli(cli, "render", "--demo", "-o", tmp_path / "demo.png")
    scene = voxcast.Scene.demo()
    scene.save(tmp_path / "py.png")
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "demo.png").read_bytes()


def test_float32_output_matches_uint8(tmp_path):
    scene = make_scene("composite-shaded", voxcast.Volume.synthetic(**ML))
    u8 = np.asarray(scene.render()).astype(int)
    f32 = scene.render(dtype="float32")
    assert f32.dtype == np.float32 and f32.shape == (56, 72, 4)
    assert 0.0 <= f32.min() and f32.max() <= 1.0
    q = np.floor(np.asarray(f32) * 255 + 0.5).astype(int)
    assert np.abs(q - u8).max() <= 1 and (q == u8).mean() > 0.999
    pre = scene.render(dtype=np.float32, premultiplied=True)
    np.testing.assert_allclose(np.asarray(pre)[..., :3], np.asarray(f32)[..., :3] * np.asarray(f32)[..., 3:], atol=1e-5)
    with pytest.raises(ValueError, match="float32"):
        scene.render(premultiplied=True)
    with pytest.raises(ValueError, match="uint8 or float32"):
        scene.render(dtype="float64")
