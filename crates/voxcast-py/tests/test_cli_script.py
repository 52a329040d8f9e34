"""The `voxcast` command that installing the package gives: the release CLI's program, run from
the extension (`voxcast._cli:main`), with the same output, exit statuses and signal handling."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).parent / "voxcast"


@pytest.fixture(scope="module")
def script():
    """The console script pip installed next to this interpreter."""
    if not SCRIPT.exists():
        if os.environ.get("VOXCAST_WHEEL"):
            pytest.fail(f"the wheel is installed but {SCRIPT} is missing ([project.scripts] voxcast)")
        pytest.skip(f"no {SCRIPT}: the package is not installed into this interpreter's environment")
    return str(SCRIPT)


def _run(*cmd, **kw):
    return subprocess.run([*map(str, cmd)], capture_output=True, timeout=300, **kw)


def test_the_script_is_the_package_entry_point(script):
    text = Path(script).read_text()
    assert "voxcast._cli" in text and "main" in text, text


def test_version_and_help_are_the_clis(script, cli):
    for args in (["--version"], ["--help"], ["render", "--help"]):
        a, b = _run(script, *args), _run(cli, *args)
        assert a.returncode == b.returncode == 0, (args, a.stderr)
        assert a.stdout == b.stdout, args
        assert a.stderr == b.stderr == b""
    assert _run(script, "--version").stdout.decode().startswith("voxcast ")


def test_render_demo_writes_the_clis_png_bytes(script, cli, tmp_path):
    a, b = tmp_path / "script.png", tmp_path / "cli.png"
    ra = _run(script, "render", "--demo", "-o", a)
    rb = _run(cli, "render", "--demo", "-o", b)
    assert ra.returncode == rb.returncode == 0, ra.stderr.decode()
    assert a.read_bytes() == b.read_bytes()
    assert ra.stdout.replace(bytes(a), b"OUT") == rb.stdout.replace(bytes(b), b"OUT")


def test_errors_and_usage_errors_have_the_clis_status_and_message(script, cli, tmp_path):
    missing = tmp_path / "missing.nrrd"
    for args, status in ((["render", missing], 1), (["render", "--no-such-flag"], 2), ([], 2)):
        a, b = _run(script, *args), _run(cli, *args)
        assert a.returncode == b.returncode == status, (args, a.stderr)
        # clap's usage line names the program as invoked: both are called "voxcast".
        assert a.stderr == b.stderr, args
        assert a.stdout == b.stdout


@pytest.mark.skipif(not hasattr(signal, "SIGINT") or os.name != "posix", reason="POSIX signals")
def test_ctrl_c_stops_a_render_at_once(script, tmp_path):
    out = tmp_path / "big.png"
    # A frame of many seconds: the interrupt must end it, not wait for it.
    p = subprocess.Popen(
        [script, "render", "--demo", "--size", "4096x4096", "--interpolation", "tricubic", "-o", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    time.sleep(2.0)
    assert p.poll() is None, "the render ended before it could be interrupted"
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    p.wait(timeout=20)
    assert time.monotonic() - t0 < 10
    # As the binary: killed by SIGINT (the shell's status 130), no picture written.
    assert p.returncode == -signal.SIGINT, p.stderr.read()
    assert not out.exists()


@pytest.mark.skipif(not hasattr(signal, "SIGPIPE"), reason="POSIX signals")
def test_a_closed_pipe_ends_the_command_quietly(script):
    # `voxcast info --demo --json | head -c 0`: the reader goes away before the writer is done.
    p = subprocess.Popen([script, "info", "--demo", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    p.wait(timeout=120)
    err = p.stderr.read().decode()
    assert p.returncode in (0, -signal.SIGPIPE), err
    assert "panicked" not in err and "Broken pipe" not in err, err


def test_info_output_is_the_clis(script, cli):
    a, b = _run(script, "info", "--demo", "--json"), _run(cli, "info", "--demo", "--json")
    assert a.returncode == b.returncode == 0, a.stderr
    assert a.stdout == b.stdout and b'"dims"' in a.stdout
