"""Label maps from Python: ``labels=`` takes a numpy array (shared, not copied), a file or the
scene key's dict; the labels reach the engine, hidden labels vanish, and bad values are
errors naming the key."""

import numpy as np
import pytest

import voxcast


def _balls(n=24):
    z, y, x = np.mgrid[0:n, 0:n, 0:n]
    ids = np.zeros((n, n, n), dtype=np.uint8)
    ids[(x - 7) ** 2 + (y - 12) ** 2 + (z - 12) ** 2 <= 25] = 1
    ids[(x - 17) ** 2 + (y - 12) ** 2 + (z - 12) ** 2 <= 25] = 2
    intensity = (ids > 0).astype(np.float32) * 100.0
    return intensity, ids


def _scene(labels, **options):
    intensity, _ = _balls()
    tf = {"space": "data", "opacity": [[0.0, 0.0], [50.0, 0.0], [60.0, 0.5]], "color": [[0.0, [1.0, 1.0, 1.0]]]}
    camera = {"projection": "orthographic", "direction": [0.0, 0.0, -1.0], "up": [0.0, 1.0, 0.0]}
    return voxcast.Scene(intensity, tf, camera=camera, width=32, height=32, labels=labels, **options)


def test_a_label_array_colours_its_balls_and_hidden_labels_vanish():
    _, ids = _balls()
    entries = {"1": {"color": [1, 0, 0]}, "2": {"color": [0, 0, 1]}}
    s = _scene({"array": ids, "entries": entries})
    assert s.labels["source"] == "<array>" and s.labels["mode"] == "labels"
    img = s.render(dtype="float32")
    red = (img[..., 0] > 0.5) & (img[..., 2] < 0.01)
    blue = (img[..., 2] > 0.5) & (img[..., 0] < 0.01)
    assert red.sum() > 20 and blue.sum() > 20
    # The camera's direction points from the target to the eye: the eye is on -z looking along
    # +z with y up, so +x runs to the left and red (x = 7) shows right of blue (x = 17).
    assert np.nonzero(red)[1].mean() > np.nonzero(blue)[1].mean()
    s.labels = {"array": ids, "entries": {"1": {"color": [1, 0, 0]}, "2": {"visible": False}}}
    hidden = s.render(dtype="float32")
    assert (hidden[..., 2] < 0.01).all()
    assert np.array_equal(hidden[red], img[red])
    # Colorize: the transfer function's opacity with the labels' colours.
    c = _scene({"array": ids, "mode": "colorize", "entries": entries}).render(dtype="float32")
    plain = _scene(None).render(dtype="float32")
    assert np.allclose(c[..., 3], plain[..., 3], atol=1e-5)


def test_a_label_file_renders_like_the_array(tmp_path):
    _, ids = _balls()
    path = tmp_path / "seg.npy"
    np.save(path, ids)
    from_file = _scene(str(path)).render()
    from_array = _scene(ids).render()
    assert np.array_equal(from_file, from_array)
    assert from_array[..., 3].max() > 0


def test_bad_labels_name_the_key():
    _, ids = _balls()
    with pytest.raises(ValueError, match="labels: the array's shape"):
        _scene(ids[:-1])
    with pytest.raises(ValueError, match="label ids must be integers"):
        _scene(ids.astype(np.float32))
    with pytest.raises(ValueError, match=r"labels.entries.\"x\""):
        _scene({"array": ids, "entries": {"x": {}}})
    with pytest.raises(ValueError, match="labels: label maps render in composite mode"):
        _scene(ids, mode="mip")
    with pytest.raises(ValueError, match="numpy array, which a scene file cannot hold"):
        _scene(ids).to_json("/tmp/never.json")
