"""Volumes with their orientation: from_affine / from_nibabel / from_sitk / from_pydicom_series
give the grid voxcast's own readers give for the same file, and anatomical views use it."""

import numpy as np
import pytest

import voxcast
from conftest import read_png, run_cli


def asymmetric(shape=(7, 6, 5)):
    """Values that tell every axis and direction apart (array [i, j, k], nibabel's order)."""
    i, j, k = np.meshgrid(*(np.arange(n) for n in shape), indexing="ij")
    return (100 * i + 10 * j + k).astype(np.int16)


def test_from_affine_takes_spacing_origin_and_direction_into_lps():
    data = asymmetric()
    affine = np.array([[0, 0, 3.0, 10], [2.0, 0, 0, 20], [0, -4.0, 0, 30], [0, 0, 0, 1]])  # RAS
    v = voxcast.Volume.from_affine(data, affine)
    assert v.dims == data.shape and v.shape == data.shape[::-1]
    assert v.spacing == (2.0, 4.0, 3.0)
    assert v.origin == (-10.0, -20.0, 30.0)  # RAS → LPS flips x and y
    np.testing.assert_allclose(v.direction, [[0, -1, 0], [0, 0, -1], [-1, 0, 0]])
    # voxel (i, j, k) is array[k, j, i] in voxcast's layout
    np.testing.assert_array_equal(v.to_numpy()[4, 3, 2], data[2, 3, 4])
    lps = voxcast.Volume.from_affine(data.transpose(2, 1, 0), np.diag([1.0, 2.0, 3.0, 1.0]), space="LPS", axes="kji")
    assert lps.spacing == (1.0, 2.0, 3.0) and lps.direction == ((1, 0, 0), (0, 1, 0), (0, 0, 1))


@pytest.mark.parametrize("bad, message", [
    (np.zeros((3, 3)), "4x4"),
    (np.diag([1.0, 0.0, 1.0, 1.0]), "non-zero step"),
    (np.full((4, 4), np.nan), "finite"),
])
def test_from_affine_refuses_unusable_matrices(bad, message):
    with pytest.raises(ValueError, match=message):
        voxcast.Volume.from_affine(asymmetric(), bad)


def test_from_nibabel_equals_voxcasts_nifti_reader(tmp_path):
    nib = pytest.importorskip("nibabel")
    affine = np.array([[-0.8, 0, 0, 40.0], [0, 0, 1.5, -12.0], [0, 1.2, 0, 7.0], [0, 0, 0, 1]])
    path = tmp_path / "oblique.nii.gz"
    nib.save(nib.Nifti1Image(asymmetric(), affine), path)
    a = voxcast.Volume.from_nibabel(nib.load(path))
    b = voxcast.load(path)
    assert (a.dims, a.dtype) == (b.dims, b.dtype)
    np.testing.assert_allclose(a.spacing, b.spacing, rtol=1e-6)
    np.testing.assert_allclose(a.origin, b.origin, atol=1e-5)
    np.testing.assert_allclose(a.direction, b.direction, atol=1e-6)
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


def test_from_sitk_equals_voxcasts_reader(tmp_path):
    sitk = pytest.importorskip("SimpleITK")
    image = sitk.GetImageFromArray(asymmetric().transpose(2, 1, 0).copy())  # sitk arrays are [z, y, x]
    image.SetSpacing((0.5, 0.7, 2.0))
    image.SetOrigin((-3.0, 4.0, 5.0))
    image.SetDirection((0, 1, 0, -1, 0, 0, 0, 0, 1))  # row-major; columns are the axes
    path = tmp_path / "rotated.mha"
    sitk.WriteImage(image, str(path))
    a = voxcast.Volume.from_sitk(image)
    b = voxcast.load(path)
    assert a.dims == b.dims
    np.testing.assert_allclose(a.spacing, b.spacing)
    np.testing.assert_allclose(a.origin, b.origin)
    np.testing.assert_allclose(a.direction, b.direction, atol=1e-9)
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


