//! Label maps against analytic answers: labelled spheres' silhouettes against their discs
//! (IoU), no pixel of a colour no blend of the labels' colours gives, hidden labels leave
//! the others' boundaries where they were, colorize's opacity is the transfer function's,
//! skipping stays bit-identical, and the scene key's errors name their key.

use std::path::Path;
use std::sync::Arc;

use glam::Vec4;

use super::*;
use crate::image::Image;
use crate::render::Renderer;
use crate::scene::Acceleration;
use crate::volume::Grid;

/// Spheres (centre, radius, id) voxelized at the grid points of an n³ grid (later ids win
/// where they overlap), with an intensity volume of 100 inside any sphere and 0 outside.
fn spheres(n: usize, balls: &[([f32; 3], f32, u8)]) -> Arc<Volume> {
    let mut ids = vec![0u8; n * n * n];
    let mut values = vec![0.0f32; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let at = i + n * (j + n * k);
                for &(c, r, id) in balls {
                    let d2 = (i as f32 - c[0]).powi(2)
                        + (j as f32 - c[1]).powi(2)
                        + (k as f32 - c[2]).powi(2);
                    if d2 <= r * r {
                        ids[at] = id;
                        values[at] = 100.0;
                    }
                }
            }
        }
    }
    let grid = Grid::new([n; 3], [1.0; 3], [0.0; 3]).unwrap();
    let map = LabelMap::from_u8([n; 3], ids).unwrap();
    let volume = Volume::from_vec(grid, values).unwrap();
    Arc::new(volume.with_labels(Arc::new(map)).unwrap())
}

/// A scene looking down z (orthographic, up = +y) at `px`² pixels, with `labels` JSON.
fn scene(labels: &str, extra_render: &str, px: u32) -> Scene {
    let text = format!(
        r#"{{
        "volume": {{"source": "sphere"}},
        "transfer_function": {{"space": "data", "opacity": [[0, 0], [50, 0], [60, 0.5]],
                               "color": [[0, [1, 1, 1]]]}},
        "camera": {{"projection": "orthographic", "direction": [0, 0, -1], "up": [0, 1, 0],
                    "fov_y_deg": 30, "distance_factor": 2.0}},
        "image": {{"width": {px}, "height": {px}}},
        "render": {{"step": 0.25 {extra_render}}},
        "labels": {labels}
    }}"#
    );
    Scene::from_json(&text, Path::new("test.json")).unwrap()
}

fn render(scene: &Scene, volume: &Arc<Volume>) -> Image {
    Renderer::new(scene, volume.clone(), 2)
        .unwrap()
        .render(None)
        .image
}

const RGB: &str = r#""entries": {"1": {"color": [1, 0, 0]}, "2": {"color": [0, 1, 0]},
                                    "3": {"color": [0, 0, 1]}}"#;

/// Three disjoint balls seen from above.
const BALLS: [([f32; 3], f32, u8); 3] = [
    ([16.0, 18.0, 24.0], 9.0, 1),
    ([36.0, 16.0, 30.0], 7.0, 2),
    ([28.0, 36.0, 20.0], 8.5, 3),
];

