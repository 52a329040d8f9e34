"""Clipping from Python: the ``clip`` option reaches the engine, cuts the image, and bad values
are ValueErrors naming the key."""

import numpy as np
import pytest

import voxcast


def _scene(**options):
    data = np.ones((17, 17, 17), dtype=np.float32)
    tf = {"space": "data", "opacity": [[0.0, 0.1]], "color": [[0.0, [1.0, 1.0, 1.0]]], "unit_distance": 1.0}
    camera = {"projection": "orthographic", "direction": [1.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0]}
    return voxcast.Scene(data, tf, camera=camera, width=16, height=16, early_termination=1.0, **options)


def test_a_whole_box_crop_changes_nothing_and_a_plane_cuts():
    plain = _scene().render()
    whole = _scene(clip={"crop": {"space": "index", "bounds": [0, 16, 0, 16, 0, 16]}}).render()
    assert np.array_equal(plain, whole)
    # Keep x ≤ 8 (index = world here, spacing 1): the rays along −x keep half the cube.
    cut = _scene(clip={"planes": [[-1.0, 0.0, 0.0, 8.0]]})
    assert cut.clip["planes"] == [[-1.0, 0.0, 0.0, 8.0]]
    a = cut.render(dtype="float32")[..., 3]
    full = _scene().render(dtype="float32")[..., 3]
    centre = (8, 8)
    mu = -np.log(0.9)
    assert abs(full[centre] - (1 - np.exp(-mu * 16))) < 2e-3
    assert abs(a[centre] - (1 - np.exp(-mu * 8))) < 2e-3


def test_bad_clips_name_the_key():
    with pytest.raises(ValueError, match=r"render.clip.planes\[0\]"):
        _scene(clip={"planes": [[0, 0, 0, 1]]})
    s = _scene()
    with pytest.raises(ValueError, match="render.clip.crop.bounds"):
        s.clip = {"crop": {"bounds": [1, 0, 0, 1, 0, 1]}}
