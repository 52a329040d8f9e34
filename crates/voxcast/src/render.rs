//! The renderer: resolves a scene against its volume once (tables, prefilter, camera), then
//! renders frames in tiles over a thread pool. Every pixel is computed independently, so the
//! image is bit-identical whatever the thread count.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use glam::DVec3;

use crate::accel::{
    DepthBounds, ExtremeBounds, Macrocells, Occupancy, ParcBoxes, Pyramid, PyramidClass,
    SkipIntervals, Visibility,
};
use crate::camera::{orbit, Camera};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::integrate::{GradientOpacity, Integrator, Lossy, RayInput};
use crate::interval::WholeRay;
use crate::sample::{
    prefilter_bspline, BSplineKernel, CatmullRomKernel, Cubic, Field, Interpolation, Nearest,
    Trilinear,
};
use crate::scene::{Mode, Scene};
use crate::shade::{LightKind, Shader, MIN_GRADIENT};
use crate::transfer::{Lut, PreIntegrated, Table2d, TransferFunction};
use crate::volume::Volume;
use crate::with_voxels;
use tables::{tables, two_d_tables};

/// Evaluates `$body` with `$field` bound to the renderer's reconstruction filter over its
/// voxel type: one monomorphized copy of the integrators per (filter, type).
macro_rules! with_field {
    ($r:expr, |$field:ident| $body:expr) => {{
        let dims = $r.volume.grid().dims;
        match $r.scene.render.interpolation {
            Interpolation::Nearest => with_voxels!($r.volume.data(), |v| {
                let $field = &Nearest::new(v, dims);
                $body
            }),
            Interpolation::Trilinear => with_voxels!($r.volume.data(), |v| {
                let $field = &Trilinear::new(v, dims);
                $body
            }),
            Interpolation::CatmullRom => with_voxels!($r.volume.data(), |v| {
                let $field = &Cubic::<_, CatmullRomKernel>::new(v, dims);
                $body
            }),
            Interpolation::Bspline => with_voxels!($r.volume.data(), |v| {
                let $field = &Cubic::<_, BSplineKernel>::new(v, dims);
                $body
            }),
            Interpolation::Tricubic => {
                let c = $r
                    .coefficients
                    .as_deref()
                    .expect("coefficients are built for tricubic");
                let $field = &Cubic::<f32, BSplineKernel>::new(c, dims);
                $body
            }
        }
    }};
}

/// One rendered frame and what it cost.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image.
    pub image: Image,
    /// Samples taken (reconstructions along rays, not counting gradients).
    pub samples: u64,
}

/// Progress callback: (tiles done, tiles in all); called from worker threads.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// A scene resolved against its volume, ready to render frames.
pub struct Renderer {
    volume: Arc<Volume>,
    /// B-spline coefficients, only for `tricubic` (one f32 per voxel).
    coefficients: Option<Vec<f32>>,
    scene: Scene,
    tf: TransferFunction,
    lut: Lut,
    display_lut: Lut,
    preintegrated: Option<PreIntegrated>,
    gradient_opacity: Option<GradientOpacity>,
    /// The 2D transfer function's table and its value-axis projection (what skipping reads).
    two_d: Option<(Table2d, Lut)>,
    camera: Camera,
    /// Empty-space skipping: block bounds (per volume) and occupancy (per transfer function).
    skipping: Option<(Macrocells, Occupancy)>,
    /// PARC: the surface blocks of the occupancy (per transfer function).
    parc: Option<ParcBoxes>,
    /// Mean/min/max pyramids (per volume) and their classification (per transfer function),
    /// for the lossy techniques.
    pyramid: Option<(Pyramid, PyramidClass)>,
    /// MIP / MinIP skipping: block bounds (per volume) and thresholds (per transfer function).
    extremes: Option<(Macrocells, ExtremeBounds)>,
    /// Trace eight rays at once where the integrator can (see [`Renderer::set_packets`]).
    packets: bool,
    pool: rayon::ThreadPool,
    /// The brick cache, for a renderer whose voxels are read on demand (`render/bricked.rs`).
    bricks: Option<bricked::Bricks>,
    /// The label map and its styles, when the scene draws one.
    labels: Option<crate::label::LabelState>,
    /// The channels and their tables, for a multi-channel scene.
    channels: Option<crate::channel::ChannelState>,
    /// The box of a larger volume this renderer draws, when it draws only part of one
    /// (`render/portion.rs`).
    portion: Option<crate::portion::Portion>,
}

