//! The scene for a volume given without one (`voxcast render ct.nii.gz`): the transfer function
//! chosen from the data ([`crate::transfer::automatic`]), an anterior view for patient data,
//! shading on, 512² over black. The result is an ordinary scene: flags apply on top, and
//! `--save-scene` writes it out for editing.

use std::path::Path;

use super::{
    CameraSpec, ImageSpec, PatientView, RenderSpec, Scene, ShadingSpec, TransferFunctionSpec,
    VolumeSpec,
};
use crate::histogram::Histogram;
use crate::transfer::automatic::{self, Choice};
use crate::volume::Volume;

/// What the file says about its volume beyond the voxels, for choosing the defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VolumeFacts {
    /// The modality as DICOM spells it (`CT`, `MR`, …), if the file names one.
    pub modality: Option<String>,
    /// Whether the file carries a patient orientation (then the view is anterior).
    pub oriented: bool,
}

/// A scene made for a volume, with a line per choice for the user.
#[derive(Clone, Debug)]
pub struct AutomaticScene {
    /// The scene.
    pub scene: Scene,
    /// How each default was chosen, one sentence each.
    pub notes: Vec<String>,
}

impl Scene {
    /// The scene that shows `volume`, read from `source`, with defaults chosen from its data
    /// and `facts`. `histogram` is the volume's (computed here when not given).
    pub fn automatic(
        source: &Path,
        volume: &Volume,
        facts: &VolumeFacts,
        histogram: Option<&Histogram>,
    ) -> AutomaticScene {
        let computed;
        let histogram = match histogram {
            Some(h) => h,
            None => {
                computed = Histogram::of(volume);
                &computed
            }
        };
        let chosen = automatic::choose(histogram, facts.modality.as_deref());
        let mut notes = vec![format!("transfer function: {}", chosen.reason)];
        let transfer_function = match chosen.choice {
            Choice::Preset(name) => TransferFunctionSpec {
                preset: Some(name.to_string()),
                ..Default::default()
            },
            Choice::Function(tf) => TransferFunctionSpec {
                preset: None,
                space: Some(tf.space),
                opacity: Some(tf.opacity),
                color: Some(tf.color),
                unit_distance: Some(tf.unit_distance),
                gradient_opacity: None,
                materials: None,
                preset_file: None,
                colormap: None,
                two_d: None,
            },
        };
        let camera = if facts.oriented {
            notes.push("camera: anterior view (the file's patient orientation)".into());
            CameraSpec {
                view: Some(PatientView::Anterior),
                distance_factor: 1.6,
                ..Default::default()
            }
        } else {
            notes.push(
                "camera: oblique view along the grid axes (no orientation in the file)".into(),
            );
            CameraSpec::default()
        };
        let render = RenderSpec {
            shading: ShadingSpec {
                enabled: true,
                ..Default::default()
            },
            ..Default::default()
        };
        let scene = Scene {
            volume: VolumeSpec {
                source: source.to_string_lossy().into_owned(),
                size: None,
                dtype: None,
                fetch: None,
                spacing: None,
                origin: None,
            },
            transfer_function,
            camera,
            image: ImageSpec {
                composite_background: true,
                ..Default::default()
            },
            render,
            labels: None,
            base_dir: None,
        };
        AutomaticScene { scene, notes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Grid;

    fn ct_volume() -> Volume {
        let dims = [16, 16, 16];
        let grid = Grid::new(dims, [0.8, 0.8, 2.5], [0.0; 3]).unwrap();
        // Air outside a cylinder of soft tissue with a bony core.
        let mut v = Vec::with_capacity(16 * 16 * 16);
        for _k in 0..16 {
            for j in 0..16 {
                for i in 0..16 {
                    let r = ((i as f32 - 7.5).powi(2) + (j as f32 - 7.5).powi(2)).sqrt();
                    v.push(if r < 2.0 {
                        1200i16
                    } else if r < 6.0 {
                        40
                    } else {
                        -1000
                    });
                }
            }
        }
        Volume::from_vec(grid, v).unwrap()
    }

    #[test]
    fn a_ct_file_gets_the_ct_preset_and_an_anterior_view() {
        let facts = VolumeFacts {
            modality: Some("CT".into()),
            oriented: true,
        };
        let a = Scene::automatic(Path::new("/data/ct.nii.gz"), &ct_volume(), &facts, None);
        assert_eq!(a.scene.transfer_function.preset.as_deref(), Some("ct-bone"));
        assert_eq!(a.scene.camera.view, Some(PatientView::Anterior));
        assert_eq!(a.scene.volume.source, "/data/ct.nii.gz");
        assert!(a.scene.render.shading.enabled);
        a.scene.validate().expect("a valid scene");
        // It survives the trip through JSON like any scene.
        let back = Scene::from_json(&a.scene.to_json(), Path::new("x.json")).unwrap();
        assert_eq!(back.transfer_function, a.scene.transfer_function);
        assert_eq!(back.camera, a.scene.camera);
    }

    #[test]
    fn unoriented_non_ct_data_get_a_histogram_ramp_and_the_default_camera() {
        let grid = Grid::new([8, 8, 8], [1.0; 3], [0.0; 3]).unwrap();
        let v: Vec<u8> = (0..512)
            .map(|i| if i % 7 == 0 { 200 } else { 10 })
            .collect();
        let volume = Volume::from_vec(grid, v).unwrap();
        let a = Scene::automatic(
            Path::new("cells.tif"),
            &volume,
            &VolumeFacts::default(),
            None,
        );
        assert_eq!(a.scene.transfer_function.preset, None);
        assert!(a.scene.transfer_function.opacity.is_some());
        assert_eq!(a.scene.camera, CameraSpec::default());
        a.scene.validate().expect("a valid scene");
        assert!(
            a.notes.iter().any(|n| n.contains("histogram")),
            "{:?}",
            a.notes
        );
    }
}
