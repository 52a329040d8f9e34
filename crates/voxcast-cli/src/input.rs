//! What a command was pointed at: a scene file, a volume file or DICOM/slice folder, or the
//! demo. A volume given without a scene gets one chosen from its data
//! ([`voxcast::Scene::automatic`]), so `voxcast render ct.nii.gz` is a complete first command.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use voxcast::scene::VolumeFacts;
use voxcast::{Scene, Volume};

use crate::overrides::Overrides;

/// What the path names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The built-in demo scene.
    Demo,
    /// A scene (JSON).
    Scene,
    /// A volume file or a folder of slices (DICOM, TIFF/PNG).
    Volume,
}

/// Whether `path` is a scene or a volume: a folder is a volume; a file whose first non-blank
/// byte is `{` (or named `.json`) is a scene; anything else is left to the volume readers,
/// which say when it is not a format they know.
pub fn kind(path: Option<&Path>, demo: bool) -> Result<Kind> {
    let path = match (path, demo) {
        (Some(_), true) => bail!("give either a scene or volume file, or --demo, not both"),
        (None, true) => return Ok(Kind::Demo),
        (None, false) => bail!(
            "nothing to show: give a volume file (NRRD, NIfTI, DICOM folder, …), a scene file (see bench/scenes/), or --demo"
        ),
        (Some(p), false) => p,
    };
    let meta = std::fs::metadata(path).with_context(|| format!("{}", path.display()))?;
    if meta.is_dir() {
        return Ok(Kind::Volume);
    }
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        return Ok(Kind::Scene);
    }
    let mut head = [0u8; 256];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .with_context(|| format!("reading {}", path.display()))?;
    let first = head[..n].iter().find(|b| !b.is_ascii_whitespace());
    Ok(if first == Some(&b'{') {
        Kind::Scene
    } else {
        Kind::Volume
    })
}

/// A scene with its volume in memory, and how long reading the volume took.
pub struct Opened {
    /// The scene, overrides applied and validated.
    pub scene: Scene,
    /// Its volume.
    pub volume: Arc<Volume>,
    /// Time spent generating or reading the volume.
    pub load: Duration,
    /// What was opened.
    pub kind: Kind,
}

/// Opens a scene file, a volume file (with an automatic scene, its choices printed), or the
/// demo, then applies the command line's overrides.
pub fn open(path: Option<&Path>, demo: bool, overrides: &Overrides) -> Result<Opened> {
    let kind = kind(path, demo)?;
    let (mut scene, volume, load) = match (kind, path) {
        (Kind::Volume, Some(path)) if voxcast_zarr::is_store(path) => {
            // A store renders from its full-resolution level, held in memory; OME-Zarr says
            // no modality, and its axes carry no patient orientation.
            let t = Instant::now();
            let volume = crate::load_store_level(path)?;
            let load = t.elapsed();
            let source = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
            let automatic = Scene::automatic(&source, &volume, &VolumeFacts::default(), None);
            for note in &automatic.notes {
                eprintln!("voxcast: {note}");
            }
            (automatic.scene, Arc::new(volume), load)
        }
        (Kind::Volume, Some(path)) => {
            let t = Instant::now();
            let opts = voxcast_io::ReadOptions::default();
            // Only a file no reader recognizes may have been meant as a scene; a broken
            // volume file gets its reader's own message.
            let format =
                voxcast_io::detect(path, &opts).with_context(|| not_a_volume_hint(path))?;
            let file = voxcast_io::read_as(path, format, &opts)?;
            for w in &file.warnings {
                eprintln!("voxcast: warning: {}: {w}", path.display());
            }
            let load = t.elapsed();
            let facts = VolumeFacts {
                modality: file.modality.clone(),
                oriented: file.oriented,
            };
            // An absolute source, so a saved scene finds the volume from anywhere.
            let source = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
            let automatic = Scene::automatic(&source, &file.volume, &facts, None);
            for note in &automatic.notes {
                eprintln!("voxcast: {note}");
            }
            (automatic.scene, Arc::new(file.volume), load)
        }
        (Kind::Scene, Some(path)) => {
            let scene = Scene::load(path)?;
            let t = Instant::now();
            let volume = crate::load_volume(&scene)?;
            (scene, volume, t.elapsed())
        }
        _ => {
            let scene = Scene::demo();
            let t = Instant::now();
            let volume = crate::load_volume(&scene)?;
            (scene, volume, t.elapsed())
        }
    };
    overrides.apply(&mut scene)?;
    scene
        .validate()
        .context("after the command-line overrides")?;
    let volume = if overrides.labels.reads_file() {
        Arc::new(scene.attach_labels((*volume).clone(), &crate::read_volume_file)?)
    } else {
        volume
    };
    Ok(Opened {
        scene,
        volume,
        load,
        kind,
    })
}

