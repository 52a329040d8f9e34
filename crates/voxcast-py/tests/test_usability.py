"""The package as a scientist meets it: progress and Ctrl-C on long renders, pictures of what
is set, warnings instead of silent surprises, errors when a value is set, IDE/mypy support."""

import _thread
import os
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

import voxcast

SIZE = dict(width=48, height=40)


@pytest.fixture(scope="module")
def ml():
    return voxcast.Volume.synthetic("marschner-lobb", size=(32, 32, 32))


def slow_scene(ml):
    return voxcast.Scene(ml, "marschner-lobb", width=192, height=192, step=0.1, shading=True,
                         interpolation="tricubic", acceleration="none")


def test_progress_reaches_the_callback(ml):
    calls = []
    slow_scene(ml).render(threads=1, progress=lambda done, total: calls.append((done, total)))
    assert calls, "a render of several hundred ms reports progress"
    assert all(0 <= d <= t and t > 0 for d, t in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


def test_ctrl_c_stops_a_long_render_and_the_scene_still_renders(ml):
    scene = slow_scene(ml)
    start = time.perf_counter()
    scene.render(threads=1, progress=False)
    full = time.perf_counter() - start
    timer = threading.Timer(full * 0.2, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        scene.render(threads=1, progress=False)
    stopped = time.perf_counter() - start
    timer.join()
    assert stopped < 0.2 * full + 0.5 and stopped < full, (stopped, full)
    assert np.asarray(scene.render(width=16, height=16)).shape == (16, 16, 4)


def test_the_progress_bar_draws_on_a_terminal_only_when_asked_or_slow(ml, capsys):
    from voxcast import _progress

    bar = _progress.Bar(force=True)
    bar(5, 10)
    bar.close()
    assert "voxcast: rendering [###############...............]  50%" in capsys.readouterr().err
    quiet = _progress.Bar()  # not forced, not a terminal, not yet a second old
    quiet(5, 10)
    quiet.close()
    assert capsys.readouterr().err == ""
    voxcast.Scene(ml, **SIZE).render()
    assert capsys.readouterr().err == "", "a quick frame, not a terminal: quiet"


def test_a_transfer_function_draws_itself(ml):
    from PIL import Image as PILImage
    import io

    tf = voxcast.TransferFunction.preset("marschner-lobb")
    bare = PILImage.open(io.BytesIO(tf._repr_png_()))
    assert bare.size == (512, 160)
    over = np.asarray(PILImage.open(io.BytesIO(tf.to_png(ml))))
    assert not np.array_equal(np.asarray(bare), over), "the histogram shows behind the curve"
    bar = tf.colorbar(width=100, height=4)
    assert bar.shape == (4, 100, 4) and bar.dtype == np.uint8
    lo_alpha, hi_alpha = tf.opacity[0][1], tf.opacity[-1][1]
    assert abs(bar[0, 0, 3] - 255 * lo_alpha) <= 4 and abs(bar[0, -1, 3] - 255 * hi_alpha) <= 4


def test_matplotlib_plot_over_the_histogram(ml):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    ax = voxcast.TransferFunction.preset("marschner-lobb").plot(ml)
    assert ax.get_ylabel() == "opacity" and ax.get_xlim() == pytest.approx(ml.range)


def test_a_volume_shows_three_slices_at_their_aspect():
    from PIL import Image as PILImage
    import io

    a = np.zeros((10, 20, 40), np.float32)  # z, y, x
    vol = voxcast.Volume(a, spacing=(1.0, 1.0, 4.0))
    img = PILImage.open(io.BytesIO(vol._repr_png_()))
    # axial 40x20 → 2:1; coronal 40 wide x 40 tall (10 slices x 4) → 1:1; sagittal 20x40 → 1:2
    assert img.size == (400 + 4 + 200 + 4 + 100, 200)


def test_nan_voxels_warn_with_their_count():
    a = np.ones((4, 4, 4), np.float32)
    a[0, 0, :3] = np.nan
    with pytest.warns(RuntimeWarning, match=r"3 NaN or infinite voxel\(s\) of 64"):
        voxcast.Volume(a)


def test_save_writes_the_format_its_name_says(ml, tmp_path):
    from PIL import Image as PILImage

    scene = voxcast.Scene(ml, "marschner-lobb", **SIZE)
    scene.save(tmp_path / "view.jpg")
    with PILImage.open(tmp_path / "view.jpg") as im:
        assert (im.format, im.mode, im.size) == ("JPEG", "RGB", (48, 40))
    scene.render().save(tmp_path / "view.tif")
    with PILImage.open(tmp_path / "view.tif") as im:
        assert (im.format, im.mode) == ("TIFF", "RGBA")
    with pytest.raises(ValueError, match="cannot tell the image format"):
        scene.render().save(tmp_path / "view.xyz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["view.jpg", "view.tif"]


def test_camera_errors_come_when_the_camera_is_set(ml):
    with pytest.raises(ValueError, match=r"camera\.up.*non-zero"):
        voxcast.Scene(ml, camera=voxcast.Camera(up=(0, 0, 0)))
    with pytest.raises(ValueError, match=r"camera\.up.*parallel"):
        voxcast.Scene(ml, camera=voxcast.Camera(direction=(0, 0, 2), up=(0, 0, 1)))
    scene = voxcast.Scene(ml, **SIZE)
    before = scene.camera
    with pytest.raises(ValueError, match="coincide"):
        scene.camera = voxcast.Camera.look_at(eye=ml.center)
    assert scene.camera == before, "a refused camera leaves the scene as it was"


def test_projections_get_a_full_window_by_default():
    a = np.zeros((8, 8, 8), np.float32)
    a[2:6, 2:6, 2:6] = 1.0
    vol = voxcast.Volume(a)
    mip = np.asarray(voxcast.Scene(vol, mode="mip", **SIZE).render())
    assert mip[..., 3].max() == 255 and mip[..., :3].max() == 255
    dim = np.asarray(voxcast.Scene(vol, "grayscale", mode="mip", **SIZE).render())
    assert dim[..., 3].max() == 51, "the grayscale preset itself is unchanged"
    switched = voxcast.Scene(vol, **SIZE)
    switched.mode = "mip"
    np.testing.assert_array_equal(np.asarray(switched.render()), mip)


def test_scene_json_of_a_file_volume_survives_moving_the_json(tmp_path):
    vol = voxcast.Volume(np.arange(64, dtype=np.float32).reshape(4, 4, 4))
    np.save(tmp_path / "v.npy", vol.to_numpy())
    scene = voxcast.Scene(voxcast.load(tmp_path / "v.npy"), **SIZE)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    scene.to_json(tmp_path / "a" / "scene.json")
    (tmp_path / "a" / "scene.json").rename(tmp_path / "b" / "scene.json")
    moved = voxcast.Scene.from_json(tmp_path / "b" / "scene.json")
    np.testing.assert_array_equal(np.asarray(moved.render()), np.asarray(scene.render()))


def test_mypy_sees_the_scene_options(tmp_path):
    pytest.importorskip("mypy")
    snippet = tmp_path / "use.py"
    snippet.write_text(
        "import numpy as np\nimport voxcast\n"
        "s = voxcast.Scene(np.zeros((4, 4, 4), np.float32), mode='mip', width=64, step=0.5)\n"
        "m: str = s.mode\ns.step = 0.25\nw: int = s.width\n"
        "c = voxcast.Camera(view='anterior')\nv = voxcast.Volume.from_affine(np.zeros((2, 2, 2)), np.eye(4))\n"
        "s.render(backend='cpu', progress=False)\n"
    )
    r = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--ignore-missing-imports", str(snippet)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
