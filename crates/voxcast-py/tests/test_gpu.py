"""The GPU path from Python: `backend="gpu"` renders on a wgpu adapter (Mesa's llvmpipe in CI)
and gives the CLI's GPU image bit for bit; "auto" falls back to the CPU with a warning when
the only adapter is a software one."""

import os
import warnings

import numpy as np
import pytest

import voxcast
from conftest import read_png, run_cli

SIZE = dict(width=64, height=48)


def _gpu_or_skip():
    """A GPU scene renders, or the test skips (fails with VOXCAST_GPU_TESTS=require)."""
    vol = voxcast.Volume.synthetic("marschner-lobb", size=(16, 16, 16))
    try:
        voxcast.Scene(vol, "marschner-lobb", width=8, height=8).render(backend="gpu")
    except RuntimeError as e:
        if os.environ.get("VOXCAST_GPU_TESTS") == "require":
            pytest.fail(f"VOXCAST_GPU_TESTS=require but the GPU path failed: {e}")
        pytest.skip(f"no GPU adapter: {e}")


@pytest.fixture(scope="module")
def ml():
    _gpu_or_skip()
    return voxcast.Volume.synthetic("marschner-lobb", size=(40, 36, 44))


@pytest.mark.parametrize("options", [
    dict(transfer_function="marschner-lobb", shading=True),
    dict(transfer_function="grayscale", mode="mip"),
    dict(transfer_function="marschner-lobb", interpolation="tricubic"),
], ids=["shaded", "mip", "tricubic"])
def test_gpu_render_is_the_clis_gpu_render_and_near_the_cpu(ml, options, cli, tmp_path):
    scene = voxcast.Scene(ml, **options, **SIZE)
    gpu = np.asarray(scene.render(backend="gpu"))
    cpu = np.asarray(scene.render(backend="cpu"))
    assert scene.replace(backend="gpu").backend_in_use.startswith("gpu:")
    scene.to_json(tmp_path / "scene.json")
    run_cli(cli, "render", tmp_path / "scene.json", "--backend", "gpu", "-o", tmp_path / "gpu.png")
    np.testing.assert_array_equal(gpu, read_png(tmp_path / "gpu.png"))
    diff = np.abs(gpu.astype(int) - cpu.astype(int))
    mse = np.mean(diff.astype(float) ** 2)
    psnr = 10 * np.log10(255.0 ** 2 / mse) if mse > 0 else np.inf
    # The parity bar of crates/voxcast-gpu/tests/parity.rs.
    assert psnr >= 40.0 and diff.max() <= 64, (psnr, diff.max())
    assert gpu[..., 3].max() > 0, "the image is not empty"


def test_auto_on_a_software_adapter_renders_on_the_cpu_and_says_so(ml):
    scene = voxcast.Scene(ml, "marschner-lobb", backend="auto", **SIZE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        image = np.asarray(scene.render())
    if scene.backend_in_use == "cpu":
        assert any("rendering on the CPU" in str(w.message) for w in caught), [str(w.message) for w in caught]
        np.testing.assert_array_equal(image, np.asarray(scene.render(backend="cpu")))
    else:  # a hardware GPU: auto took it
        assert scene.backend_in_use.startswith("gpu:")


def test_an_unknown_backend_is_refused(ml):
    with pytest.raises(ValueError, match="backend must be one of cpu, gpu, auto"):
        voxcast.Scene(ml, **SIZE).render(backend="cuda")
