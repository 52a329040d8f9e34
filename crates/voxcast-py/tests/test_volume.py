"""Volumes from numpy: zero copy, layouts, every dtype, bad input."""

import gc
import subprocess
import sys

import numpy as np
import pytest

import voxcast
from conftest import rss_bytes

SIZE = dict(width=48, height=40)


def ramp(shape=(12, 14, 16), dtype=np.float32):
    z, y, x = np.indices(shape)
    return (x + 2 * y + 3 * z).astype(dtype)  # 0..74 at the default shape: fits int8


def render(array, **kw):
    return np.asarray(voxcast.Scene(voxcast.Volume(array, **kw), "grayscale", mode="mip", **SIZE).render())


@pytest.mark.parametrize("dtype", voxcast.DTYPES)
def test_every_engine_dtype_is_viewed_without_copy(dtype):
    a = ramp(dtype=dtype)
    vol = voxcast.Volume(a)
    assert vol.is_view and vol.dtype == np.dtype(dtype)
    assert vol._data_ptr == a.ctypes.data
    assert vol.to_numpy() is a
    assert vol.shape == (12, 14, 16) and vol.dims == (16, 14, 12)
    assert vol.range == (0.0, float(15 + 2 * 13 + 3 * 11))
    img = render(a)
    assert img[..., 3].max() > 0


@pytest.mark.parametrize(
    "make, equivalent",
    [
        (lambda a: a.astype(bool), lambda a: a.astype(bool).astype(np.uint8)),
        (lambda a: a.astype(np.float16), lambda a: a.astype(np.float16).astype(np.float32)),
        (lambda a: a.astype(np.int64), lambda a: a.astype(np.int32)),
        (lambda a: a.astype(np.uint64), lambda a: a.astype(np.uint32)),
        (lambda a: a.astype(">f4"), lambda a: a.astype("<f4")),
        (lambda a: a.astype(">i2"), lambda a: a.astype("<i2")),
    ],
    ids=["bool", "float16", "int64", "uint64", "big-endian-f32", "big-endian-i16"],
)
def test_other_dtypes_are_converted(make, equivalent):
    a = ramp() % 50  # non-negative, every conversion exact
    src, ref = make(a), equivalent(a)
    vol = voxcast.Volume(src)
    assert not vol.is_view and vol.dtype == ref.dtype.newbyteorder("=")
    np.testing.assert_array_equal(render(src), render(ref))


def test_int64_beyond_int32_becomes_float64():
    a = ramp(dtype=np.int64) * (2**40)
    vol = voxcast.Volume(a)
    assert vol.dtype == np.float64 and vol.range[1] == float(a.max())


@pytest.mark.parametrize("dtype", [np.complex64, object, "U3", "datetime64[s]"])
def test_unsupported_dtypes_raise(dtype):
    with pytest.raises(ValueError, match="not a voxel type"):
        voxcast.Volume(np.zeros((4, 4, 4), dtype=dtype))


def test_fortran_order_renders_like_c_order():
    a = ramp(dtype=np.float32)
    f = np.asfortranarray(a)
    assert not f.flags.c_contiguous
    vol = voxcast.Volume(f)
    assert not vol.is_view
    np.testing.assert_array_equal(vol.to_numpy(), a)
    np.testing.assert_array_equal(render(f), render(a))


def test_strided_and_transposed_views_render_like_their_copies():
    big = ramp((24, 14, 32), dtype=np.uint16)
    view = big[::2, :, 1::2]
    assert not view.flags.c_contiguous
    np.testing.assert_array_equal(render(view), render(np.ascontiguousarray(view)))
    # A transposed view with the same logical [z, y, x] content as a C array.
    a = ramp(dtype=np.float32)
    t = np.ascontiguousarray(a.transpose(2, 1, 0)).transpose(2, 1, 0)
    assert t.shape == a.shape and not t.flags.c_contiguous
    np.testing.assert_array_equal(render(t), render(a))
    # A reversed axis is a negative stride.
    np.testing.assert_array_equal(render(a[::-1]), render(np.ascontiguousarray(a[::-1])))