/// Per label, the IoU of its silhouette (pixels mostly of its colour, α > 0.5) against the
/// analytic disc of its ball (pixel rays through the disc, by the rays' grid coordinates).
fn silhouette_iou(interpolation: &str) -> [f64; 3] {
    let volume = spheres(48, &BALLS);
    let s = scene(
        &format!(r#"{{"interpolation": "{interpolation}", {RGB}}}"#),
        "",
        160,
    );
    let r = Renderer::new(&s, volume.clone(), 2).unwrap();
    let image = r.render(None).image;
    let mut inter = [0usize; 3];
    let mut union = [0usize; 3];
    for y in 0..160 {
        for x in 0..160 {
            let c = image.pixels[(y * 160 + x) as usize];
            let seen = (0..3).find(|&k| c.w > 0.5 && c[k] > 0.5 * c.w);
            let disc = r.ray_input(x, y).and_then(|input| {
                let o = input.ray.origin;
                BALLS.iter().position(|&(centre, radius, _)| {
                    (o.x - centre[0]).powi(2) + (o.y - centre[1]).powi(2) < radius * radius
                })
            });
            for k in 0..3 {
                let (a, b) = (seen == Some(k), disc == Some(k));
                inter[k] += (a && b) as usize;
                union[k] += (a || b) as usize;
            }
        }
    }
    std::array::from_fn(|k| inter[k] as f64 / union[k].max(1) as f64)
}

#[test]
fn silhouettes_match_their_analytic_discs() {
    let smooth = silhouette_iou("smooth");
    let nearest = silhouette_iou("nearest");
    eprintln!("IoU smooth {smooth:?} nearest {nearest:?}");
    for k in 0..3 {
        assert!(
            smooth[k] > 0.93,
            "label {}: smooth IoU {}",
            k + 1,
            smooth[k]
        );
        assert!(
            nearest[k] > 0.90,
            "label {}: nearest IoU {}",
            k + 1,
            nearest[k]
        );
    }
    let mean = |v: [f64; 3]| v.iter().sum::<f64>() / 3.0;
    assert!(
        mean(smooth) > mean(nearest),
        "smooth {smooth:?} should follow the spheres closer than nearest {nearest:?}"
    );
}

/// A ball split into red (x < 24) and blue halves, translucent, seen obliquely, and a green
/// ball elsewhere: a ray that misses the green ball may only ever mix red and blue (ids
/// interpolated between 1 and 3 would pass through 2, green, at the split).
#[test]
fn no_pixel_takes_a_colour_no_label_blend_gives() {
    let n = 48;
    let mut ids = vec![0u8; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let d = |c: [f32; 3]| {
                    (i as f32 - c[0]).powi(2)
                        + (j as f32 - c[1]).powi(2)
                        + (k as f32 - c[2]).powi(2)
                };
                let at = i + n * (j + n * k);
                if d([24.0, 24.0, 24.0]) <= 144.0 {
                    ids[at] = if (i as f32) < 24.3 { 1 } else { 3 };
                } else if d([40.0, 40.0, 40.0]) <= 16.0 {
                    ids[at] = 2;
                }
            }
        }
    }
    let grid = Grid::new([n; 3], [1.0; 3], [0.0; 3]).unwrap();
    let volume = Volume::from_vec(grid, vec![0u8; n * n * n]).unwrap();
    let volume = Arc::new(
        volume
            .with_labels(Arc::new(LabelMap::from_u8([n; 3], ids).unwrap()))
            .unwrap(),
    );
    for interpolation in ["smooth", "nearest"] {
        let mut s = scene(
            &format!(
                r#"{{"interpolation": "{interpolation}", "default": {{"opacity": 0.15}}, {RGB}}}"#
            ),
            "",
            64,
        );
        s.camera.direction = [0.3, 1.0, 0.2];
        s.camera.projection = crate::camera::Projection::Perspective;
        let r = Renderer::new(&s, volume.clone(), 2).unwrap();
        let image = r.render(None).image;
        let (mut checked, mut mixed) = (0, 0);
        for y in 0..64 {
            for x in 0..64 {
                let c = image.pixels[(y * 64 + x) as usize];
                let Some(input) = r.ray_input(x, y) else {
                    continue;
                };
                // Distance of the green ball's centre from the ray (index space = world here).
                let (o, d) = (input.ray.origin, input.ray.direction.normalize());
                let to = glam::Vec3A::splat(40.0) - o;
                if (to - d * to.dot(d)).length() < 6.0 || c.w < 1e-3 {
                    continue;
                }
                checked += 1;
                let straight = c.truncate() / c.w;
                assert!(
                    c.y.abs() < 1e-6,
                    "{interpolation} ({x}, {y}): green in {c:?}"
                );
                assert!(
                    (straight.x + straight.z - 1.0).abs() < 1e-4,
                    "{interpolation} ({x}, {y}): {straight:?} is no blend of red and blue"
                );
                mixed += (straight.x > 0.05 && straight.z > 0.05) as usize;
            }
        }
        assert!(
            checked > 200 && mixed > 30,
            "{interpolation}: {checked} pixels, {mixed} mixed"
        );
    }
}