impl Renderer {
    /// Resolves `scene` against `volume` on a pool of `threads` (0 = one per core).
    pub fn new(scene: &Scene, volume: Arc<Volume>, threads: usize) -> Result<Renderer> {
        Renderer::build(scene, volume, None, threads)
    }

    /// [`Renderer::new`], for the whole volume or, with `portion`, for that part of it.
    fn build(
        scene: &Scene,
        volume: Arc<Volume>,
        portion: Option<crate::portion::Portion>,
        threads: usize,
    ) -> Result<Renderer> {
        scene.validate()?;
        let grid = volume.grid();
        if grid.dims.iter().any(|&n| n < 2) {
            return Err(Error::invalid(
                "volume",
                format!(
                    "{:?} is flat: rendering needs at least two grid points per axis",
                    grid.dims
                ),
            ));
        }
        // Sample positions are f32 grid indices truncated without checks: keep every axis
        // well inside f32's exact integer range.
        if grid.dims.iter().any(|&n| n > 1 << 24) {
            return Err(Error::invalid(
                "volume",
                format!(
                    "{:?}: an axis over 2^24 grid points cannot be sampled in single precision",
                    grid.dims
                ),
            ));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| {
                Error::Unsupported(format!("cannot start {threads} render threads: {e}"))
            })?;
        let coefficients = (scene.render.interpolation == Interpolation::Tricubic).then(|| {
            pool.install(|| with_voxels!(volume.data(), |v| prefilter_bspline(v, grid.dims)))
        });
        let tf = scene.render_transfer_function()?;
        let (lut, display_lut, preintegrated, gradient_opacity) = tables(scene, &volume, &tf);
        let two_d = two_d_tables(scene, &volume, &tf);
        let camera = place_camera(scene, portion.as_ref().map_or(&volume, |p| p.whole()))?;
        let labels = crate::label::LabelState::resolve(scene, &volume)?;
        let channels = crate::channel::ChannelState::resolve(scene, &volume)?;
        let mut renderer = Renderer {
            volume,
            coefficients,
            scene: scene.clone(),
            tf,
            lut,
            display_lut,
            preintegrated,
            gradient_opacity,
            two_d,
            camera,
            skipping: None,
            parc: None,
            pyramid: None,
            extremes: None,
            packets: packets_enabled(),
            pool,
            bricks: None,
            labels,
            channels,
            portion,
        };
        renderer.build_channel_cells();
        renderer.skipping = renderer.build_skipping();
        if scene.render.acceleration.parc {
            renderer.parc = renderer
                .skipping
                .as_ref()
                .map(|(_, o)| renderer.pool.install(|| ParcBoxes::build(o)));
        }
        renderer.pyramid = renderer.build_pyramid();
        renderer.extremes = renderer.build_extremes();
        Ok(renderer)
    }

    /// The pyramids when a lossy technique is on and the scene composites front to back
    /// (the only integrator that uses them).
    fn build_pyramid(&self) -> Option<(Pyramid, PyramidClass)> {
        let r = &self.scene.render;
        if self.bricks.is_some()
            || self.labels.is_some()
            || !r.acceleration.lossy()
            || r.mode != Mode::Composite
            || r.compositing != crate::scene::Compositing::FrontToBack
        {
            return None;
        }
        let dims = self.volume.grid().dims;
        self.pool.install(|| {
            let pyramid = with_voxels!(self.volume.data(), |v| Pyramid::build(v, dims));
            let class = PyramidClass::build(&pyramid, &self.display_lut);
            (!pyramid.is_empty()).then_some((pyramid, class))
        })
    }

