"""Multi-channel volumes from Python: ``Volume.from_channels`` shares the arrays, a scene's
``channels=`` gives each channel its transfer function, one channel renders as the plain
scene, a hidden channel as the scene without it, scene files keep every channel, and bad
values are errors naming the key."""

import json

import numpy as np
import pytest

import voxcast


def _stack(n=24):
    """Two stains: a ball (channel 0) and a shell around it (channel 1), float32 [c, z, y, x]."""
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float32)
    r = np.sqrt((x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - n / 2) ** 2)
    ball = np.clip(6.0 - r, 0.0, None) * 40.0
    shell = np.exp(-((r - 9.0) ** 2) / 2.0) * 200.0
    return np.ascontiguousarray(np.stack([ball, shell]).astype(np.float32))


def _tf(rgb, top=0.4):
    return {"space": "normalized", "opacity": [[0.0, 0.0], [0.2, 0.0], [1.0, top]], "color": [[0.0, rgb], [1.0, rgb]]}


OPTIONS = dict(width=40, height=40, shading=True)


def test_from_channels_shares_the_arrays_and_counts_them():
    stack = _stack()
    v = voxcast.Volume.from_channels(stack)
    assert v.channel_count == 2 and v.shape == stack.shape[1:]
    assert v.is_view, "the channels of a C-contiguous 4-D array are shared"
    assert np.array_equal(v.channel(1).to_numpy(), stack[1])
    assert "channels=2" in repr(v)
    with pytest.raises(ValueError, match="1 to 4"):
        voxcast.Volume.from_channels([stack[0]] * 5)
    with pytest.raises(ValueError, match="4-D array"):
        voxcast.Volume.from_channels(stack[0])


def test_one_channel_renders_as_the_plain_scene_and_two_mix():
    stack = _stack()
    plain = voxcast.Scene(stack[0], _tf([0.1, 1.0, 0.2]), **OPTIONS).render(dtype="float32")
    one = voxcast.Scene(voxcast.Volume.from_channels(stack[:1]), channels=[_tf([0.1, 1.0, 0.2])], **OPTIONS)
    assert np.array_equal(one.render(dtype="float32"), plain)
    both = voxcast.Scene(
        voxcast.Volume.from_channels(stack), channels=[_tf([0.1, 1.0, 0.2]), _tf([1.0, 0.1, 0.9])], **OPTIONS
    )
    img = both.render(dtype="float32")
    # The shell (magenta) around the ball (green): magenta pixels appear, which the ball
    # alone has none of, and the mix is more opaque.
    assert img[..., 3].sum() > plain[..., 3].sum()
    magenta = lambda im: int(((im[..., 0] > im[..., 1] + 0.1) & (im[..., 3] > 0.05)).sum())
    assert magenta(img) > 10 and magenta(plain) == 0, (magenta(img), magenta(plain))
    # Hiding the shell gives the ball alone, bit for bit.
    both.channels = [_tf([0.1, 1.0, 0.2]), {"transfer_function": _tf([1.0, 0.1, 0.9]), "visible": False}]
    assert np.array_equal(both.render(dtype="float32"), plain)
    assert both.channels[1]["visible"] is False


def test_a_scene_file_keeps_every_channel(tmp_path):
    s = voxcast.Scene(
        voxcast.Volume.from_channels(_stack()), channels=[_tf([0.1, 1.0, 0.2]), _tf([1.0, 0.1, 0.9])], **OPTIONS
    )
    s.to_json(tmp_path / "cells.json", volume_file="cells.npy")
    assert (tmp_path / "cells.npy").exists() and (tmp_path / "cells.c1.npy").exists()
    d = json.loads((tmp_path / "cells.json").read_text())
    assert d["channels"][1]["source"] == "cells.c1.npy"
    assert d.get("transfer_function", {}) == {}
    back = voxcast.Scene.from_json(tmp_path / "cells.json")
    assert back.volume.channel_count == 2
    assert np.array_equal(back.render(dtype="float32"), s.render(dtype="float32"))


def test_a_multi_channel_nrrd_loads_with_its_channels(tmp_path):
    stack = _stack(12)
    interleaved = np.ascontiguousarray(np.moveaxis(stack, 0, -1))  # [z, y, x, c]: c fastest
    header = (
        "NRRD0004\ntype: float\ndimension: 4\nsizes: 2 12 12 12\n"
        "kinds: vector domain domain domain\nendian: little\nencoding: raw\n\n"
    )
    path = tmp_path / "cells.nrrd"
    path.write_bytes(header.encode() + interleaved.astype("<f4").tobytes())
    v = voxcast.load(path)
    assert v.channel_count == 2
    assert np.array_equal(v.channel(1).to_numpy(), stack[1])
    assert np.array_equal(v.to_numpy(), stack[0])


def test_bad_channel_scenes_name_the_key():
    v = voxcast.Volume.from_channels(_stack(8))
    with pytest.raises(ValueError, match="the scene has 1 channels, the volume 2"):
        voxcast.Scene(v, channels=[_tf([1, 1, 1])]).render()
    with pytest.raises(ValueError, match="transfer_function: a multi-channel scene"):
        voxcast.Scene(v, "grayscale", channels=[_tf([1, 1, 1]), _tf([1, 0, 0])])
    with pytest.raises(ValueError, match=r"channels\[1\]: unknown key"):
        voxcast.Scene(v, channels=[_tf([1, 1, 1]), {"transfer_function": "grayscale", "colour": 1}])
    with pytest.raises(ValueError, match="render.mode"):
        voxcast.Scene(v, channels=[_tf([1, 1, 1]), _tf([1, 0, 0])], mode="mip")