#[test]
fn label_zero_is_transparent_and_hidden_labels_move_no_boundary() {
    let volume = spheres(
        40,
        &[([14.0, 20.0, 20.0], 8.0, 1), ([26.0, 20.0, 20.0], 8.0, 2)],
    );
    let all = render(&scene(&format!("{{{RGB}}}"), "", 64), &volume);
    let hidden = render(
        &scene(
            r#"{"entries": {"1": {"color": [1, 0, 0]}, "2": {"visible": false}}}"#,
            "",
            64,
        ),
        &volume,
    );
    let (mut red, mut gone) = (0, 0);
    for (a, b) in all.pixels.iter().zip(&hidden.pixels) {
        // No pixel gains anything, none keeps green; red stays where it was, and where the
        // label 2 ball hid it, red appears now only behind the removed ball.
        assert!(b.y == 0.0, "hidden label 2 still drawn: {b:?}");
        if a.x > 0.5 {
            red += 1;
            assert_eq!(a, b, "a red pixel changed when label 2 was hidden");
        }
        if a.y > 0.5 && b.w == 0.0 {
            gone += 1;
        }
    }
    assert!(red > 100 && gone > 50, "red {red}, emptied {gone}");
    // Label 0 is transparent: rays through the volume beside the balls stay empty, until
    // label 0 is made visible.
    let s = scene(&format!("{{{RGB}}}"), "", 64);
    let r = Renderer::new(&s, volume.clone(), 2).unwrap();
    let beside: Vec<usize> = (0..64 * 64)
        .filter(|&i| {
            r.ray_input(i as u32 % 64, i as u32 / 64)
                .is_some_and(|input| {
                    let o = input.ray.origin;
                    (o.x - 20.0).abs() > 16.0 || (o.y - 20.0).abs() > 10.0
                })
        })
        .collect();
    assert!(beside.len() > 100);
    assert!(beside.iter().all(|&i| all.pixels[i] == Vec4::ZERO));
    let zero = render(
        &scene(
            r#"{"entries": {"0": {"visible": true, "opacity": 0.01}}}"#,
            "",
            64,
        ),
        &volume,
    );
    assert!(
        beside.iter().all(|&i| zero.pixels[i].w > 0.0),
        "label 0 made visible is drawn"
    );
}

#[test]
fn skipping_stays_lossless_in_every_mode() {
    let volume = spheres(48, &BALLS);
    for mode in ["labels", "colorize", "outline"] {
        for interpolation in ["smooth", "nearest"] {
            let labels = format!(
                r#"{{"mode": "{mode}", "interpolation": "{interpolation}", "entries": {{"2": {{"visible": false}}, "3": {{"opacity": 0.4}}}}}}"#
            );
            let shaded = r#", "shading": {"enabled": true}"#;
            let on = scene(&labels, shaded, 48);
            let mut off = on.clone();
            off.render.acceleration = Acceleration::NONE;
            off.render.acceleration.ert = true;
            let r = Renderer::new(&on, volume.clone(), 2).unwrap();
            let fill = r.occupancy_fill().unwrap();
            assert!(fill < 0.8, "{mode}: occupancy {fill} skips nothing");
            let a = r.render(None).image;
            let b = render(&off, &volume);
            assert!(a.pixels.iter().any(|p| p.w > 0.1), "{mode}: empty image");
            assert_eq!(
                a.pixels, b.pixels,
                "{mode} {interpolation}: skipping changed pixels"
            );
        }
    }
}

/// Colorize with every label shown at factor 1 has the transfer function's opacity; the
/// colour is the label's, and a label without one takes the transfer function's.
#[test]
fn colorize_takes_opacity_from_the_transfer_function() {
    let volume = spheres(
        40,
        &[([14.0, 20.0, 20.0], 8.0, 1), ([26.0, 20.0, 20.0], 7.0, 2)],
    );
    let plain = {
        let mut s = scene("{}", "", 48);
        s.labels = None;
        render(&s, &volume)
    };
    // Label 0 shown too (colourless, so the transfer function's), so every sample is drawn.
    let colorized = render(
        &scene(
            r#"{"mode": "colorize", "entries": {"0": {"visible": true}, "1": {"color": [1, 0, 0]}}}"#,
            "",
            48,
        ),
        &volume,
    );
    let mut red = 0;
    for (p, c) in plain.pixels.iter().zip(&colorized.pixels) {
        assert!((p.w - c.w).abs() < 1e-5, "alpha {} vs {}", p.w, c.w);
        // Label 2 has no colour: the transfer function's white.
        if c.w > 0.0 && c.x > 0.0 {
            let white = (c.y - c.x).abs() < 1e-5 && (c.z - c.x).abs() < 1e-5;
            let only_red = c.y < 1e-6 && c.z < 1e-6;
            assert!(white || c.y < c.x, "{c:?} neither red, white nor between");
            red += only_red as usize;
        }
    }
    assert!(red > 50, "{red} red pixels");
    // Half the opacity factor: α' = 1 − (1 − α/2)^ratio per step, so less than the TF's.
    let half = render(
        &scene(
            r#"{"mode": "colorize", "default": {"opacity": 0.5}}"#,
            "",
            48,
        ),
        &volume,
    );
    for (p, h) in plain.pixels.iter().zip(&half.pixels) {
        assert!(
            h.w <= p.w + 1e-6 && (p.w == 0.0 || h.w < p.w),
            "{} vs {}",
            h.w,
            p.w
        );
    }
}

