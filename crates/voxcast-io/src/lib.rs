//! Volume file formats for voxcast.
//!
//! [`read`] opens NRRD, NIfTI-1/2, MetaImage, DICOM series, VTK image data, TIFF stacks and
//! folders of numbered slices, NumPy `.npy`, MRC/CCP4 and raw files into one [`VolumeFile`]:
//! typed voxels in native precision on a [`voxcast::Grid`] whose origin and direction are in
//! LPS millimetres. [`write`] writes NRRD, NIfTI-1 and `.npy`. Every reader checks the sizes a
//! header claims against the file before allocating, and returns an error (naming the file,
//! the field and the fault) instead of panicking on broken or hostile input.
//! See `docs/formats.md` for the conventions of each format.

use std::path::{Path, PathBuf};

use voxcast::{Error, Result, Volume, VoxelType};

mod buffer;
mod channels;
mod colour;
mod decode;
mod dicom;
mod geom;
mod metaimage;
mod mrc;
mod nifti;
mod npy;
mod nrrd;
mod raw;
pub mod rescale;
mod sniff;
mod stack;
mod tiff;
mod vtk_legacy;
mod vtk_xml;
mod write_util;

pub use decode::Endian;
pub use geom::{affine_lps, orientation_words};

/// The file formats voxcast reads (and, for some, writes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// NRRD, attached (`.nrrd`) or detached (`.nhdr`).
    Nrrd,
    /// NIfTI-1 (`.nii`, `.nii.gz`, `.hdr`/`.img`).
    Nifti1,
    /// NIfTI-2 (`.nii`, `.nii.gz`).
    Nifti2,
    /// MetaImage (`.mha`, `.mhd`).
    MetaImage,
    /// A DICOM series (a folder, or one multi-frame file).
    Dicom,
    /// VTK XML image data (`.vti`).
    VtkXml,
    /// Legacy VTK STRUCTURED_POINTS (`.vtk`).
    VtkLegacy,
    /// A multi-page TIFF.
    Tiff,
    /// A folder of numbered 2-D TIFF or PNG slices.
    SliceStack,
    /// NumPy `.npy`.
    Npy,
    /// MRC / CCP4 map (`.mrc`, `.map`, `.ccp4`).
    Mrc,
    /// Headerless raw voxels described by [`RawOptions`].
    Raw,
}

impl Format {
    /// A short human name ("NRRD", "NIfTI-1", …).
    pub fn name(self) -> &'static str {
        match self {
            Format::Nrrd => "NRRD",
            Format::Nifti1 => "NIfTI-1",
            Format::Nifti2 => "NIfTI-2",
            Format::MetaImage => "MetaImage",
            Format::Dicom => "DICOM",
            Format::VtkXml => "VTK XML image data",
            Format::VtkLegacy => "legacy VTK",
            Format::Tiff => "TIFF",
            Format::SliceStack => "slice stack",
            Format::Npy => "NumPy npy",
            Format::Mrc => "MRC/CCP4",
            Format::Raw => "raw",
        }
    }
}

/// How to read a headerless raw file.
#[derive(Clone, Debug, PartialEq)]
pub struct RawOptions {
    /// Grid points per axis (x, y, z); x varies fastest in the file.
    pub dims: [usize; 3],
    /// The stored scalar type.
    pub voxel_type: VoxelType,
    /// Byte order of the file.
    pub endian: Endian,
    /// Bytes to skip before the voxels.
    pub header_offset: u64,
}

/// Options for [`read`]; the defaults suit every self-describing file.
#[derive(Clone, Debug)]
pub struct ReadOptions {
    /// Read the file as raw voxels with this layout (any extension).
    pub raw: Option<RawOptions>,
    /// Spacing (x, y, z) for files that carry none: raw, `.npy`, TIFF/PNG stacks.
    pub spacing: Option<[f64; 3]>,
    /// Origin for files that carry none (default 0).
    pub origin: Option<[f64; 3]>,
    /// For a DICOM folder with several series: the SeriesInstanceUID to load (default: the
    /// series with the most slices).
    pub series: Option<String>,
    /// Memory-map large uncompressed native-order data instead of reading it (default true).
    pub memory_map: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            raw: None,
            spacing: None,
            origin: None,
            series: None,
            memory_map: true,
        }
    }
}

/// A rescale (value = stored × slope + intercept) that was applied while reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rescale {
    /// Multiplier.
    pub slope: f64,
    /// Offset.
    pub intercept: f64,
    /// The type the file stores.
    pub stored: VoxelType,
    /// The type of the rescaled voxels in the volume.
    pub result: VoxelType,
}

