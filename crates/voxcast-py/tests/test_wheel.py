"""The installed package is the wheel a user gets: abi3, manylinux-tagged, stripped, imported from
site-packages (scripts/test-python sets VOXCAST_WHEEL to the wheel it built and installed)."""

import os
import zipfile
from pathlib import Path

import pytest

import voxcast

WHEEL = os.environ.get("VOXCAST_WHEEL")
pytestmark = pytest.mark.skipif(not WHEEL, reason="VOXCAST_WHEEL is not set (scripts/test-python sets it)")


def test_the_wheel_is_abi3_and_manylinux():
    name = Path(WHEEL).name
    assert "-cp39-abi3-" in name, name
    assert "manylinux" in name, f"{name}: not tagged manylinux (maturin's audit found a newer symbol?)"


def test_the_package_under_test_is_the_installed_wheel():
    here = Path(voxcast.__file__).resolve()
    assert "site-packages" in here.parts, here
    with zipfile.ZipFile(WHEEL) as wheel:
        ext = [i for i in wheel.infolist() if i.filename.startswith("voxcast/_voxcast")]
    assert len(ext) == 1, [i.filename for i in ext]
    installed = here.parent / Path(ext[0].filename).name
    assert installed.stat().st_size == ext[0].file_size


def test_the_extension_is_stripped():
    with zipfile.ZipFile(WHEEL) as wheel:
        ext = next(i for i in wheel.infolist() if i.filename.startswith("voxcast/_voxcast"))
        data = wheel.read(ext)
    assert b".debug_info" not in data and b".debug_line" not in data, "debug sections in the extension"
