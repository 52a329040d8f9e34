//! The scene's clip for the shader: the half-spaces the engine resolved (relative to the
//! volume's low corner, as the shader's rays are) and the cut-face reach, in `Params`.

use voxcast::clip::MAX_HALF_SPACES;
use voxcast::scene::Mode;
use voxcast::Renderer;

use crate::params::Params;

/// `Params` with only the clip fields set: `clip` = (half-spaces in use, cut-face reach in
/// world units or 0 when off, 0, 0) and the half-spaces as (unit normal, offset).
pub(crate) fn clip_params(cpu: &Renderer) -> Params {
    let r = &cpu.scene().render;
    let resolved = r.clip.as_ref().and_then(|c| c.resolve(cpu.volume().grid()));
    let mut p = Params::default();
    if let Some(clip) = resolved {
        let planes = clip.planes();
        debug_assert!(planes.len() <= MAX_HALF_SPACES);
        for (slot, h) in p.clip_planes.iter_mut().zip(planes) {
            *slot = [
                h.normal.x as f32,
                h.normal.y as f32,
                h.normal.z as f32,
                h.offset as f32,
            ];
        }
        // Cut faces shade composite samples only, as on the CPU.
        let reach = match (clip.cut_face_width, r.mode) {
            (Some(w), Mode::Composite) => w as f32,
            _ => 0.0,
        };
        p.clip = [planes.len() as f32, reach, 0.0, 0.0];
    }
    p
}
