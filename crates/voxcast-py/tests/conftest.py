"""Shared fixtures: the CLI binary, small scenes, decoding PNGs."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]


def _find_cli():
    env = os.environ.get("VOXCAST_CLI")
    if env:
        return env
    for target in (os.environ.get("CARGO_TARGET_DIR"), REPO / "target"):
        if target:
            p = Path(target) / "release" / "voxcast"
            if p.exists():
                return str(p)
    return shutil.which("voxcast")


@pytest.fixture(scope="session")
def cli():
    """Path of the `voxcast` binary (VOXCAST_CLI, else target/release/voxcast). Missing: the
    test is skipped, or fails when VOXCAST_REQUIRE_CLI=1 (scripts/test-python sets it)."""
    path = _find_cli()
    if not path or not os.path.exists(path):
        if os.environ.get("VOXCAST_REQUIRE_CLI") == "1":
            pytest.fail("VOXCAST_REQUIRE_CLI=1 but no voxcast binary found (set VOXCAST_CLI)")
        pytest.skip("no voxcast CLI binary (build it: cargo build --release -p voxcast-cli)")
    return path


def run_cli(cli, *args):
    """Runs the CLI; fails the test with its stderr on a non-zero exit."""
    r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"voxcast {' '.join(map(str, args))} failed:\n{r.stderr}"
    return r


def read_png(path):
    """Decodes a PNG with Pillow into an (H, W, C) uint8 array (no mode conversion)."""
    from PIL import Image as PILImage

    with PILImage.open(path) as im:
        assert im.mode in ("RGB", "RGBA"), im.mode
        return np.asarray(im).copy()


def rss_bytes():
    """Resident set size of this process (Linux)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def thread_count():
    """OS threads of this process (Linux)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("Threads:"):
                return int(line.split()[1])
    raise RuntimeError("no Threads line")
