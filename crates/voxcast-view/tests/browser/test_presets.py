"""Imported presets on the viewer's page (`voxcast view --preset-file FILE`): a 3D Slicer
preset and a ParaView colour map appear in the page's lists beside the built-in ones, and
choosing them changes the image (and, for the Slicer preset, the shading controls).

The files are written here in each program's format with values made up for the test; with
`scripts/fetch-data slicer-presets` the real presets.xml is also listed.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import os

import pytest

from test_page import Server, final_png, open_page, wait_final, browser  # noqa: F401 (fixture)

SLICER = """<?xml version="1.0"?>
<MRML>
  <VolumeProperty name="Test-Shells" scalarOpacity="8 0 0 0.45 0 0.5 0.8 0.55 0"
    colorTransfer="8 0 0.2 0.4 1 1 1 0.6 0.2" shade="1" ambient="0.35" diffuse="0.55"
    specular="0.45" specularPower="20" interpolation="0"/>
</MRML>
"""

PARAVIEW = """[{"Name": "Test Red Blue", "ColorSpace": "Diverging",
  "RGBPoints": [0, 0.8, 0.1, 0.1, 1, 0.1, 0.1, 0.8]}]"""


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    d = tmp_path_factory.mktemp("presets")
    (d / "mine.xml").write_text(SLICER)
    (d / "maps.json").write_text(PARAVIEW)
    args = ["--demo", "--size", "192", "--preset-file", str(d / "mine.xml"),
            "--preset-file", str(d / "maps.json")]
    real = os.path.join(os.environ.get("VOXCAST_DATA", os.path.expanduser("~/.cache/voxcast/data")),
                        "slicer-presets", "presets.xml")
    if os.path.exists(real):
        args += ["--preset-file", real]
    s = Server(*args)
    s.real = os.path.exists(real)
    yield s
    s.close()


def options(page, select):
    return page.evaluate(f"Array.from(document.querySelectorAll('#{select} option')).map(o => o.value)")


def test_an_imported_slicer_preset_is_listed_and_applies_with_its_lighting(browser, imported):
    page = open_page(browser, imported.url)
    names = options(page, "preset")
    assert "grayscale" in names and "Test-Shells" in names, names
    group = page.evaluate("document.querySelector('#preset option[value=\"Test-Shells\"]').parentElement.label")
    assert group == "mine.xml"
    first_id = page.evaluate("window.voxcast.lastFinal.id")
    before = final_png(page)
    page.select_option("#preset", "Test-Shells")
    wait_final(page, first_id)
    state = page.evaluate("window.voxcast.state()")
    tf = state["transfer_function"]
    assert tf["space"] == "data"
    assert tf["opacity"] == [[0, 0], [0.45, 0], [0.5, 0.8], [0.55, 0]]
    assert tf["color"] == [[0, [0.2, 0.4, 1]], [1, [1, 0.6, 0.2]]]
    shading = state["render"]["shading"]
    assert shading["enabled"] and shading["ambient"] == 0.35 and shading["shininess"] == 20
    assert state["render"]["interpolation"] == "nearest"
    assert page.evaluate("document.getElementById('ambient').value") == "0.35"
    assert page.evaluate("document.getElementById('interpolation').value") == "nearest"
    assert final_png(page) != before, "the image changed"
    assert not page.evaluate("window.voxcast.errors"), "no server errors"
    page.close()


def test_an_imported_colour_map_recolours_the_function(browser, imported):
    page = open_page(browser, imported.url)
    assert "Test Red Blue" in options(page, "colormap")
    first_id = page.evaluate("window.voxcast.lastFinal.id")
    before = final_png(page)
    page.select_option("#colormap", "Test Red Blue")
    wait_final(page, first_id)
    color = page.evaluate("window.voxcast.state().transfer_function.color")
    assert len(color) > 2, "resampled from the diverging space"
    # The ends are the file's colours (to the Lab round trip's rounding).
    assert max(abs(a - b) for a, b in zip(color[0][1], [0.8, 0.1, 0.1])) < 1e-4, color[0]
    assert color[-1][1] == [0.1, 0.1, 0.8]
    assert final_png(page) != before
    page.close()


def test_slicers_own_presets_are_listed_when_fetched(browser, imported):
    if not imported.real:
        pytest.skip("no slicer-presets data set (scripts/fetch-data slicer-presets)")
    page = open_page(browser, imported.url)
    names = options(page, "preset")
    for n in ["CT-Bone", "CT-Soft-Tissue", "MR-Default"]:
        assert n in names, n
    page.close()
