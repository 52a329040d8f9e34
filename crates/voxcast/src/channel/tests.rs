//! Multi-channel rendering against the single-channel renderer, an analytic slab and its
//! invariants (skipping, hiding, restyling).

use std::path::Path;
use std::sync::Arc;

use super::ChannelSpec;
use crate::camera::Projection;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::Renderer;
use crate::scene::{
    ImageSpec, Mode, RenderSpec, Scene, ShadingSpec, TransferFunctionSpec, VolumeSpec,
};
use crate::synthetic::Generator;
use crate::transfer::TfSpace;
use crate::volume::{Grid, Volume, VoxelType};

fn tf(opacity: Vec<(f64, f64)>, rgb: [f64; 3]) -> TransferFunctionSpec {
    TransferFunctionSpec {
        space: Some(TfSpace::Normalized),
        opacity: Some(opacity),
        color: Some(vec![(0.0, rgb), (1.0, rgb)]),
        unit_distance: Some(1.0),
        ..Default::default()
    }
}

fn generated(name: &str, n: usize) -> Volume {
    Generator::from_name(name)
        .unwrap()
        .generate([n; 3], VoxelType::F32)
        .unwrap()
}

fn scene(
    tf: TransferFunctionSpec,
    channels: Option<Vec<ChannelSpec>>,
    render: RenderSpec,
) -> Scene {
    Scene {
        volume: VolumeSpec {
            source: "in-memory".into(),
            size: None,
            dtype: None,
            fetch: None,
            spacing: None,
            origin: None,
        },
        transfer_function: tf,
        camera: Default::default(),
        image: ImageSpec {
            width: 48,
            height: 40,
            ..Default::default()
        },
        render,
        labels: None,
        channels,
        base_dir: None,
    }
}