#[test]
fn outline_with_no_visible_label_is_the_plain_render() {
    let volume = spheres(40, &[([20.0, 20.0, 20.0], 10.0, 1)]);
    let mut s = scene("{}", "", 48);
    s.labels = None;
    let plain = render(&s, &volume);
    let none = render(
        &scene(
            r#"{"mode": "outline", "entries": {"1": {"visible": false}}}"#,
            "",
            48,
        ),
        &volume,
    );
    for (p, q) in plain.pixels.iter().zip(&none.pixels) {
        assert!((*p - *q).abs().max_element() < 1e-5, "{p:?} vs {q:?}");
    }
    let outlined = render(
        &scene(
            r#"{"mode": "outline", "entries": {"1": {"color": [0, 1, 0]}}}"#,
            "",
            48,
        ),
        &volume,
    );
    let green = outlined.pixels.iter().filter(|c| c.y > c.x + 0.1).count();
    assert!(green > 100, "{green} pixels show the green outline");
}

#[test]
fn ids_stay_integers_and_errors_name_their_key() {
    // Integer files of other types become u8/u16; floats with fractions are refused.
    let data = crate::volume::VoxelData::I32(crate::volume::Voxels::from_vec(vec![0, 3, 300, 7]));
    let m = LabelMap::from_voxels(&data, [4, 1, 1], "labels.source").unwrap();
    assert_eq!(
        (m.bytes_per_id(), m.max_id(), m.get(2, 0, 0)),
        (2, 300, 300)
    );
    let small = crate::volume::VoxelData::I16(crate::volume::Voxels::from_vec(vec![0, 3, 2, 1]));
    assert_eq!(
        LabelMap::from_voxels(&small, [4, 1, 1], "k")
            .unwrap()
            .bytes_per_id(),
        1
    );
    let float = crate::volume::VoxelData::F32(crate::volume::Voxels::from_vec(vec![0.0, 1.5]));
    let e = LabelMap::from_voxels(&float, [2, 1, 1], "labels.source").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("labels.source: voxel 1 holds 1.5"),
        "{e}"
    );
    // A u8 volume shares its storage: no copy.
    let u8s = crate::volume::VoxelData::U8(crate::volume::Voxels::from_vec(vec![1u8, 2]));
    let shared = LabelMap::from_voxels(&u8s, [2, 1, 1], "k").unwrap();
    match (shared.ids(), &u8s) {
        (LabelIds::U8(a), crate::volume::VoxelData::U8(b)) => {
            assert_eq!(a.as_slice().as_ptr(), b.as_slice().as_ptr())
        }
        _ => panic!("not u8"),
    }

    let parse = |labels: &str, render: &str| {
        let text = format!(
            r#"{{"volume": {{"source": "sphere"}}, "render": {{"step": 0.5 {render}}}, "labels": {labels}}}"#
        );
        Scene::from_json(&text, Path::new("s.json")).map_err(|e| e.to_string())
    };
    let cases = [
        (
            r#"{"entries": {"one": {}}}"#,
            "",
            "labels.entries.\"one\": 'one' is not a label id",
        ),
        (
            r#"{"entries": {"2": {"opacity": 2}}}"#,
            "",
            "labels.entries.\"2\".opacity",
        ),
        (
            r#"{"default": {"color": [1, 2, 0]}}"#,
            "",
            "labels.default.color",
        ),
        (r#"{"unit_distance": 0}"#, "", "labels.unit_distance"),
        (
            r#"{"mode": "surface"}"#,
            "",
            "labels.mode: unknown variant `surface`",
        ),
        (
            r#"{}"#,
            r#", "mode": "mip""#,
            "labels: label maps render in composite mode",
        ),
        (
            r#"{"entries": {"1": {"colour": [1, 0, 0]}}}"#,
            "",
            "unknown field `colour`",
        ),
    ];
    for (labels, render, want) in cases {
        let e = parse(labels, render).unwrap_err();
        assert!(e.contains(want), "{labels}: {e}");
    }
    // A labels-mode scene needs no transfer function; round trip keeps the key.
    let s = parse(
        r#"{"source": "seg.nrrd", "entries": {"4": {"name": "liver"}}}"#,
        "",
    )
    .unwrap();
    let back = Scene::from_json(&s.to_json(), Path::new("s.json")).unwrap();
    assert_eq!(back.labels, s.labels);
    assert!(s.render_transfer_function().is_ok());

    // The label grid must be the volume's.
    let volume = spheres(8, &[]);
    let other = Volume::from_vec(
        Grid::new([8, 8, 9], [1.0; 3], [0.0; 3]).unwrap(),
        vec![0u8; 576],
    )
    .unwrap();
    let e = load::labels_on_grid(&other, &volume, Path::new("seg.nrrd")).unwrap_err();
    assert!(
        e.to_string()
            .contains("labels.source (seg.nrrd): the label grid [8, 8, 9]"),
        "{e}"
    );
    let shifted = other.clone();
    let _ = shifted;
    let moved = Volume::from_vec(
        Grid::new([8; 3], [1.0; 3], [0.5, 0.0, 0.0]).unwrap(),
        vec![0u8; 512],
    )
    .unwrap();
    let e = load::labels_on_grid(&moved, &volume, Path::new("seg.nrrd")).unwrap_err();
    assert!(e.to_string().contains("origin"), "{e}");
    // A scene whose labels.source was never loaded says so.
    let s = scene(r#"{"source": "seg.nrrd"}"#, "", 8);
    let bare = Arc::new(
        Volume::from_vec(
            Grid::new([8; 3], [1.0; 3], [0.0; 3]).unwrap(),
            vec![0.0f32; 512],
        )
        .unwrap(),
    );
    let e = Renderer::new(&s, bare, 1).err().unwrap().to_string();
    assert!(
        e.starts_with("labels.source: 'seg.nrrd' was not loaded"),
        "{e}"
    );
}

/// Smooth classification: a two-label edge splits at weight 0.5, and the winner's indicator
/// gradient points into its region.
#[test]
fn smooth_boundaries_sit_at_half_weight() {
    // Labels 1 | 2 along x on a 2×2×2 cell.
    let ids: Vec<u8> = (0..8).map(|c| if c & 1 == 0 { 1 } else { 2 }).collect();
    let dims = [2, 2, 2];
    for (x, want) in [(0.2, 1), (0.49, 1), (0.51, 2), (0.9, 2)] {
        let s = classify(
            &ids,
            dims,
            glam::Vec3A::new(x, 0.3, 0.7),
            LabelInterpolation::Smooth,
        );
        assert_eq!(s.id, want, "x = {x}");
        assert!(s.boundary);
        assert!((s.weight - if want == 1 { 1.0 - x } else { x }).abs() < 1e-6);
    }
    let g = indicator_gradient(&ids, dims, glam::Vec3A::new(0.3, 0.5, 0.5), 1);
    assert!(
        (g - glam::Vec3A::new(-1.0, 0.0, 0.0)).length() < 1e-6,
        "{g:?}"
    );
    // Three labels at a corner: the largest summed weight wins, not the nearest corner.
    let ids: Vec<u8> = vec![1, 2, 2, 3, 2, 3, 3, 3];
    let s = classify(
        &ids,
        dims,
        glam::Vec3A::new(0.3, 0.3, 0.3),
        LabelInterpolation::Smooth,
    );
    let n = classify(
        &ids,
        dims,
        glam::Vec3A::new(0.3, 0.3, 0.3),
        LabelInterpolation::Nearest,
    );
    assert_eq!((s.id, n.id), (2, 1));
}

#[test]
fn cut_faces_shade_label_samples_with_the_plane_normal() {
    // A red ball cut in half by a plane facing the eye (keep z ≥ 24; the eye is on −z),
    // drawn opaque at its first sample, headlight with ambient 0.2 and diffuse 0.7. Inside
    // the ball the label's indicator is flat: without cut faces the cut is unshaded (red 1);
    // with them it takes the face's normal, which faces the light: red 0.2 + 0.7 = 0.9.
    let volume = spheres(48, &[([24.0, 24.0, 24.0], 10.0, 1)]);
    let labels = r#"{"mode": "labels", "entries": {"1": {"color": [1, 0, 0]}}}"#;
    let shaded = r#", "shading": {"enabled": true, "ambient": 0.2, "diffuse": 0.7,
                                  "specular": 0.0}"#;
    let centre = |cut_faces: bool| {
        let clip = format!(
            r#"{shaded}, "clip": {{"planes": [[0, 0, 1, -24]], "cut_faces": {cut_faces}}}"#
        );
        let img = render(&scene(labels, &clip, 16), &volume);
        img.pixels[(8 * 16 + 8) as usize]
    };
    let (plain, face) = (centre(false), centre(true));
    assert!((plain.w - 1.0).abs() < 1e-6 && (face.w - 1.0).abs() < 1e-6);
    assert!(
        (plain.x - 1.0).abs() < 1e-4,
        "unshaded inside the label: {plain}"
    );
    assert!((face.x - 0.9).abs() < 1e-4, "lit by the cut face: {face}");
    assert!(face.y.abs() < 1e-6 && face.z.abs() < 1e-6);
}
