"""Preset files from Python: a 3D Slicer ``presets.xml`` entry and a ParaView colour map
through ``TransferFunction.from_preset_file`` (and the ``preset_file`` / ``colormap``
keywords) resolve to the file's points and render as the CLI renders ``--preset-file``."""

import numpy as np
import pytest

import voxcast
from conftest import read_png, run_cli

SLICER = """<?xml version="1.0"?>
<MRML>
  <VolumeProperty name="Test-Shells" scalarOpacity="8 0 0 0.45 0 0.5 0.8 0.55 0"
    colorTransfer="8 0 0.2 0.4 1 1 1 0.6 0.2" shade="0" interpolation="1"/>
</MRML>
"""

PARAVIEW = """[{"Name": "Test Red Blue", "ColorSpace": "RGB",
  "RGBPoints": [0, 0.8, 0.1, 0.1, 1, 0.1, 0.1, 0.8]}]"""


def test_a_slicer_preset_resolves_to_its_points_and_renders_as_the_cli(cli, tmp_path, monkeypatch):
    (tmp_path / "mine.xml").write_text(SLICER)
    monkeypatch.chdir(tmp_path)
    tf = voxcast.TransferFunction.from_preset_file("mine.xml", "Test-Shells")
    assert tf.space == "data"
    assert [list(p) for p in tf.opacity] == [[0, 0], [0.45, 0], [0.5, 0.8], [0.55, 0]]
    assert tf.to_dict()["preset_file"] == str(tmp_path / "mine.xml"), "made absolute"
    vol = voxcast.Volume.synthetic("marschner-lobb", size=(41, 41, 41))
    scene = voxcast.Scene(vol, tf, width=48, height=48, interpolation="trilinear")
    scene.to_json(tmp_path / "scene.json")
    run_cli(cli, "render", tmp_path / "scene.json", "-o", tmp_path / "cli.png")
    np.testing.assert_array_equal(np.asarray(scene.render()), read_png(tmp_path / "cli.png"))


def test_a_paraview_map_colours_the_grayscale_ramp(tmp_path):
    (tmp_path / "maps.json").write_text(PARAVIEW)
    tf = voxcast.TransferFunction.from_preset_file(tmp_path / "maps.json", "Test Red Blue")
    assert tf.to_dict()["colormap"]["name"] == "Test Red Blue"
    first, last = tf.color[0][1], tf.color[-1][1]
    assert np.allclose(first, [0.8, 0.1, 0.1]) and np.allclose(last, [0.1, 0.1, 0.8])
    assert tf.opacity == voxcast.TransferFunction.preset("grayscale").opacity


def test_unknown_entries_and_files_are_named(tmp_path):
    (tmp_path / "mine.xml").write_text(SLICER)
    with pytest.raises(ValueError, match="no entry 'CT-Bone'.*Test-Shells"):
        voxcast.TransferFunction.from_preset_file(tmp_path / "mine.xml", "CT-Bone")
    with pytest.raises(OSError):
        voxcast.TransferFunction.from_preset_file(tmp_path / "missing.xml", "x")
