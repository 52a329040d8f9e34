"""The installed package is the wheel a user gets: abi3, manylinux-tagged, stripped, imported from
site-packages (scripts/test-python sets VOXCAST_WHEEL to the wheel it built and installed)."""

import os
import struct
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
        ext = [i for i in wheel.infolist() if i.filename.startswith("voxcast/_voxcast") and i.filename.endswith(".so")]
    assert len(ext) == 1, [i.filename for i in ext]
    installed = here.parent / Path(ext[0].filename).name
    assert installed.stat().st_size == ext[0].file_size


def elf_section_names(data):
    """The section names of a 64-bit little-endian ELF file."""
    assert data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1, "not a 64-bit little-endian ELF"
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    def header(i):
        name, _type, _flags, _addr, offset, size = struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize)
        return name, offset, size
    _, str_off, str_size = header(shstrndx)
    table = data[str_off : str_off + str_size]
    return [table[n : table.index(b"\0", n)].decode() for n, _, _ in map(header, range(shnum))]


def test_the_extension_is_stripped():
    with zipfile.ZipFile(WHEEL) as wheel:
        ext = next(i for i in wheel.infolist() if i.filename.startswith("voxcast/_voxcast") and i.filename.endswith(".so"))
        data = wheel.read(ext)
    names = elf_section_names(data)
    assert ".text" in names and ".dynsym" in names
    assert not [n for n in names if n.startswith(".debug") or n == ".symtab"], names


def test_the_wheel_ships_the_command_and_the_napari_plugin():
    with zipfile.ZipFile(WHEEL) as wheel:
        names = wheel.namelist()
        entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        text = wheel.read(entry_points).decode()
    assert "voxcast/_cli.py" in names
    assert "voxcast/napari/napari.yaml" in names and "voxcast/napari/_reader.py" in names
    import configparser

    groups = configparser.ConfigParser()
    groups.read_string(text)
    assert dict(groups["console_scripts"]) == {"voxcast": "voxcast._cli:main"}, text
    assert dict(groups["napari.manifest"]) == {"voxcast": "voxcast.napari:napari.yaml"}, text