def test_spacing_and_origin_are_xyz():
    a = ramp()
    vol = voxcast.Volume(a, spacing=(0.5, 1.0, 2.0), origin=(1, 2, 3))
    assert vol.spacing == (0.5, 1.0, 2.0) and vol.origin == (1.0, 2.0, 3.0)
    assert vol.bounds == ((1.0, 2.0, 3.0), (1 + 15 * 0.5, 2 + 13 * 1.0, 3 + 11 * 2.0))
    # Anisotropic spacing changes the picture; swapping the axes' spacing changes it again.
    assert not np.array_equal(render(a, spacing=(0.5, 1.0, 2.0)), render(a, spacing=(2.0, 1.0, 0.5)))
    same = vol.with_spacing((1, 1, 1))
    assert same._data_ptr == vol._data_ptr and same.spacing == (1.0, 1.0, 1.0)


def test_zero_copy_of_a_256_cubed_array_costs_no_second_64_mib():
    a = np.empty((256, 256, 256), dtype=np.float32)
    a[...] = np.linspace(0, 1, 256, dtype=np.float32)  # touch every page
    gc.collect()
    before = rss_bytes()
    vol = voxcast.Volume(a, spacing=(1, 1, 1))
    img = voxcast.Scene(vol, "grayscale", mode="mip", width=32, height=32).render()
    grown = rss_bytes() - before
    assert vol._data_ptr == a.ctypes.data and vol.is_view
    assert grown < 16 * 2**20, f"RSS grew by {grown / 2**20:.1f} MiB wrapping and rendering a 64 MiB array"
    assert np.asarray(img)[..., 3].max() > 0
    # The copy path, for contrast, does cost the array's size. Measured in a fresh process:
    # this one's heap may hold pages freed by earlier tests, which a copy reuses without
    # growing the resident set.
    code = (
        "import os, numpy as np, voxcast\n"
        "def rss():\n"
        "    return int(open('/proc/self/statm').read().split()[1]) * os.sysconf('SC_PAGE_SIZE')\n"
        "a = np.asfortranarray(np.ones((256, 256, 256), dtype=np.float32))\n"
        "before = rss()\n"
        "copied = voxcast.Volume(a)\n"
        "print(rss() - before, copied.is_view)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    grown, is_view = out.stdout.split()
    assert int(grown) > 48 * 2**20 and is_view == "False", out.stdout


def test_volume_keeps_its_array_alive_and_numpy_refuses_to_resize_it():
    def make():
        a = ramp(dtype=np.float32)
        return voxcast.Volume(a), a.copy()

    vol, copy = make()
    gc.collect()
    np.testing.assert_array_equal(vol.to_numpy(), copy)
    np.testing.assert_array_equal(
        np.asarray(voxcast.Scene(vol, "grayscale", mode="mip", **SIZE).render()), render(copy)
    )
    a = ramp(dtype=np.float32)
    before = sys.getrefcount(a)
    v = voxcast.Volume(a)
    assert sys.getrefcount(a) > before
    with pytest.raises(ValueError):
        a.resize((2, 2, 2))  # numpy will not move a buffer that is referenced
    del v


@pytest.mark.parametrize(
    "array, message",
    [
        (np.zeros((4, 4)), "3-D array"),
        (np.zeros((2, 3, 4, 5)), "3-D array"),
        (np.zeros((0, 4, 4), np.float32), "empty"),
        (np.full((4, 4, 4), np.nan, np.float32), "no finite voxel value"),
        (np.full((4, 4, 4), np.inf), "no finite voxel value"),
        ([[1, 2], [3, 4]], "3-D array"),
    ],
    ids=["2d", "4d", "empty", "nan-only", "inf-only", "nested-list-2d"],
)
def test_bad_arrays_raise_value_error(array, message):
    with pytest.raises(ValueError, match=message):
        voxcast.Volume(array)


def test_bad_geometry_and_flat_volumes():
    with pytest.raises(ValueError, match="spacing"):
        voxcast.Volume(ramp(), spacing=(1, -1, 1))
    with pytest.raises(ValueError, match="spacing"):
        voxcast.Volume(ramp(), spacing=(1, 1))
    with pytest.raises(ValueError, match="origin"):
        voxcast.Volume(ramp(), origin=(0, np.nan, 0))
    flat = voxcast.Scene(voxcast.Volume(np.ones((1, 8, 8), np.float32)), "grayscale", **SIZE)
    with pytest.raises(ValueError, match="flat"):
        flat.render()


def test_some_nan_voxels_render():
    a = ramp()
    a[0, 0, :5] = np.nan
    vol = voxcast.Volume(a)
    assert vol.non_finite_count == 5 and np.isfinite(vol.range).all()
    assert render(a)[..., 3].max() > 0


def test_synthetic_volumes():
    vol = voxcast.Volume.synthetic("marschner-lobb", size=(9, 10, 11), dtype="uint8")
    assert vol.shape == (11, 10, 9) and vol.dtype == np.uint8 and not vol.is_view
    assert vol.bounds == ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    assert vol.source == {"source": "marschner-lobb", "size": [9, 10, 11], "dtype": "uint8"}
    arr = vol.to_numpy()
    assert arr.shape == (11, 10, 9) and arr.dtype == np.uint8
    with pytest.raises(ValueError, match="not a synthetic generator"):
        voxcast.Volume.synthetic("nonsense")
    with pytest.raises(ValueError, match="volume.dtype"):
        voxcast.Volume.synthetic("sphere", dtype="int32")
    with pytest.raises(ValueError, match="volume.size"):
        voxcast.Volume.synthetic("sphere", size=(1, 4, 4))


def test_load_npy_is_memory_mapped(tmp_path):
    a = ramp(dtype=np.int16)
    np.save(tmp_path / "v.npy", a)
    vol = voxcast.load(tmp_path / "v.npy", spacing=(1, 2, 3))
    assert isinstance(vol.to_numpy(), np.memmap) and vol.spacing == (1.0, 2.0, 3.0)
    assert vol.source["source"] == str((tmp_path / "v.npy").resolve())
    np.testing.assert_array_equal(render(vol.to_numpy(), spacing=(1, 2, 3)), render(a, spacing=(1, 2, 3)))
    np.save(tmp_path / "f.npy", np.asfortranarray(a))
    np.testing.assert_array_equal(voxcast.load(tmp_path / "f.npy").to_numpy(), a)


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        voxcast.load(tmp_path / "missing.npy")
    (tmp_path / "ct.nii.gz").write_bytes(b"\x1f\x8b not really")
    with pytest.raises(OSError, match="ct.nii.gz"):
        voxcast.load(tmp_path / "ct.nii.gz")
    (tmp_path / "bad.npy").write_bytes(b"not numpy")
    with pytest.raises(OSError, match="bad.npy"):
        voxcast.load(tmp_path / "bad.npy")
    np.save(tmp_path / "flat.npy", np.zeros((3, 3)))
    with pytest.raises(ValueError, match="3-D"):
        voxcast.load(tmp_path / "flat.npy")


def test_load_reads_the_engine_formats(tmp_path):
    """A volume converted to NRRD and NIfTI by the CLI loads back with the same voxels."""
    import os
    import subprocess

    cli = os.environ.get("VOXCAST_CLI")
    if not cli:
        pytest.skip("VOXCAST_CLI not set (scripts/test-python sets it)")
    a = (np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6) * 7 - 300).astype(np.int16)
    np.save(tmp_path / "a.npy", a)
    for name in ["a.nrrd", "a.nii.gz"]:
        subprocess.run([cli, "convert", str(tmp_path / "a.npy"), str(tmp_path / name)], check=True, capture_output=True)
        v = voxcast.load(tmp_path / name)
        assert v.dtype == np.int16
        assert v.shape == (4, 5, 6)
        np.testing.assert_array_equal(v.to_numpy(), a)