    /// Macrocells and occupancy when the scene asks for empty-space skipping and its mode
    /// can use it (composite and isosurface; MIP and MinIP skip by `build_extremes`).
    fn build_skipping(&self) -> Option<(Macrocells, Occupancy)> {
        let r = &self.scene.render;
        let wanted = r.acceleration.ess || r.acceleration.parc;
        if !wanted || self.bricks.is_some() || !matches!(r.mode, Mode::Composite | Mode::Isosurface)
        {
            return None;
        }
        let cells = self.macrocells();
        let occupancy = self.occupancy_for(&cells);
        Some((cells, occupancy))
    }

    /// Macrocells and their MIP / MinIP thresholds when the scene asks for empty-space
    /// skipping in one of those modes.
    fn build_extremes(&self) -> Option<(Macrocells, ExtremeBounds)> {
        let r = &self.scene.render;
        // A bricked renderer holds no voxels to bound (its bricks are read on demand).
        if !r.acceleration.ess
            || !matches!(r.mode, Mode::Mip | Mode::Minip)
            || self.bricks.is_some()
        {
            return None;
        }
        let cells = self.macrocells();
        let bounds = ExtremeBounds::build(&cells, &self.display_lut);
        Some((cells, bounds))
    }

    /// The block bounds of the scene's reconstruction.
    fn macrocells(&self) -> Macrocells {
        let r = &self.scene.render;
        let dims = self.volume.grid().dims;
        self.pool.install(|| match &self.coefficients {
            Some(c) => Macrocells::build(c, dims, r.interpolation),
            None => with_voxels!(self.volume.data(), |v| Macrocells::build(
                v,
                dims,
                r.interpolation
            )),
        })
    }

    /// The occupancy of `cells` under the current classification (with proximity distances
    /// when the scene asks for them).
    fn occupancy_for(&self, cells: &Macrocells) -> Occupancy {
        let r = &self.scene.render;
        let visibility = match r.mode {
            Mode::Isosurface => Visibility::Iso(self.integrator().iso_value),
            _ => Visibility::Opacity(self.two_d.as_ref().map_or(&self.lut, |t| &t.1)),
        };
        let dims = self.volume.grid().dims;
        let occupancy = match self.channel_occupancy(cells) {
            Some(union) => union,
            None => self.pool.install(|| {
                let occupancy = Occupancy::build(cells, visibility);
                match &self.labels {
                    Some(l) => l.occupancy(occupancy),
                    None => occupancy,
                }
            }),
        };
        let occupancy = occupancy.with_cell_mask(dims);
        if r.acceleration.proximity {
            occupancy.with_distances()
        } else {
            occupancy
        }
    }

    /// Fraction of macrocells visible under the current classification (`None` without
    /// skipping).
    pub fn occupancy_fill(&self) -> Option<f64> {
        self.skipping.as_ref().map(|(_, o)| o.fill())
    }

    /// The scene being rendered.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The volume being rendered.
    pub fn volume(&self) -> &Arc<Volume> {
        &self.volume
    }

    /// The volume the camera is placed around and the rays enter: the whole one, also for a
    /// renderer of a portion of it.
    pub(crate) fn camera_volume(&self) -> &Volume {
        self.portion.as_ref().map_or(&self.volume, |p| p.whole())
    }

    /// The resolved transfer function.
    pub fn transfer_function(&self) -> &TransferFunction {
        &self.tf
    }