def _dicom_series(tmp_path, n=5):
    """An oblique CT series written with pydicom, files in shuffled order."""
    pydicom = pytest.importorskip("pydicom")
    from pydicom.dataset import FileDataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    rows, cols = 6, 8
    series = generate_uid()
    row_dir = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    col_dir = np.array([0.0, 0.0, -1.0])
    normal = np.cross(row_dir, col_dir)
    paths = []
    for z in [3, 0, 4, 1, 2][:n]:
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.2"
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = FileDataset(None, {}, file_meta=meta, preamble=b"\0" * 128)
        ds.SOPClassUID = meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.SeriesInstanceUID = series
        ds.Modality = "CT"
        ds.Rows, ds.Columns = rows, cols
        ds.PixelSpacing = [0.9, 0.6]  # between rows, between columns
        ds.ImageOrientationPatient = [*row_dir, *col_dir]
        ds.ImagePositionPatient = list(np.array([10.0, -5.0, 20.0]) + 2.5 * z * normal)
        ds.InstanceNumber = z + 1
        ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleSlope, ds.RescaleIntercept = 1.0, -1024.0
        pixels = (np.arange(rows * cols).reshape(rows, cols) * 7 + 300 * z).astype(np.int16)
        ds.PixelData = pixels.tobytes()
        path = tmp_path / f"slice{z}.dcm"
        ds.save_as(path, enforce_file_format=True)
        paths.append(path)
    return pydicom, paths


def test_from_pydicom_series_equals_voxcasts_dicom_reader(tmp_path):
    pydicom, paths = _dicom_series(tmp_path)
    a = voxcast.Volume.from_pydicom_series([pydicom.dcmread(p) for p in paths])
    b = voxcast.load(tmp_path)
    assert a.dims == b.dims == (8, 6, 5)
    np.testing.assert_allclose(a.spacing, b.spacing, rtol=1e-6)
    np.testing.assert_allclose(a.origin, b.origin, atol=1e-6)
    np.testing.assert_allclose(a.direction, b.direction, atol=1e-6)
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy().astype(np.float64))


def test_a_series_with_a_gap_is_refused(tmp_path):
    pydicom, paths = _dicom_series(tmp_path)
    datasets = [pydicom.dcmread(p) for p in paths]
    moved = datasets[0]
    moved.ImagePositionPatient = [float(x) + 7.0 for x in moved.ImagePositionPatient]
    with pytest.raises(ValueError, match="slice gaps differ|share a position"):
        voxcast.Volume.from_pydicom_series(datasets)


def test_anatomical_views_follow_the_orientation_and_match_the_cli(tmp_path, cli):
    nib = pytest.importorskip("nibabel")
    data = np.zeros((24, 20, 28), np.float32)
    data[4:10, 6:14, 8:20] = 1.0  # an off-centre block: each view sees it elsewhere
    affine = np.array([[0, 0, 1.0, 0], [-1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1]])
    path = tmp_path / "block.nii"
    nib.save(nib.Nifti1Image(data, affine), path)
    tf = voxcast.TransferFunction(opacity=[(0, 0), (1, 0.6)], color=[(0, (1, 1, 1)), (1, (1, 1, 1))])
    images = {}
    for view in ("anterior", "left", "superior"):
        from_file = voxcast.Scene(voxcast.load(path), tf, camera=voxcast.Camera(view=view), width=48, height=48)
        from_nib = from_file.replace(volume=voxcast.Volume.from_nibabel(nib.load(path)))
        images[view] = np.asarray(from_file.render())
        np.testing.assert_array_equal(images[view], np.asarray(from_nib.render()))
        from_file.to_json(tmp_path / f"{view}.json")
        run_cli(cli, "render", tmp_path / f"{view}.json", "-o", tmp_path / f"{view}.png")
        np.testing.assert_array_equal(images[view], read_png(tmp_path / f"{view}.png"))
    assert not np.array_equal(images["anterior"], images["left"])
    assert not np.array_equal(images["anterior"], images["superior"])
    with pytest.raises(ValueError, match="camera.view"):
        voxcast.Camera(view="front")
