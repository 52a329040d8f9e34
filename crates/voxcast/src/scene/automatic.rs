//! The scene for a volume given without one (`voxcast render ct.nii.gz`): the transfer function
//! chosen from the data ([`crate::transfer::automatic`]), an anterior view for patient data,
//! shading on, 512² over black. The result is an ordinary scene: flags apply on top, and
//! `--save-scene` writes it out for editing.

use std::path::Path;

use super::{
    CameraSpec, ImageSpec, PatientView, RenderSpec, Scene, ShadingSpec, TransferFunctionSpec,
    VolumeSpec,
};
use crate::channel::ChannelSpec;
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
        let mut notes = Vec::new();
        let (transfer_function, channels) = if volume.channel_count() > 1 {
            let (channels, note) = automatic_channels(volume);
            notes.push(note);
            (TransferFunctionSpec::default(), Some(channels))
        } else {
            let computed;
            let histogram = match histogram {
                Some(h) => h,
                None => {
                    computed = Histogram::of(volume);
                    &computed
                }
            };
            let chosen = automatic::choose(histogram, facts.modality.as_deref());
            notes.push(format!("transfer function: {}", chosen.reason));
            (spec_of(chosen.choice), None)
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
            channels,
            base_dir: None,
        };
        AutomaticScene { scene, notes }
    }
}

/// The colours channels get, in order: green and magenta first (told apart with any colour
/// vision), then cyan and yellow.
pub const CHANNEL_COLOURS: [(&str, [f64; 3]); 4] = [
    ("green", [0.1, 1.0, 0.2]),
    ("magenta", [1.0, 0.15, 0.9]),
    ("cyan", [0.1, 0.85, 1.0]),
    ("yellow", [1.0, 0.85, 0.1]),
];

/// A transfer function spec for an automatic choice.
fn spec_of(choice: Choice) -> TransferFunctionSpec {
    match choice {
        Choice::Preset(name) => TransferFunctionSpec {
            preset: Some(name.to_string()),
            ..Default::default()
        },
        Choice::Function(tf) => TransferFunctionSpec {
            space: Some(tf.space),
            opacity: Some(tf.opacity),
            color: Some(tf.color),
            unit_distance: Some(tf.unit_distance),
            ..Default::default()
        },
    }
}

/// Every channel of `volume` with an opacity ramp placed by its own histogram, in one colour
/// of [`CHANNEL_COLOURS`] each; and the note saying so.
fn automatic_channels(volume: &Volume) -> (Vec<ChannelSpec>, String) {
    let mut channels = Vec::with_capacity(volume.channel_count());
    let all = std::iter::once(volume).chain(volume.extra_channels().iter().map(|c| &**c));
    for (i, channel) in all.enumerate() {
        let (name, rgb) = CHANNEL_COLOURS[i % CHANNEL_COLOURS.len()];
        let chosen = automatic::choose(&Histogram::of(channel), None);
        let mut tf = spec_of(chosen.choice);
        if tf.preset.is_none() {
            tf.color = Some(vec![(0.0, rgb), (1.0, rgb)]);
            tf.space = tf.space.or(Some(crate::transfer::TfSpace::Data));
        }
        channels.push(ChannelSpec {
            name: Some(format!("channel {i} ({name})")),
            ..ChannelSpec::new(tf)
        });
    }
    let colours: Vec<&str> = (0..channels.len())
        .map(|i| CHANNEL_COLOURS[i % CHANNEL_COLOURS.len()].0)
        .collect();
    let note = format!(
        "channels: {} ({}), each an opacity ramp placed by its own histogram",
        channels.len(),
        colours.join(", ")
    );
    (channels, note)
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

    #[test]
    fn a_multi_channel_file_gets_a_ramp_and_a_colour_per_channel() {
        let grid = Grid::new([8, 8, 8], [1.0; 3], [0.0; 3]).unwrap();
        let channel = |k: usize| {
            let v: Vec<u8> = (0..512)
                .map(|i| if i % (5 + k) == 0 { 200 } else { 10 })
                .collect();
            Volume::from_vec(grid, v).unwrap()
        };
        let extra = vec![
            std::sync::Arc::new(channel(1)),
            std::sync::Arc::new(channel(2)),
        ];
        let volume = channel(0).with_channels(extra).unwrap();
        let a = Scene::automatic(
            Path::new("cells.tif"),
            &volume,
            &VolumeFacts::default(),
            None,
        );
        let channels = a.scene.channels.as_ref().expect("channels");
        assert_eq!(channels.len(), 3);
        assert_eq!(a.scene.transfer_function, TransferFunctionSpec::default());
        for (c, (_, rgb)) in channels.iter().zip(CHANNEL_COLOURS) {
            assert!(c.transfer_function.opacity.is_some());
            assert_eq!(
                c.transfer_function.color,
                Some(vec![(0.0, rgb), (1.0, rgb)])
            );
        }
        a.scene.validate().expect("a valid scene");
        assert!(
            a.notes[0].contains("channels: 3 (green, magenta, cyan)"),
            "{:?}",
            a.notes
        );
        // It survives the trip through JSON like any scene.
        let back = Scene::from_json(&a.scene.to_json(), Path::new("x.json")).unwrap();
        assert_eq!(back.channels, a.scene.channels);
    }
}