    /// The placed camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Moves the camera (and resizes the image) without redoing any per-volume or
    /// per-transfer-function work: what a turntable or an interactive view needs.
    pub fn set_view(
        &mut self,
        camera: crate::scene::CameraSpec,
        width: u32,
        height: u32,
    ) -> Result<()> {
        let mut scene = self.scene.clone();
        scene.camera = camera;
        scene.image.width = width;
        scene.image.height = height;
        scene.validate()?;
        self.camera = place_camera(&scene, self.camera_volume())?;
        self.scene = scene;
        Ok(())
    }

    /// Replaces the transfer function: rebuilds the tables and the occupancy under it (the
    /// macrocells' value bounds stay), nothing per volume. What a transfer-function editor
    /// calls on every edit.
    pub fn set_transfer_function(
        &mut self,
        spec: crate::scene::TransferFunctionSpec,
    ) -> Result<()> {
        let mut scene = self.scene.clone();
        scene.transfer_function = spec;
        scene.validate()?;
        self.tf = scene.render_transfer_function()?;
        self.scene = scene;
        self.reclassify();
        Ok(())
    }

    /// Rebuilds the classification tables (LUTs, pre-integration, gradient opacity) for the
    /// current scene and transfer function.
    fn rebuild_tables(&mut self) {
        let (lut, display_lut, preintegrated, gradient_opacity) =
            tables(&self.scene, &self.volume, &self.tf);
        self.lut = lut;
        self.display_lut = display_lut;
        self.preintegrated = preintegrated;
        self.gradient_opacity = gradient_opacity;
        if let Some(l) = &mut self.labels {
            l.restep(self.scene.render.step);
        }
        self.retable_channels();
        self.two_d = two_d_tables(&self.scene, &self.volume, &self.tf);
    }

    /// Rebuilds what depends on the classification (tables, occupancy, PARC boxes, the
    /// pyramid's classes) under the current scene; the per-volume structures stay.
    fn reclassify(&mut self) {
        self.rebuild_tables();
        if let Some((cells, _)) = self.skipping.take() {
            let occupancy = self.occupancy_for(&cells);
            self.skipping = Some((cells, occupancy));
        }
        if self.parc.is_some() {
            self.parc = self
                .skipping
                .as_ref()
                .map(|(_, o)| self.pool.install(|| ParcBoxes::build(o)));
        }
        if let Some((cells, _)) = self.extremes.take() {
            let bounds = ExtremeBounds::build(&cells, &self.display_lut);
            self.extremes = Some((cells, bounds));
        }
        if let Some((pyramid, _)) = self.pyramid.take() {
            let class = self
                .pool
                .install(|| PyramidClass::build(&pyramid, &self.display_lut));
            self.pyramid = Some((pyramid, class));
        }
    }

    /// Replaces the render settings, redoing only what they change: shading, jitter, early
    /// termination, refinement and the lossy thresholds nothing at all (the integrator reads
    /// them per frame); step, classification and the iso value the classification work of
    /// [`Renderer::set_transfer_function`]; interpolation, mode, compositing and acceleration
    /// the per-volume structures they select (prefilter, macrocells, pyramids). What an
    /// interactive view calls to trade the step for speed while the camera moves.
    pub fn set_render(&mut self, render: crate::scene::RenderSpec) -> Result<()> {
        let mut scene = self.scene.clone();
        scene.render = render;
        scene.validate()?;
        let old = std::mem::replace(&mut self.scene, scene);
        let (o, n) = (&old.render, &self.scene.render);
        let structural = o.interpolation != n.interpolation
            || o.mode != n.mode
            || o.compositing != n.compositing
            || o.acceleration != n.acceleration;
        let classification =
            o.step != n.step || o.classification != n.classification || o.iso_value != n.iso_value;
        if o.interpolation != n.interpolation && self.bricks.is_some() {
            self.scene = old;
            return Err(Error::invalid(
                "render.interpolation",
                "a bricked renderer's filter is its brick cache's",
            ));
        }
        if o.interpolation != n.interpolation {
            let dims = self.volume.grid().dims;
            self.coefficients = (n.interpolation == Interpolation::Tricubic).then(|| {
                self.pool
                    .install(|| with_voxels!(self.volume.data(), |v| prefilter_bspline(v, dims)))
            });
        }
        if structural {
            self.rebuild_tables();
            self.build_channel_cells();
            self.skipping = self.build_skipping();
            self.parc = match (&self.skipping, self.scene.render.acceleration.parc) {
                (Some((_, o)), true) => Some(self.pool.install(|| ParcBoxes::build(o))),
                _ => None,
            };
            self.pyramid = self.build_pyramid();
            self.extremes = self.build_extremes();
        } else if classification {
            self.reclassify();
        }
        Ok(())
    }

