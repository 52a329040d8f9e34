"""2D transfer functions from Python: the ``two_d`` key reaches the engine, a table of the 1D
function renders its image, primitives render, and bad specs are ValueErrors naming the key."""

import numpy as np
import pytest

import voxcast


def _volume():
    # A sphere of value 1 in 0, so boundaries have a large gradient and interiors none.
    z, y, x = np.mgrid[0:33, 0:33, 0:33].astype(np.float32)
    r = np.sqrt((x - 16.2) ** 2 + (y - 16.1) ** 2 + (z - 15.9) ** 2)
    return np.clip(10.5 - r, 0.0, 1.0).astype(np.float32)


def _scene(tf):
    return voxcast.Scene(_volume(), tf, width=32, height=32, step=0.5)


ONE_D = {"opacity": [[0.0, 0.0], [1.0, 0.3]], "color": [[0.0, [1.0, 0.5, 0.2]], [1.0, [1.0, 1.0, 1.0]]],
         "gradient_opacity": [[0.0, 0.2], [0.5, 1.0]]}


def test_a_table_of_the_1d_function_renders_its_image():
    plain = _scene(voxcast.TransferFunction.from_dict(ONE_D)).render(dtype="float32")
    table = voxcast.TransferFunction.from_dict(
        dict(ONE_D, two_d={"resolution": [4096, 1024], "gradient_range": [0, 0.5], "primitives": [{"kind": "one-d"}]}))
    assert table.two_d["primitives"] == [{"kind": "one-d"}]
    image = _scene(table).render(dtype="float32")
    assert plain[..., 3].max() > 0.1
    # Compared premultiplied: the straight colour of a pixel with alpha near 0 is noise.
    def premultiplied(a):
        a = np.asarray(a)
        return np.concatenate([a[..., :3] * a[..., 3:4], a[..., 3:4]], axis=-1)

    assert np.abs(premultiplied(image) - premultiplied(plain)).max() <= 1.0 / 255.0


def test_a_boundary_triangle_shows_the_shell_only():
    tf = voxcast.TransferFunction(two_d={"primitives": [
        {"kind": "triangle", "value": 0.5, "width": 0.6, "gradient": [0.2, 1.2], "color": [1, 1, 1], "opacity": 0.8}]})
    assert tf.to_dict()["two_d"]["primitives"][0]["kind"] == "triangle"
    a = _scene(tf).render(dtype="float32")[..., 3]
    # A hollow shell (its gradient is about 1 per voxel, inside the triangle's range): the rim,
    # crossed at a grazing angle, is more opaque than the centre, where the ray crosses the two
    # walls head-on; outside is empty.
    assert a[16, 16] > 0.05
    assert a.max() > a[16, 16]
    assert a[0, 0] == 0.0


def test_bad_two_d_specs_name_the_key():
    with pytest.raises(ValueError, match=r"two_d.primitives\[0\].width"):
        voxcast.TransferFunction(two_d={"primitives": [
            {"kind": "triangle", "value": 0.5, "width": -1, "gradient": [0, 1], "color": [1, 1, 1], "opacity": 1}]})
    with pytest.raises(ValueError, match="two_d"):
        voxcast.TransferFunction(two_d={"primitives": [{"kind": "disc"}]})
    with pytest.raises(ValueError, match="two_d.primitives"):
        voxcast.TransferFunction(two_d={"primitives": []})
