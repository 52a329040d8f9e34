// Label maps (the GPU twin of crates/voxcast/src/label and integrate/label.rs). The ids are
// an integer texture read with textureLoad, never filtered; `label_table` holds, after a
// header texel (x: step ÷ the transfer function's unit distance, y: ids in the table), each
// id's one-step opacity-weighted colour, then each id's style (straight RGB and opacity;
// r < 0: the transfer function's colour). LABELS: 0 none, 1 labels, 2 colorize, 3 outline.

@group(0) @binding(9) var label_ids: texture_3d<u32>;
@group(0) @binding(10) var<storage, read> label_table: array<vec4f>;

struct LabelSample {
    id: u32,
    boundary: bool,
}

fn label_at(i: vec3i) -> u32 {
    return textureLoad(label_ids, i - P.tex_origin.xyz, 0).r;
}

fn label_count() -> u32 {
    return u32(label_table[0].y);
}

fn label_step_colour(id: u32) -> vec4f {
    if id >= label_count() {
        return vec4f(0.0);
    }
    return label_table[1u + id];
}

fn label_style(id: u32) -> vec4f {
    if id >= label_count() {
        return vec4f(0.0);
    }
    return label_table[1u + label_count() + id];
}

fn corner_weight(c: u32, f: vec3f) -> f32 {
    let wx = select(1.0 - f.x, f.x, (c & 1u) != 0u);
    let wy = select(1.0 - f.y, f.y, (c & 2u) != 0u);
    let wz = select(1.0 - f.z, f.z, (c & 4u) != 0u);
    return wx * wy * wz;
}

fn corner_offset(c: u32) -> vec3i {
    return vec3i(i32(c & 1u), i32((c >> 1u) & 1u), i32((c >> 2u) & 1u));
}

// The label at p: nearest grid point's, or the largest trilinear indicator (ties: lower id).
fn classify_label(p: vec3f) -> LabelSample {
    let q = clamp_position(p);
    let i = cell_of(q);
    let f = q - vec3f(i);
    var ids: array<u32, 8>;
    var boundary = false;
    for (var c = 0u; c < 8u; c++) {
        ids[c] = label_at(i + corner_offset(c));
        boundary = boundary || ids[c] != ids[0];
    }
    if !boundary {
        return LabelSample(ids[0], false);
    }
    if LABEL_NEAREST {
        let c = u32(f.x >= 0.5) | (u32(f.y >= 0.5) << 1u) | (u32(f.z >= 0.5) << 2u);
        return LabelSample(ids[c], true);
    }
    var best = 0xffffffffu;
    var best_w = -1.0;
    for (var c = 0u; c < 8u; c++) {
        let l = ids[c];
        var seen = false;
        for (var d = 0u; d < c; d++) {
            seen = seen || ids[d] == l;
        }
        if seen {
            continue;
        }
        var w = 0.0;
        for (var d = 0u; d < 8u; d++) {
            if ids[d] == l {
                w += corner_weight(d, f);
            }
        }
        if w > best_w || (w == best_w && l < best) {
            best = l;
            best_w = w;
        }
    }
    return LabelSample(best, true);
}

// The gradient of label id's trilinear indicator at p, per world unit.
fn indicator_gradient(p: vec3f, id: u32) -> vec3f {
    let q = clamp_position(p);
    let i = cell_of(q);
    let f = q - vec3f(i);
    var g = vec3f(0.0);
    for (var c = 0u; c < 8u; c++) {
        if label_at(i + corner_offset(c)) != id {
            continue;
        }
        let b = vec3<bool>((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
        let w = select(1.0 - f, f, b);
        let s = select(vec3f(-1.0), vec3f(1.0), b);
        g += s * vec3f(w.y * w.z, w.x * w.z, w.x * w.y);
    }
    return g * P.inv_spacing.xyz;
}

// Shaded with the label's indicator normal, or within a cut face's reach with the face's.
fn shade_label(c: vec4f, t: f32, p: vec3f, id: u32) -> vec4f {
    if SHADING {
        return shade_min(c, shading_gradient(t, indicator_gradient(p, id)), 1e-6);
    }
    return c;
}

fn shade_intensity(c_in: vec4f, t: f32, p: vec3f) -> vec4f {
    var c = c_in;
    if SHADING || GRADIENT_OPACITY_ON {
        let g = gradient(p);
        if GRADIENT_OPACITY_ON {
            c *= gradient_opacity(length(g));
        }
        if SHADING {
            c = shade(c, shading_gradient(t, g));
        }
    }
    return c;
}

// One step's opacity-weighted, shaded colour at (t, p) under the labels.
fn label_colour(t: f32, p: vec3f) -> vec4f {
    if LABELS == 1u {
        let s = classify_label(p);
        let c = label_step_colour(s.id);
        if c.w <= 0.0 {
            return vec4f(0.0);
        }
        return shade_label(c, t, p, s.id);
    }
    if LABELS == 2u {
        let v = value(p);
        let base = lookup(v);
        if base.w <= 0.0 {
            return vec4f(0.0);
        }
        let s = classify_label(p);
        let style = label_style(s.id);
        if style.w <= 0.0 {
            return vec4f(0.0);
        }
        var a = base.w;
        if style.w < 1.0 {
            a = 1.0 - pow(1.0 - style.w * display_lookup(v).w, label_table[0].x);
        }
        var rgb = style.xyz;
        if style.x < 0.0 {
            rgb = base.xyz / base.w;
        }
        return shade_intensity(vec4f(rgb * a, a), t, p);
    }
    let s = classify_label(p);
    let c = label_step_colour(s.id);
    if s.boundary && c.w > 0.0 {
        return shade_label(c, t, p, s.id);
    }
    let base = lookup(value(p));
    if base.w <= 0.0 {
        return vec4f(0.0);
    }
    return shade_intensity(base, t, p);
}

// `segment` under the labels: the sample's colour, the shortened last segment corrected.
fn label_segment(t: f32, len: f32, p: vec3f) -> vec4f {
    var c = label_colour(t, p);
    if len != lattice.step && c.w > 0.0 {
        let a = 1.0 - pow(1.0 - min(c.w, 1.0), len / lattice.step);
        c *= a / c.w;
    }
    return c;
}