    /// Traces eight neighbouring rays at once where the frame allows it (on by default,
    /// unless `VOXCAST_PACKETS=off`); off, every ray goes through the one-ray integrator.
    /// The images are bit-identical either way: this is for timing one against the other.
    pub fn set_packets(&mut self, on: bool) {
        self.packets = on;
    }

    /// Will frames trace eight rays at once? (Packets are on, the CPU has AVX2, and the
    /// scene is one the packet integrator covers: see `Integrator::packets`.)
    pub fn packets_active(&self) -> bool {
        self.bricks.is_none()
            && self.channels.is_none()
            && self.packets
            && !self.cut_faces()
            && with_field!(self, |field| self.integrator().packets(field))
    }

    /// Does the scene shade cut faces (composite mode)? Frames then trace one ray at a time.
    fn cut_faces(&self) -> bool {
        let r = &self.scene.render;
        r.mode == Mode::Composite && r.clip.as_ref().is_some_and(|c| c.cut_faces)
    }

    /// PARC's depth buffers for the current view: the per-frame work, public so that its
    /// cost can be timed on its own. `None` unless `parc` is on and the mode can skip, and
    /// for views whose rays may start inside the volume (the eye in it, or an orthographic
    /// image plane through it), which PARC leaves whole.
    pub fn depth_bounds(&self) -> Option<DepthBounds> {
        // A portion's rays enter the whole volume's box, not the one PARC's boxes are in.
        if self.portion.is_some() {
            return None;
        }
        let boxes = self.parc.as_ref()?;
        let grid = self.volume.grid();
        let (lo, hi) = grid.bounds();
        let c = &self.camera;
        let starts_inside = match c.projection {
            crate::camera::Projection::Perspective => {
                c.eye.cmpge(lo).all() && c.eye.cmple(hi).all()
            }
            // Some ray starts inside unless the whole box lies beyond the image plane.
            crate::camera::Projection::Orthographic => (0..8).any(|i| {
                let corner = DVec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                (corner - c.eye).dot(c.forward) <= 0.0
            }),
        };
        if starts_inside {
            return None;
        }
        let margin = self.integrator().step;
        let rays = PixelRays::new(self);
        Some(self.pool.install(|| {
            DepthBounds::build(boxes, c, lo, DVec3::from(grid.spacing), margin, |x, y| {
                rays.input(x, y).map(|(input, _)| (input.ray, input.length))
            })
        }))
    }

    /// Renders one frame.
    pub fn render(&self, progress: Option<Progress>) -> Frame {
        self.render_until(progress, None)
            .expect("a frame without a cancel flag always completes")
    }

    /// Renders one frame unless `cancel` is set before it is done: the threads look at the
    /// flag before each tile, so a newer request ends the frame in flight within a tile's
    /// time (an interactive view's "latest wins"). `None` when cancelled; a frame that
    /// completes is bit-identical to [`Renderer::render`]'s.
    pub fn render_cancellable(
        &self,
        progress: Option<Progress>,
        cancel: &AtomicBool,
    ) -> Option<Frame> {
        self.render_until(progress, Some(cancel))
    }

