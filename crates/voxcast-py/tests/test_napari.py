"""The napari plugin (voxcast/napari/): npe2 manifest, reader, camera mapping and dock widget,
with napari's own fixtures (`make_napari_viewer`) in a headless Qt.

napari draws with OpenGL: the tests run Qt's xcb platform on an Xvfb display started here
(Debian's `xvfb`; Mesa's llvmpipe renders), because the offscreen platform of PyQt's wheels has
no OpenGL. Skipped with a note where napari is not installed or there is no display — unless
VOXCAST_NAPARI_TESTS=require (CI), where that fails.
"""

import atexit
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REQUIRE = os.environ.get("VOXCAST_NAPARI_TESTS") == "require"


def _skip(why):
    if REQUIRE:
        raise RuntimeError(f"VOXCAST_NAPARI_TESTS=require but {why}")
    pytest.skip(why, allow_module_level=True)


try:
    import napari  # noqa: F401
    import npe2
    import pytestqt  # noqa: F401
except ImportError as e:
    _skip(f"napari's test dependencies are not installed ({e}; pip install 'voxcast[napari]' pytest-qt)")


def _start_xvfb():
    """A private X display for Qt/OpenGL; returns its name, or None."""
    xvfb = shutil.which("Xvfb")
    if not xvfb:
        return None
    r, w = os.pipe()
    proc = subprocess.Popen(
        [xvfb, "-displayfd", str(w), "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
        pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    if not number:
        proc.kill()
        return None
    atexit.register(proc.kill)
    return f":{number}"


if not os.environ.get("DISPLAY"):
    display = _start_xvfb()
    if display is None:
        _skip("no X display for napari's OpenGL canvas (install Debian's xvfb)")
    os.environ["DISPLAY"] = display
os.environ.setdefault("QT_QPA_PLATFORM", "xcb")

import voxcast  # noqa: E402
from voxcast.napari import _camera, _reader  # noqa: E402
from voxcast.napari._render import RenderSettings, render_layer  # noqa: E402
from voxcast.napari._widget import canvas_size, viewer_camera  # noqa: E402

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture
def viewer(make_napari_viewer):
    """A shown viewer (the canvas draws only when shown) of a fixed size, in 3D."""
    v = make_napari_viewer(show=True)
    v.window._qt_window.resize(1000, 700)
    return v


def test_the_manifest_ships_in_the_package_and_npe2_finds_it():
    manifest = Path(voxcast.__file__).parent / "napari" / "napari.yaml"
    assert manifest.is_file()
    pm = npe2.PluginManager.instance()
    pm.discover()
    m = pm.get_manifest("voxcast")
    assert [r.command for r in m.contributions.readers] == ["voxcast.get_reader"]
    assert m.contributions.readers[0].accepts_directories
    assert "*.nii.gz" in m.contributions.readers[0].filename_patterns
    assert [w.display_name for w in m.contributions.widgets] == ["voxcast render"]


def _world(volume, index_xyz):
    """Where voxcast puts grid point (i, j, k): origin + D diag(spacing) index, LPS (x, y, z)."""
    d = np.asarray(volume.direction, dtype=float).T
    return np.asarray(volume.origin) + d @ (np.asarray(volume.spacing) * np.asarray(index_xyz, dtype=float))


def _check_layer_matches_loader(layer, path, axes=(0, 1, 2)):
    """The layer holds the loader's array (its axes in the order ``axes``), spacing and origin,
    and every corner voxel lands where voxcast puts it."""
    vol = voxcast.load(path)
    assert tuple(layer.metadata["voxcast"]["axes"]) == axes
    np.testing.assert_array_equal(np.asarray(layer.data), vol.to_numpy().transpose(axes))
    assert layer.data.dtype == vol.dtype
    np.testing.assert_allclose(layer.scale, np.asarray(vol.spacing[::-1])[list(axes)])
    np.testing.assert_allclose(layer.translate, vol.origin[::-1])
    # napari's world is (z, y, x) of voxcast's LPS world.
    x, y, z = (n - 1 for n in vol.dims)
    for ijk in [(0, 0, 0), (x, 0, 0), (0, y, 0), (0, 0, z), (x, y, z)]:
        napari_world = np.asarray(layer.data_to_world(np.asarray(ijk[::-1])[list(axes)]))
        np.testing.assert_allclose(napari_world[::-1], _world(vol, ijk), atol=1e-6)
    return vol


def test_reader_gives_the_loaders_array_scale_and_translation(make_napari_viewer, tmp_path):
    nib = pytest.importorskip("nibabel")
    v = make_napari_viewer()
    data = np.arange(5 * 6 * 7, dtype=np.int16).reshape(5, 6, 7)
    npy = tmp_path / "ramp.npy"
    np.save(npy, data)
    # NIfTI with an axis-aligned affine and with a rotated one (a direction matrix ≠ identity).
    plain = tmp_path / "plain.nii.gz"
    nib.save(nib.Nifti1Image(data.T.copy(), np.diag([0.5, 0.75, 2.0, 1]) @ np.eye(4) + np.array(
        [[0, 0, 0, 3], [0, 0, 0, -4], [0, 0, 0, 5], [0, 0, 0, 0]])), plain)
    c, s = np.cos(0.4), np.sin(0.4)
    rot = np.array([[c, -s, 0, 10], [s, c, 0, -2], [0, 0, 1, 7], [0, 0, 0, 1]]) @ np.diag([0.8, 1.1, 1.7, 1])
    oblique = tmp_path / "oblique.nii"
    nib.save(nib.Nifti1Image(data.T.copy(), rot), oblique)
    # A flipped axis: a direction matrix with determinant −1.
    flipped = tmp_path / "flipped.nii"
    nib.save(nib.Nifti1Image(data.T.copy(), np.diag([-0.5, 0.75, 2.0, 1])), flipped)
    dets = {}
    for path in (npy, plain, oblique, flipped):
        assert _reader.napari_get_reader(str(path)) is not None
        (layer,) = v.open(str(path), plugin="voxcast")
        vol = _check_layer_matches_loader(layer, path)
        # NIfTI is RAS, voxcast LPS: even the axis-aligned file has a direction (x and y negated).
        assert np.allclose(vol.direction, np.eye(3)) == (path == npy)
        assert np.allclose(layer.rotate, np.eye(3)) == (path == npy)
        dets[path.name] = round(float(np.linalg.det(np.asarray(vol.direction))))
        assert layer.metadata["voxcast"]["spacing"] == vol.spacing
    assert dets == {"ramp.npy": 1, "plain.nii.gz": 1, "oblique.nii": 1, "flipped.nii": -1}
    assert _reader.napari_get_reader(str(tmp_path / "picture.png")) is None


def test_reader_opens_a_dicom_folder_with_its_spacing_and_orientation(make_napari_viewer, tmp_path):
    from test_orientation import _dicom_series

    _dicom_series(tmp_path)
    v = make_napari_viewer()
    (layer,) = v.open(str(tmp_path), plugin="voxcast")
    # An oblique coronal series: its rows run along −S (world axis 0), its slices mostly along P
    # (axis 1), its columns mostly along L (axis 2): the layer's axes are the loader's (y, z, x).
    vol = _check_layer_matches_loader(layer, tmp_path, axes=(1, 0, 2))
    assert vol.dims == (8, 6, 5)
    assert not np.allclose(vol.direction, np.eye(3))
    np.testing.assert_allclose(layer.scale, (0.9, 2.5, 0.6), rtol=1e-6)
    v.dims.ndisplay = 3  # and it draws in 3D too


def test_reader_opens_an_ome_zarr_store_as_a_multiscale_layer(make_napari_viewer, tmp_path, cli):
    store = tmp_path / "blobs.ome.zarr"
    r = subprocess.run([cli, "generate", "sparse-blobs", "--dims", "70,50,40", "--chunk", "16", "-o", str(store)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    native = voxcast._voxcast.NativeStore.open(str(store))
    assert len(native.levels) >= 2
    v = make_napari_viewer()
    (layer,) = v.open(str(store), plugin="voxcast")
    assert layer.multiscale and len(layer.data) == len(native.levels)
    vol = voxcast.load(store)  # the full-resolution level, as `voxcast render STORE` reads it
    np.testing.assert_array_equal(np.asarray(layer.data[0]), vol.to_numpy())
    np.testing.assert_allclose(layer.scale, vol.spacing[::-1])
    np.testing.assert_allclose(layer.translate, vol.origin[::-1])
    for i, level in enumerate(layer.data):
        full = native.read_level(i, 1 << 30).to_numpy()
        assert level.shape == full.shape and level.dtype == full.dtype
        # napari slices levels: boxes, planes, steps and negative indices read what numpy would.
        for key in [(slice(None),), (3, slice(2, 9), slice(None, None, 2)), (-1, -2), (slice(1, 4), Ellipsis, 0)]:
            np.testing.assert_array_equal(level[key], full[key])


def _blob_volume():
    """An asymmetric volume: a bright blob near one corner and a dimmer bar along x."""
    vol = np.zeros((30, 40, 50), np.float32)
    vol[4:9, 6:11, 38:43] = 1.0  # the blob: z small, y small, x large
    vol[20:23, 28:31, 5:45] = 0.5  # the bar along x, far from the blob
    return vol, np.array([6.0, 8.0, 40.0])


def _centroid(img, threshold):
    g = np.asarray(img)[..., :3].astype(float).max(axis=-1)
    ys, xs = np.nonzero(g >= threshold * g.max())
    assert len(xs) > 0
    return np.array([xs.mean(), ys.mean()])


CAMERAS = [
    dict(angles=(0, 0, 0), perspective=0),
    dict(angles=(25, -35, 60), perspective=0),
    dict(angles=(-70, 20, 140), perspective=0, zoom_factor=0.7),
    dict(angles=(15, 40, -20), perspective=45),
    dict(angles=(0, 0, 90), perspective=30, orientation=("towards", "up", "right")),  # mirrored
]


@pytest.mark.parametrize("setup", CAMERAS, ids=lambda s: f"{s['angles']}-fov{s['perspective']}" + ("-flip" if "orientation" in s else ""))
def test_the_render_matches_napari_camera(viewer, setup):
    vol, blob = _blob_volume()
    layer = viewer.add_image(vol, rendering="mip", contrast_limits=(0, 1), scale=(1.5, 1.0, 0.8),
                             translate=(4.0, -10.0, 2.5), colormap="gray", interpolation3d="linear")
    viewer.dims.ndisplay = 3
    cam = viewer_camera(viewer)
    if "orientation" in setup:
        cam.orientation = setup["orientation"]
    cam.angles = setup["angles"]
    cam.perspective = setup["perspective"]
    cam.zoom *= setup.get("zoom_factor", 1.0)
    shot = viewer.screenshot(canvas_only=True, flash=False)
    assert tuple(shot.shape[:2]) == canvas_size(viewer)
    settings = RenderSettings(mode="mip", shading=False, transfer_function="napari colormap", opacity=1.0)
    img, mapping, _ = render_layer(layer, cam, canvas_size(viewer), settings, tuple(viewer.dims.displayed))
    assert img.shape[:2] == shot.shape[:2]
    assert mapping.mirror == ("orientation" not in setup)
    # The blob (the brightest thing) sits at the same place in both pictures...
    a, b = _centroid(shot, 0.9), _centroid(img, 0.9)
    print(f"blob centroid: napari {a}, voxcast {b}, difference {np.abs(a - b).max():.2f} px")
    assert np.abs(a - b).max() < 1.0, (a, b)
    # ...and at napari's own projection of its centre (orthographic: zoom × offset along right/up).
    if setup["perspective"] == 0:
        world = np.asarray(layer.data_to_world(blob))
        d = world - np.asarray(cam.center)
        right = np.cross(cam.view_direction, cam.up_direction) * (1 if str(cam.handedness).endswith("right") else -1)
        h, w = shot.shape[:2]
        expected = np.array([w / 2 + cam.zoom * d @ right, h / 2 - cam.zoom * d @ cam.up_direction]) - 0.5
        assert 10 < expected[0] < w - 10 and 10 < expected[1] < h - 10, "the blob must be in view"
        assert np.abs(b - expected).max() < 1.5, (b, expected)
    # The bar lies along the same screen direction in both (the picture is not mirrored/turned).
    bar_a, bar_b = (_bar_axis(x) for x in (shot, img))
    assert abs(float(bar_a @ bar_b)) > 0.97, (bar_a, bar_b)


def _bar_axis(img):
    """The principal direction of the dim bar's pixels (the blob masked out)."""
    g = np.asarray(img)[..., :3].astype(float).max(axis=-1)
    ys, xs = np.nonzero((g > 0.3 * g.max()) & (g < 0.8 * g.max()))
    pts = np.stack([xs, ys], 1).astype(float)
    pts -= pts.mean(0)
    _, _, vt = np.linalg.svd(pts, full_matrices=False)
    return vt[0]


def test_widget_renders_a_layer_and_saves_the_same_png(viewer, tmp_path):
    vol, _ = _blob_volume()
    viewer.add_image(vol, name="blobs", scale=(1.5, 1.0, 0.8))
    viewer.dims.ndisplay = 3
    viewer_camera(viewer).angles = (10, 30, 50)
    _dock, widget = viewer.window.add_plugin_dock_widget("voxcast", "voxcast render")
    assert widget.layer_box.currentText() == "blobs"
    widget.tf_box.setCurrentText("grayscale")
    widget.interpolation.setCurrentText("tricubic")
    widget.shading.setChecked(True)
    widget.scale.setValue(0.5)
    out = widget.render_to_layer()
    assert out.name == "voxcast: blobs" and out.rgb
    h, w = canvas_size(viewer)
    assert out.data.shape == (round(h * 0.5), round(w * 0.5), 4)
    assert out.data[..., 3].max() > 0
    png = widget.save_png(tmp_path / "view.png")
    from conftest import read_png

    np.testing.assert_array_equal(read_png(png), out.data)
    # Refused without the 3D view, with a message saying so.
    viewer.dims.ndisplay = 2
    with pytest.raises(ValueError, match="3D view"):
        widget.render_image()


def test_screenshot_of_napari_with_the_voxcast_panel(make_napari_viewer, qtbot, tmp_path):
    """The docs' picture (docs/img/napari-voxcast.png when VOXCAST_NAPARI_SCREENSHOT names it):
    napari's own 3D view, the voxcast panel beside it with its render of the same view."""
    viewer = make_napari_viewer(show=True)
    viewer.window._qt_window.resize(1500, 860)
    ml = voxcast.Volume.synthetic("marschner-lobb", size=(96, 96, 96))
    viewer.add_image(ml.to_numpy(), name="marschner-lobb", colormap="magma", rendering="mip")
    viewer.dims.ndisplay = 3
    cam = viewer_camera(viewer)
    cam.angles = (-20, 35, 120)
    cam.zoom *= 0.55
    _dock, widget = viewer.window.add_plugin_dock_widget("voxcast", "voxcast render")
    qtbot.wait(200)
    widget.tf_box.setCurrentText("napari colormap")
    widget.opacity.setValue(0.6)
    widget.shading.setChecked(True)
    widget.scale.setValue(0.5)
    widget.render_to_layer()
    qtbot.wait(200)  # the panel settles (its preview and status line) and the canvas with it
    before = canvas_size(viewer)
    out = widget.render_to_layer()
    out.visible = False  # the 3D view stays napari's; voxcast's picture is in the panel
    viewer.layers.selection.active = viewer.layers["marschner-lobb"]
    qtbot.wait(200)
    assert widget.preview.pixmap() is not None and not widget.preview.pixmap().isNull()
    assert widget.isVisible() and widget.width() > 200
    shot = viewer.screenshot(canvas_only=False, flash=False)
    assert canvas_size(viewer) == before  # the panel did not grow into the canvas
    assert shot.shape[0] > 600 and shot.shape[1] > 1200
    path = Path(os.environ.get("VOXCAST_NAPARI_SCREENSHOT") or tmp_path / "napari-voxcast.png")
    from PIL import Image as PILImage

    PILImage.fromarray(np.ascontiguousarray(shot)).save(path)