/// The context for a file that no volume reader took: it may have been meant as a scene.
fn not_a_volume_hint(path: &Path) -> String {
    format!(
        "{} is neither a scene (JSON) nor a volume voxcast reads (NRRD, NIfTI, MetaImage, DICOM, VTK, TIFF, PNG slices, NumPy, MRC, raw)",
        path.display()
    )
}

/// The default output for an input: `<name>.png` in the current directory, the name without
/// its format's extensions (`ct.nii.gz` → `ct.png`; a DICOM folder `series/` → `series.png`).
pub fn default_output(input: Option<&Path>) -> PathBuf {
    PathBuf::from(format!("{}.png", stem(input)))
}

/// The input's name without the extensions of the formats voxcast reads (`demo` for none).
pub fn stem(input: Option<&Path>) -> String {
    let Some(path) = input else {
        return "demo".into();
    };
    // `.` or `..` have no file name: use the folder's real name.
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .or_else(|| {
            std::fs::canonicalize(path)
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        })
        .unwrap_or_else(|| "volume".into());
    let lower = name.to_ascii_lowercase();
    for double in [
        ".nii.gz",
        ".hdr.gz",
        ".img.gz",
        ".ome.zarr",
        ".ome.tif",
        ".ome.tiff",
    ] {
        if lower.ends_with(double) && lower.len() > double.len() {
            return name[..name.len() - double.len()].to_string();
        }
    }
    match name.rfind('.') {
        Some(i) if i > 0 => name[..i].to_string(),
        _ => name,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_drop_the_format_extensions() {
        let out = |p: &str| default_output(Some(Path::new(p))).display().to_string();
        assert_eq!(out("ct.nii.gz"), "ct.png");
        assert_eq!(out("/data/brain.NII.GZ"), "brain.png");
        assert_eq!(out("scan.nrrd"), "scan.png");
        assert_eq!(out("scene.json"), "scene.png");
        assert_eq!(out("series/"), "series.png");
        assert_eq!(out("store.ome.zarr"), "store.png");
        assert_eq!(out(".hidden"), ".hidden.png");
        assert_eq!(default_output(None).display().to_string(), "demo.png");
    }

    #[test]
    fn json_content_is_a_scene_whatever_the_name() {
        let dir = std::env::temp_dir().join(format!("voxcast-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("view.scene");
        std::fs::write(&scene, "  \n{\"volume\": {}}").unwrap();
        assert_eq!(kind(Some(&scene), false).unwrap(), Kind::Scene);
        let volume = dir.join("x.nrrd");
        std::fs::write(&volume, "NRRD0004\n").unwrap();
        assert_eq!(kind(Some(&volume), false).unwrap(), Kind::Volume);
        assert_eq!(kind(Some(&dir), false).unwrap(), Kind::Volume);
        assert_eq!(kind(None, true).unwrap(), Kind::Demo);
        assert!(kind(None, false).is_err());
        assert!(kind(Some(&scene), true).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