    fn render_until(
        &self,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Option<Frame> {
        if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
            return None;
        }
        if self.bricks.is_some() {
            return self.render_bricked_or_blank(progress, cancel);
        }
        let bounds = self.depth_bounds();
        let bounds = bounds.as_ref();
        if let Some(state) = &self.channels {
            return self.render_channels(state, bounds, progress, cancel);
        }
        match &self.skipping {
            Some((_, occupancy)) if self.scene.render.acceleration.ess => {
                let skip = SkipIntervals {
                    occupancy,
                    margin: self.integrator().step,
                };
                with_field!(self, |field| self
                    .render_with(field, &skip, bounds, progress, cancel))
            }
            _ => with_field!(self, |field| self
                .render_with(field, &WholeRay, bounds, progress, cancel)),
        }
    }

    /// The per-pixel ray input: entry, length, view and sample offset; `None` when the ray
    /// misses the volume.
    pub fn ray_input(&self, x: u32, y: u32) -> Option<RayInput> {
        PixelRays::new(self).input(x, y).map(|(input, _)| input)
    }

    /// The distance along pixel (x, y)'s ray, from the eye, of the first crossing of the iso
    /// value (isosurface scenes), or `None` (always, for a bricked renderer).
    pub fn first_hit(&self, x: u32, y: u32) -> Option<f64> {
        if self.bricks.is_some() {
            return None;
        }
        let (input, t0) = PixelRays::new(self).input(x, y)?;
        let hit = with_field!(self, |field| self
            .integrator()
            .first_hit(field, &WholeRay, &input))?;
        Some(t0 + hit as f64)
    }

    /// The prefiltered B-spline coefficients (`tricubic` only; one f32 per voxel).
    pub fn coefficients(&self) -> Option<&[f32]> {
        self.coefficients.as_deref()
    }

    /// The empty-space skipping structures, when the scene uses them.
    pub fn skipping(&self) -> Option<(&Macrocells, &Occupancy)> {
        self.skipping.as_ref().map(|(c, o)| (c, o))
    }

    /// The sample offset of pixel (x, y) within each segment: 0.5, or its jitter.
    pub fn sample_offset(&self, x: u32, y: u32) -> f32 {
        let r = &self.scene.render;
        sample_offset(r.jitter, r.seed, x, y)
    }

    /// The frame's integration parameters, resolved from the scene (what every backend
    /// integrates with).
    pub fn integrator(&self) -> Integrator<'_> {
        let r = &self.scene.render;
        let grid = self.volume.grid();
        let h = grid.voxel_length();
        let range = self.volume.range();
        let shader = r.shading.enabled.then(|| Shader {
            ambient: r.shading.ambient as f32,
            diffuse: r.shading.diffuse as f32,
            specular: r.shading.specular as f32,
            shininess: r.shading.shininess as f32,
            light: match r.shading.light {
                LightKind::Headlight => None,
                LightKind::Directional => r
                    .shading
                    .light_direction
                    .map(|d| DVec3::from(d).normalize().as_vec3a()),
            },
        });
        Integrator {
            mode: r.mode,
            compositing: r.compositing,
            classification: r.classification,
            termination: if r.acceleration.ert {
                r.early_termination as f32
            } else {
                1.0
            },
            step: (r.step * h) as f32,
            lut: &self.lut,
            display_lut: &self.display_lut,
            preintegrated: self.preintegrated.as_ref(),
            shader,
            gradient_opacity: self.gradient_opacity.as_ref(),
            two_d: self.two_d.as_ref().map(|t| &t.0),
            inv_two_spacing: (0.5 / DVec3::from(grid.spacing)).as_vec3a(),
            min_gradient: MIN_GRADIENT * (range.span() / h) as f32,
            iso_value: r
                .iso_value
                .map_or(0.0, |v| self.tf.to_data(v, range) as f32),
            refinement: r.refinement,
            roulette: r.acceleration.rr.then(|| {
                (
                    1.0 - r.roulette_threshold as f32,
                    r.roulette_survival as f32,
                )
            }),
            cell_mask: match &self.skipping {
                Some((_, o)) if r.acceleration.ess => o.cell_mask.as_ref(),
                _ => None,
            },
            extremes: self.extremes.as_ref().map(|e| &e.1),
            labels: self
                .labels
                .as_ref()
                .map(|l| l.rays((r.step / self.tf.unit_distance) as f32, grid.spacing)),
            channels: self.channels.as_ref().map(|c| c.rays()),
            lossy: self.pyramid.as_ref().map(|(pyramid, class)| {
                let a = &r.acceleration;
                let on = |flag: bool, v: f64| if flag { v as f32 } else { 0.0 };
                Lossy {
                    pyramid,
                    class,
                    presence: on(a.presence, r.presence_threshold),
                    homogeneity: on(a.homogeneity, r.homogeneity_threshold),
                    beta: on(a.beta, r.beta_threshold),
                }
            }),
        }
    }

    /// Renders one frame reconstructing with `field` instead of the scene's filter (an
    /// analytic field, say, as the reference that filters are measured against). The field
    /// is addressed in this volume's grid indices.
    pub fn render_field<F: Field>(&self, field: &F) -> Frame {
        self.render_with(field, &WholeRay, None, None, None)
            .expect("a frame without a cancel flag always completes")
    }
}