fn shaded() -> RenderSpec {
    RenderSpec {
        shading: ShadingSpec {
            enabled: true,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn render(s: &Scene, volume: Volume) -> Image {
    Renderer::new(s, Arc::new(volume), 2)
        .unwrap()
        .render(None)
        .image
}

fn blob_tf() -> TransferFunctionSpec {
    tf(
        vec![(0.0, 0.0), (0.3, 0.0), (0.6, 0.4), (1.0, 0.9)],
        [0.2, 0.9, 0.3],
    )
}

fn ml_tf() -> TransferFunctionSpec {
    tf(
        vec![(0.0, 0.0), (0.45, 0.0), (0.55, 0.3), (1.0, 0.3)],
        [0.9, 0.2, 0.8],
    )
}

/// Channels blob (0) and Marschner–Lobb (1) as one volume.
fn two_channels(n: usize) -> Volume {
    let ml = Arc::new(generated("marschner-lobb", n));
    generated("blob", n).with_channels(vec![ml]).unwrap()
}

#[test]
fn one_channel_is_the_scene_without_channels_bit_for_bit() {
    for settings in [RenderSpec::default(), shaded()] {
        let plain = scene(blob_tf(), None, settings.clone());
        let one = scene(
            TransferFunctionSpec::default(),
            Some(vec![ChannelSpec::new(blob_tf())]),
            settings,
        );
        let a = render(&plain, generated("blob", 33));
        let b = render(&one, generated("blob", 33));
        assert!(a.pixels.iter().any(|p| p.w > 0.1), "the blob is drawn");
        assert_eq!(a.pixels, b.pixels);
    }
}

#[test]
fn two_homogeneous_channels_add_extinction_and_mix_emission_by_it() {
    // Two constant channels over 17 points per axis (16 voxels), viewed along x: per voxel,
    // channel c has opacity a_c, so τ_c = −ln(1 − a_c) and the slab's α = 1 − e^(−(τ₁+τ₂)·16);
    // the colour is (τ₁·red + τ₂·blue)/(τ₁ + τ₂), whatever the step.
    let grid = Grid::new([17; 3], [0.125; 3], [-1.0; 3]).unwrap();
    let constant = |v: f32| Volume::from_vec(grid, vec![v; 17 * 17 * 17]).unwrap();
    let (a1, a2) = (0.05f64, 0.15f64);
    let flat = |a: f64, rgb| TransferFunctionSpec {
        space: Some(TfSpace::Data),
        opacity: Some(vec![(0.0, a)]),
        color: Some(vec![(0.0, rgb)]),
        unit_distance: Some(1.0),
        ..Default::default()
    };
    let (t1, t2) = (-(1.0 - a1).ln(), -(1.0 - a2).ln());
    let alpha = 1.0 - (-(t1 + t2) * 16.0).exp();
    let red = t1 / (t1 + t2);
    for step in [0.1, 0.37, 1.0] {
        let mut s = scene(
            TransferFunctionSpec::default(),
            Some(vec![
                ChannelSpec::new(flat(a1, [1.0, 0.0, 0.0])),
                ChannelSpec::new(flat(a2, [0.0, 0.0, 1.0])),
            ]),
            RenderSpec {
                step,
                early_termination: 1.0,
                ..Default::default()
            },
        );
        s.camera.projection = Projection::Orthographic;
        s.camera.direction = [1.0, 0.0, 0.0];
        s.camera.up = [0.0, 0.0, 1.0];
        let volume = constant(1.0)
            .with_channels(vec![Arc::new(constant(1.0))])
            .unwrap();
        let img = render(&s, volume);
        let c = img.pixels[(20 * 48 + 24) as usize];
        assert!(
            (c.w as f64 - alpha).abs() < 1e-4,
            "step {step}: α {} want {alpha}",
            c.w
        );
        let got_red = c.x as f64 / (c.x + c.z) as f64;
        assert!(
            (got_red - red).abs() < 1e-4,
            "step {step}: red share {got_red} want {red}"
        );
        assert!(c.y.abs() < 1e-6);
    }
}

#[test]
fn the_channels_order_changes_nothing_but_rounding() {
    let specs = vec![ChannelSpec::new(blob_tf()), ChannelSpec::new(ml_tf())];
    let a = render(
        &scene(Default::default(), Some(specs.clone()), shaded()),
        two_channels(33),
    );
    let swapped: Vec<_> = specs.into_iter().rev().collect();
    let blob = Arc::new(generated("blob", 33));
    let volume = generated("marschner-lobb", 33)
        .with_channels(vec![blob])
        .unwrap();
    let b = render(&scene(Default::default(), Some(swapped), shaded()), volume);
    let worst = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max);
    assert!(
        worst < 1e-5,
        "swapping the channels moved a pixel by {worst}"
    );
    // And the mix is neither channel alone.
    let blob_alone = render(&scene(blob_tf(), None, shaded()), generated("blob", 33));
    assert_ne!(a.pixels, blob_alone.pixels);
}

#[test]
fn a_hidden_channel_is_the_scene_without_it() {
    let mut specs = vec![ChannelSpec::new(blob_tf()), ChannelSpec::new(ml_tf())];
    specs[1].visible = false;
    let hidden = render(
        &scene(Default::default(), Some(specs), shaded()),
        two_channels(33),
    );
    let alone = render(&scene(blob_tf(), None, shaded()), generated("blob", 33));
    assert_eq!(hidden.pixels, alone.pixels);
}

#[test]
fn skipping_empty_space_changes_no_pixel() {
    let specs = vec![ChannelSpec::new(blob_tf()), ChannelSpec::new(ml_tf())];
    let mut base = shaded();
    base.acceleration.ess = false;
    base.acceleration.parc = false;
    let reference = render(
        &scene(Default::default(), Some(specs.clone()), base.clone()),
        two_channels(41),
    );
    for (ess, parc) in [(true, false), (true, true), (false, true)] {
        let mut r = base.clone();
        r.acceleration.ess = ess;
        r.acceleration.parc = parc;
        let s = scene(Default::default(), Some(specs.clone()), r);
        let renderer = Renderer::new(&s, Arc::new(two_channels(41)), 2).unwrap();
        if ess {
            let fill = renderer.occupancy_fill().unwrap();
            assert!(
                fill < 1.0,
                "some blocks are empty under both channels ({fill})"
            );
        }
        assert_eq!(
            renderer.render(None).image.pixels,
            reference.pixels,
            "ess {ess} parc {parc}"
        );
    }
}

#[test]
fn restyled_channels_match_a_fresh_renderer() {
    let specs = vec![ChannelSpec::new(blob_tf()), ChannelSpec::new(ml_tf())];
    let s = scene(Default::default(), Some(specs.clone()), shaded());
    let mut r = Renderer::new(&s, Arc::new(two_channels(33)), 2).unwrap();
    let mut restyled = specs;
    restyled[0].transfer_function = ml_tf();
    restyled[1].visible = false;
    r.set_channels(restyled.clone()).unwrap();
    let fresh = render(
        &scene(Default::default(), Some(restyled), shaded()),
        two_channels(33),
    );
    assert_eq!(r.render(None).image.pixels, fresh.pixels);
    // The number of channels and their voxels stay.
    let err = r
        .set_channels(vec![ChannelSpec::new(blob_tf())])
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("1 channels given, the renderer has 2"),
        "{err}"
    );
}

#[test]
fn bad_channel_scenes_are_refused_by_name() {
    let two = vec![ChannelSpec::new(blob_tf()), ChannelSpec::new(ml_tf())];
    let check = |s: Scene, want: &str| {
        let err = match Renderer::new(&s, Arc::new(two_channels(9)), 1) {
            Ok(_) => panic!("accepted; wanted an error naming {want}"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(want), "{err} (wanted {want})");
    };
    check(
        scene(blob_tf(), Some(two.clone()), Default::default()),
        "transfer_function: a multi-channel scene",
    );
    check(
        scene(Default::default(), Some(vec![]), Default::default()),
        "channels: 0 entries",
    );
    check(
        scene(
            Default::default(),
            Some(vec![two[0].clone(); 5]),
            Default::default(),
        ),
        "channels: 5 entries",
    );
    let mip = RenderSpec {
        mode: Mode::Mip,
        ..Default::default()
    };
    check(
        scene(Default::default(), Some(two.clone()), mip),
        "render.mode",
    );
    let mut missing = two.clone();
    missing[1].transfer_function = Default::default();
    check(
        scene(Default::default(), Some(missing), Default::default()),
        "channels[1].transfer_function: missing",
    );
    let mut unknown = two.clone();
    unknown[1].transfer_function.preset = Some("no-such-preset".into());
    unknown[1].transfer_function.opacity = None;
    check(
        scene(Default::default(), Some(unknown), Default::default()),
        "channels[1].transfer_function.preset",
    );
    check(
        scene(
            Default::default(),
            Some(vec![two[0].clone()]),
            Default::default(),
        ),
        "the scene has 1 channels, the volume 2",
    );
}

#[test]
fn channels_must_share_the_grid_and_the_voxel_type() {
    let base = generated("blob", 9);
    let other_grid = Arc::new(generated("blob", 10));
    let err = base
        .clone()
        .with_channels(vec![other_grid])
        .unwrap_err()
        .to_string();
    assert!(err.contains("channels[1]: a [10, 10, 10] grid"), "{err}");
    let u8s = Arc::new(
        Generator::from_name("blob")
            .unwrap()
            .generate([9; 3], VoxelType::U8)
            .unwrap(),
    );
    let err = base
        .clone()
        .with_channels(vec![u8s])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("uint8 voxels, where channel 0's are float32"),
        "{err}"
    );
    let four = vec![Arc::new(base.clone()); 4];
    let err = base.with_channels(four).unwrap_err().to_string();
    assert!(
        err.contains("5 channels; voxcast renders at most 4"),
        "{err}"
    );
}

#[test]
fn load_volume_picks_the_scenes_channels_from_the_volume_file_and_channel_files() {
    // volume.source holds two channels (blob, marschner-lobb); a second file holds a sphere.
    let mut specs = vec![
        ChannelSpec::new(ml_tf()),
        ChannelSpec::new(blob_tf()),
        ChannelSpec::new(blob_tf()),
    ];
    specs[0].channel = Some(1);
    specs[1].channel = Some(0);
    specs[2].source = Some("sphere.file".into());
    let dir = tempdir();
    std::fs::write(dir.join("volume.file"), b"").unwrap();
    std::fs::write(dir.join("sphere.file"), b"").unwrap();
    let mut s = scene(Default::default(), Some(specs), Default::default());
    s.volume.source = "volume.file".into();
    s.base_dir = Some(dir.clone());
    // The files exist for the existence checks; their voxels come from this reader.
    let read_in = |p: &Path| -> Result<Volume> {
        match p.file_name().and_then(|n| n.to_str()) {
            Some("volume.file") => Ok(two_channels(9)),
            Some("sphere.file") => Ok(generated("sphere", 9)),
            _ => Err(Error::file(p, "unexpected")),
        }
    };
    let v = s.load_volume(&read_in).unwrap();
    assert_eq!(v.channel_count(), 3);
    let values = |v: &Volume| {
        (0..v.data().len())
            .map(|i| v.data().get_f32(i))
            .collect::<Vec<_>>()
    };
    assert_eq!(values(&v), values(&generated("marschner-lobb", 9)));
    assert_eq!(
        values(&v.extra_channels()[0]),
        values(&generated("blob", 9))
    );
    assert_eq!(
        values(&v.extra_channels()[1]),
        values(&generated("sphere", 9))
    );
    // A channel the file does not have, and a channel file on another grid.
    let mut bad = s.clone();
    bad.channels.as_mut().unwrap()[0].channel = Some(2);
    let err = bad.load_volume(&read_in).unwrap_err().to_string();
    assert!(
        err.contains("channels[0].channel: channel 2 of volume.source, which has 2"),
        "{err}"
    );
    let wrong = |p: &Path| match p.file_name().and_then(|n| n.to_str()) {
        Some("sphere.file") => Ok(generated("sphere", 10)),
        _ => read_in(p),
    };
    let err = s.load_volume(&wrong).unwrap_err().to_string();
    assert!(
        err.contains("channels[2].source") && err.contains("not resampled"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A fresh directory under the system's temporary one.
fn tempdir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "voxcast-channels-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