/// What [`read`] returns: the volume and what is known about where it came from.
#[derive(Clone, Debug)]
pub struct VolumeFile {
    /// The voxels and their geometry (origin and direction in LPS millimetres).
    pub volume: Volume,
    /// The format that was read.
    pub format: Format,
    /// The path that was read (file or folder).
    pub path: PathBuf,
    /// Whether the file carries a patient/world orientation (false: identity was assumed).
    pub oriented: bool,
    /// The scalar type as stored in the file (numpy name; may differ from the volume's after a
    /// rescale or the int64 conversion).
    pub stored_type: String,
    /// The rescale that was applied, if any.
    pub rescale: Option<Rescale>,
    /// Things the user should know: conversions, irregular spacing, ignored fields.
    pub warnings: Vec<String>,
    /// What the file says the data are, upper case as DICOM spells it (`CT`, `MR`, `PT`, …):
    /// DICOM's Modality, MetaImage's `Modality`. `None` where the format has no such field.
    pub modality: Option<String>,
}

impl VolumeFile {
    /// The format's name.
    pub fn format_name(&self) -> &'static str {
        self.format.name()
    }

    /// Voxel index (i, j, k) → LPS millimetres, 4×4 row-major.
    pub fn affine_lps(&self) -> [[f64; 4]; 4] {
        affine_lps(self.volume.grid())
    }

    /// The orientation in words ("LPS, axial"); files without orientation say so.
    pub fn orientation(&self) -> String {
        if self.oriented {
            orientation_words(self.volume.grid())
        } else {
            format!(
                "{} (no orientation in file: grid axes)",
                orientation_words(self.volume.grid())
            )
        }
    }
}

/// What a reader hands back to [`read`], before the common fields are filled in.
pub(crate) struct Loaded {
    pub volume: Volume,
    pub oriented: bool,
    pub stored_type: String,
    pub rescale: Option<Rescale>,
    pub warnings: Vec<String>,
    pub modality: Option<String>,
}

impl Loaded {
    /// A volume with nothing rescaled.
    pub(crate) fn plain(
        volume: Volume,
        oriented: bool,
        stored_type: &str,
        warnings: Vec<String>,
    ) -> Loaded {
        Loaded {
            volume,
            oriented,
            stored_type: stored_type.to_string(),
            rescale: None,
            warnings,
            modality: None,
        }
    }

    /// The same, with the modality the file names.
    pub(crate) fn with_modality(mut self, modality: Option<String>) -> Loaded {
        self.modality = modality;
        self
    }
}

/// Builds a volume, errors naming the file.
pub(crate) fn make_volume(
    grid: voxcast::Grid,
    data: voxcast::VoxelData,
    path: &Path,
) -> Result<Volume> {
    Volume::new(grid, data).map_err(|e| Error::file(path, e.to_string()))
}

/// Works out the format from the path: a folder is a DICOM series or a slice stack; else the
/// extension decides, and failing that the first bytes.
pub fn detect(path: &Path, opts: &ReadOptions) -> Result<Format> {
    if opts.raw.is_some() {
        return Ok(Format::Raw);
    }
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return if stack::slice_files(path)?.is_empty() {
            Ok(Format::Dicom)
        } else {
            Ok(Format::SliceStack)
        };
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let ext = |e: &str| name.ends_with(e);
    if ext(".nrrd") || ext(".nhdr") {
        return Ok(Format::Nrrd);
    }
    if ext(".nii")
        || ext(".nii.gz")
        || ext(".hdr")
        || ext(".img")
        || ext(".hdr.gz")
        || ext(".img.gz")
    {
        return nifti::version(path);
    }
    if ext(".mha") || ext(".mhd") {
        return Ok(Format::MetaImage);
    }
    if ext(".vti") {
        return Ok(Format::VtkXml);
    }
    if ext(".vtk") {
        return Ok(Format::VtkLegacy);
    }
    if ext(".npy") {
        return Ok(Format::Npy);
    }
    if [".mrc", ".map", ".ccp4", ".mrcs", ".rec"]
        .iter()
        .any(|e| ext(e) || ext(&format!("{e}.gz")) || ext(&format!("{e}.bz2")))
    {
        return Ok(Format::Mrc);
    }
    if ext(".tif") || ext(".tiff") {
        return Ok(Format::Tiff);
    }
    if ext(".dcm") || ext(".dicom") {
        return Ok(Format::Dicom);
    }
    let head = decode::read_head(path, 1024)?;
    let starts = |m: &[u8]| head.starts_with(m);
    if starts(b"NRRD") {
        Ok(Format::Nrrd)
    } else if starts(b"\x93NUMPY") {
        Ok(Format::Npy)
    } else if starts(b"# vtk DataFile") {
        Ok(Format::VtkLegacy)
    } else if starts(b"<?xml") || starts(b"<VTKFile") {
        Ok(Format::VtkXml)
    } else if starts(b"II*\0") || starts(b"MM\0*") || starts(b"II+\0") || starts(b"MM\0+") {
        Ok(Format::Tiff)
    } else if head.len() >= 132 && &head[128..132] == b"DICM" {
        Ok(Format::Dicom)
    } else if head.len() >= 212 && &head[208..212] == b"MAP " {
        Ok(Format::Mrc)
    } else if starts(b"ObjectType") || starts(b"NDims") {
        Ok(Format::MetaImage)
    } else if let Ok(f) = nifti::version(path) {
        Ok(f)
    } else {
        let seems = sniff::describe(&head)
            .map(|w| format!("; it looks like {w}"))
            .unwrap_or_default();
        Err(Error::file(
            path,
            format!(
                "unknown file format (by extension and by content){seems}; for raw voxels \
                 give dims, type and endian"
            ),
        ))
    }
}