/// Places the scene's camera around the volume (orbit form) or at its explicit eye.
pub fn place_camera(scene: &Scene, volume: &Volume) -> Result<Camera> {
    let c = &scene.camera;
    let (lo, hi) = volume.grid().bounds();
    let centre = (lo + hi) * 0.5;
    let diagonal = (hi - lo).length();
    // Rendering happens along the grid axes; a patient-space view is taken back into them
    // through the (orthonormal) direction matrix: grid component a = direction[a] · v.
    let (direction, up) = match c.view {
        None => (DVec3::from(c.direction), DVec3::from(c.up)),
        Some(view) => {
            let (d, u) = view.lps();
            let axes = volume.grid().direction.map(DVec3::from);
            let to_grid = |v: [f64; 3]| {
                DVec3::new(
                    axes[0].dot(v.into()),
                    axes[1].dot(v.into()),
                    axes[2].dot(v.into()),
                )
            };
            (to_grid(d), to_grid(u))
        }
    };
    let target = c.target.map_or(centre, DVec3::from);
    let eye = match c.eye {
        Some(e) => DVec3::from(e),
        None => {
            let d = orbit(direction.normalize(), up, c.azimuth, c.elevation);
            target + d * c.distance_factor * diagonal
        }
    };
    let im = &scene.image;
    Camera::look_at(
        eye,
        target,
        up,
        c.projection,
        c.fov_y_deg,
        im.width,
        im.height,
    )
}

/// Packets unless `VOXCAST_PACKETS=off` (read once per process).
fn packets_enabled() -> bool {
    use std::sync::OnceLock;
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("VOXCAST_PACKETS").is_none_or(|v| v != "off"))
}

/// Pixel (x, y)'s sample offset within each segment: its jitter, or 0.5 without.
fn sample_offset(jittered: bool, seed: u64, x: u32, y: u32) -> f32 {
    if jittered {
        jitter(seed, x, y)
    } else {
        0.5
    }
}

/// A per-pixel sample offset in [0, 1), fixed by (seed, x, y): splitmix64 of the three.
fn jitter(seed: u64, x: u32, y: u32) -> f32 {
    let mut z = seed ^ ((x as u64) << 32 | y as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

mod bricked;
mod channels;
mod kernel;
mod lod;
mod memory;
mod portion;
mod rays;
mod restyle_labels;
mod tables;
mod tiles;

pub use kernel::{cpu_features, Kernel};

use rays::PixelRays;

#[cfg(test)]
mod clip_tests;
#[cfg(test)]
mod interactive_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod two_d_tests;
