"""Material classification from Python (``voxcast.classify``): on nested spheres built at 8×
resolution and box-filtered, so every voxel's true fractions are known, the model's
boundary fractions meet the issue's bar (mean error ≤ 0.06 at noise σ = 4 % of the step)
where a hard threshold cannot; the result is the CLI's to the bit; a per-material transfer
function made from the fit renders as the scene key does."""

import json

import numpy as np
import pytest

import voxcast
from conftest import run_cli

N, FINE = 32, 8
VALUES = (0.0, 100.0, 200.0)


def _phantom(sigma=4.0, seed=7):
    """Three materials (values 0, 100, 200) as nested spheres of radii 12 and 6 voxels,
    supersampled 8× per axis; returns the noisy volume and the true fractions [z, y, x, 3]."""
    n = N * FINE
    c = (np.arange(n, dtype=np.float32) + 0.5) / FINE - N / 2
    r2 = c[:, None, None] ** 2 + c[None, :, None] ** 2 + c[None, None, :] ** 2
    inner = r2 <= 6.0 ** 2
    shell = (r2 <= 12.0 ** 2) & ~inner
    truth = np.empty((N, N, N, 3), np.float32)
    for k, mask in enumerate((~(inner | shell), shell, inner)):
        truth[..., k] = mask.reshape(N, FINE, N, FINE, N, FINE).mean(axis=(1, 3, 5))
    clean = truth @ np.array(VALUES, np.float32)
    noisy = clean + np.random.default_rng(seed).normal(0.0, sigma, clean.shape).astype(np.float32)
    return noisy.astype(np.float32), truth


def _boundary_error(estimate, truth):
    boundary = truth.max(axis=-1) < 0.999
    return 0.5 * np.abs(estimate - truth).sum(axis=-1)[boundary].mean()


def test_the_model_meets_the_fraction_bar_where_a_threshold_cannot():
    noisy, truth = _phantom()
    vol = voxcast.Volume(noisy)
    m = voxcast.classify(vol, 3)
    assert m.fractions.shape == (N, N, N, 3) and m.fractions.dtype == np.float32
    np.testing.assert_allclose(m.fractions.sum(axis=-1), 1.0, atol=1e-5)
    means = [x["mean"] for x in m.materials]
    np.testing.assert_allclose(means, VALUES, atol=3.0)
    model = _boundary_error(m.fractions, truth)
    threshold = _boundary_error(voxcast.classify(vol, 3, method="threshold").fractions, truth)
    assert model <= 0.06, f"mean boundary fraction error {model:.3f} over the bar 0.06"
    assert threshold >= 2 * model, (model, threshold)
    # Each material's volume (the sum of its fractions) against the analytic one.
    analytic = np.array([N ** 3 - 4 / 3 * np.pi * 12 ** 3, 4 / 3 * np.pi * (12 ** 3 - 6 ** 3),
                         4 / 3 * np.pi * 6 ** 3])
    np.testing.assert_allclose(m.volumes(), analytic, rtol=0.05)
    labels = m.labels()
    assert labels.dtype == np.uint8 and labels[N // 2, N // 2, N // 2] == 2 and labels[0, 0, 0] == 0


def test_the_fractions_and_model_are_the_clis(cli, tmp_path):
    noisy, _ = _phantom(seed=3)
    np.save(tmp_path / "phantom.npy", noisy)
    run_cli(cli, "classify", tmp_path / "phantom.npy", "--materials", "3",
            "-o", tmp_path / "f.npy", "--report", tmp_path / "r.json")
    m = voxcast.classify(voxcast.Volume(noisy), 3)
    np.testing.assert_array_equal(m.fractions, np.load(tmp_path / "f.npy"))
    report = json.loads((tmp_path / "r.json").read_text())
    for mine, theirs in zip(m.materials, report["materials"]):
        for key in ("mean", "sigma", "share", "volume_share"):
            assert mine[key] == pytest.approx(theirs[key], rel=1e-12), key
    assert m.mixture_shares == pytest.approx(report["mixture_shares"], rel=1e-12)


def test_a_per_material_transfer_function_renders_as_the_scene_key():
    noisy, _ = _phantom(seed=5)
    vol = voxcast.Volume(noisy)
    m = voxcast.classify(vol, 3)
    tf = m.transfer_function([[0, 0, 0], [1, 0.3, 0.2], [1, 1, 0.9]], [0.0, 0.05, 0.6],
                             names=["air", "tissue", "bone"])
    spec = tf.to_dict()["materials"]
    assert [s["name"] for s in spec["materials"]] == ["air", "tissue", "bone"]
    same = voxcast.TransferFunction(materials=spec)
    a = voxcast.Scene(vol, tf, width=48, height=48).render()
    b = voxcast.Scene(vol, same, width=48, height=48).render()
    np.testing.assert_array_equal(a, b)
    assert a[..., 3].max() > 100, "the bone core is drawn"
    # Air transparent: the corners (rays through air only) stay empty.
    assert a[0, 0, 3] == 0


def test_the_fit_plots_and_bad_arguments_are_named():
    noisy, _ = _phantom(seed=1)
    m = voxcast.classify(voxcast.Volume(noisy), 3)
    png = m._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "means=[" in repr(m)
    vol = voxcast.Volume(noisy)
    with pytest.raises(ValueError, match="materials: must be 1..=16"):
        voxcast.classify(vol, 0)
    with pytest.raises(ValueError, match="init: unknown start"):
        voxcast.classify(vol, 3, init="mri")
    with pytest.raises(ValueError, match="method: unknown method"):
        voxcast.classify(vol, 3, method="kmeans")
    with pytest.raises(TypeError, match="expected a voxcast.Volume"):
        voxcast.classify(noisy, 3)
    with pytest.raises(ValueError, match="3 materials need 3 colours"):
        m.transfer_function([[1, 1, 1]], [1.0])