/// Reads a volume file (or a DICOM / slice folder), detecting the format.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<VolumeFile> {
    read_as(path, detect(path, opts)?, opts)
}

/// Reads a file with the reader of `format`, whatever its name (for fuzzing and for files
/// with unusual extensions).
pub fn read_as(path: &Path, format: Format, opts: &ReadOptions) -> Result<VolumeFile> {
    let l = match format {
        Format::Nrrd => nrrd::read(path, opts)?,
        Format::Nifti1 | Format::Nifti2 => nifti::read(path, opts)?,
        Format::MetaImage => metaimage::read(path, opts)?,
        Format::Dicom => dicom::read(path, opts)?,
        Format::VtkXml => vtk_xml::read(path, opts)?,
        Format::VtkLegacy => vtk_legacy::read(path, opts)?,
        Format::Tiff => tiff::read(path, opts)?,
        Format::SliceStack => stack::read(path, opts)?,
        Format::Npy => npy::read(path, opts)?,
        Format::Mrc => mrc::read(path, opts)?,
        Format::Raw => raw::read(path, opts)?,
    };
    Ok(VolumeFile {
        volume: l.volume,
        format,
        path: path.to_path_buf(),
        oriented: l.oriented,
        stored_type: l.stored_type,
        rescale: l.rescale,
        warnings: l.warnings,
        modality: l.modality,
    })
}

/// Options for [`write`].
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    /// NRRD: gzip-compress the voxels (`.nii.gz` and `.nii` decide for NIfTI by extension).
    pub compress: bool,
    /// Files that must not be overwritten (the inputs of a conversion): writing to any of them
    /// is refused.
    pub inputs: Vec<PathBuf>,
}

/// Writes a volume as NRRD (`.nrrd`), NIfTI-1 (`.nii`, `.nii.gz`) or NumPy (`.npy`, `[z, y, x]`
/// C order), chosen by the extension, keeping the voxel type and (except `.npy`, which has
/// none) the geometry. The file appears atomically: written to a temporary file in the same
/// folder, then renamed over the target.
pub fn write(path: &Path, volume: &Volume, opts: &WriteOptions) -> Result<()> {
    write_util::refuse_inputs(path, &opts.inputs)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if name.ends_with(".nrrd") {
        write_util::atomic(path, |w| nrrd::write(w, volume, opts.compress))
    } else if volume.channel_count() > 1 {
        Err(Error::file(
            path,
            format!(
                "the volume has {} channels, which only .nrrd output keeps (as a vector axis): write .nrrd",
                volume.channel_count()
            ),
        ))
    } else if name.ends_with(".nii.gz") {
        write_util::atomic(path, |w| nifti::write(w, volume, true))
    } else if name.ends_with(".nii") {
        write_util::atomic(path, |w| nifti::write(w, volume, false))
    } else if name.ends_with(".npy") {
        write_util::atomic(path, |w| npy::write(w, volume))
    } else {
        Err(Error::file(
            path,
            "cannot tell the output format: use .nrrd, .nii, .nii.gz or .npy",
        ))
    }
}
