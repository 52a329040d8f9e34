// voxcast's ray caster as one WGSL compute shader, in two files: this one (the scene's
// parameters and bindings, reconstruction, classification and shading; the GPU twin of
// crates/voxcast/src/{sample,transfer,shade}) and raycast.wgsl (rays, the lattice, the
// integrators of crates/voxcast/src/integrate). Every constant in UPPER CASE is prepended by
// shader.rs for the scene at hand, so each pipeline carries only the code its scene uses.
//
// One invocation integrates one pixel's ray, over the part of the ray that lies in the brick
// this pass binds; per-pixel state (colour, transmittance, ...) lives in storage buffers so a
// volume split into bricks composites across passes exactly as one pass would.

struct Params {
    eye: vec4f,             // xyz: eye relative to the volume's low corner (world); w: half height
    forward: vec4f,         // w: aspect (width / height)
    right: vec4f,           // w: step (world)
    up: vec4f,              // w: 1 − termination (transmittance floor)
    extent: vec4f,          // xyz: high − low corner (world); w: min gradient
    inv_spacing: vec4f,     // xyz: grid indices per world unit; w: iso value (data)
    inv_two_spacing: vec4f, // xyz: 1 / (2 spacing); w: value scale (texel → data)
    dims: vec4f,            // xyz: grid points per axis; w: value offset
    brick_lo: vec4f,        // xyz: the index box this pass owns; w: table lo (value of entry 0)
    brick_hi: vec4f,        // w: table scale (entries per value unit)
    tex_dims: vec4f,        // xyz: the brick texture's size; w: pre-integration table lo
    shade: vec4f,           // ambient, diffuse, specular, shininess
    light: vec4f,           // xyz: directional light (grid axes, unit); w: pre-integration scale
    roulette: vec4f,        // x: transmittance below which rays play; y: survival; z: gradient opacity scale; w: margin (world)
    tex_origin: vec4i,      // xyz: global index of texel 0 of the brick
    image: vec4u,           // width, height, pass index, whether this is the last pass
    blocks: vec4u,          // xyz: macrocells per axis; w: random seed
    clip: vec4f,            // x: clip half-spaces in use; y: cut-face reach (world, 0 = off)
    clip_planes: array<vec4f, 12>, // unit normal, offset: kept where dot(n, x) + w >= 0 (x from the low corner)
    two_d: vec4f,           // 2D transfer function: value lo, columns per value, gradient lo, rows per gradient unit
    two_d_shape: vec4f,     // columns, rows, world gradient length to the table's unit
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var volume: texture_3d<f32>;
@group(0) @binding(2) var volume_sampler: sampler;
// tables: [0, 4096) the step-corrected LUT, [4096, 8192) the display LUT, then the
// pre-integration table (256² entries), then the gradient-opacity factors packed 4 a texel,
// then the 2D transfer function's table (two_d.wgsl), when the scene has one.
@group(0) @binding(3) var<storage, read> tables: array<vec4f>;
// Macrocell occupancy: bit 0..7 the flag, 8..15 the proximity distance (in blocks).
@group(0) @binding(4) var<storage, read> occupancy: array<u32>;
@group(0) @binding(5) var<storage, read> offsets: array<f32>;
@group(0) @binding(6) var<storage, read_write> colour_state: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> aux_state: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> sample_counts: array<atomic<u32>>;

const LUT_ENTRIES: u32 = 4096u;
const DISPLAY_LUT: u32 = 4096u;
const PREINT: u32 = 8192u;
const PREINT_N: u32 = 256u;
const GRADIENT_OPACITY: u32 = 73728u; // PREINT + 256²
const GRADIENT_OPACITY_N: u32 = 1024u;
const BLOCK: f32 = 8.0;
const BIG: f32 = 1e30;
const BISECTION_STEPS: u32 = 12u;
const SECANT_STEPS: u32 = 6u;

// ---------------------------------------------------------------- reconstruction (sample/)

fn dims_i() -> vec3i {
    return vec3i(P.dims.xyz);
}

fn to_data(texel: f32) -> f32 {
    return texel * P.inv_two_spacing.w + P.dims.w;
}

// A global grid index (inside the grid) read from this pass's brick.
fn fetch(i: vec3i) -> f32 {
    return to_data(textureLoad(volume, i - P.tex_origin.xyz, 0).r);
}

// Positions outside the grid clamp onto it; NaN lands on 0 (as the CPU's `cells`).
fn clamp_position(p: vec3f) -> vec3f {
    let q = clamp(p, vec3f(0.0), P.dims.xyz - 1.0);
    return select(q, vec3f(0.0), q != q);
}

// The cell of a clamped position and the fraction within it (i ≤ n − 2).
fn cell_of(q: vec3f) -> vec3i {
    return min(vec3i(floor(q)), dims_i() - 2);
}

fn nearest_index(p: vec3f) -> vec3i {
    let r = clamp(floor(p + 0.5), vec3f(0.0), P.dims.xyz - 1.0);
    return vec3i(select(r, vec3f(0.0), r != r));
}

fn hw_sample(q: vec3f) -> f32 {
    let u = (q + 0.5 - vec3f(P.tex_origin.xyz)) / P.tex_dims.xyz;
    return to_data(textureSampleLevel(volume, volume_sampler, u, 0.0).r);
}

fn trilinear_corners(i: vec3i) -> array<f32, 8> {
    return array<f32, 8>(
        fetch(i), fetch(i + vec3i(1, 0, 0)), fetch(i + vec3i(0, 1, 0)), fetch(i + vec3i(1, 1, 0)),
        fetch(i + vec3i(0, 0, 1)), fetch(i + vec3i(1, 0, 1)), fetch(i + vec3i(0, 1, 1)),
        fetch(i + vec3i(1, 1, 1)));
}

// The CPU's blend order: z first, then y, then x.
fn blend(c: array<f32, 8>, f: vec3f) -> f32 {
    let lo = vec4f(c[0], c[1], c[2], c[3]);
    let hi = vec4f(c[4], c[5], c[6], c[7]);
    let m = lo + (hi - lo) * f.z;
    let n = m.xy + (m.zw - m.xy) * f.y;
    return n.x + (n.y - n.x) * f.x;
}

fn trilinear(p: vec3f) -> f32 {
    let q = clamp_position(p);
    if HW_FILTER {
        return hw_sample(q);
    }
    let i = cell_of(q);
    return blend(trilinear_corners(i), q - vec3f(i));
}

fn cubic_weights(t: f32) -> vec4f {
    let t2 = t * t;
    let t3 = t2 * t;
    if FILTER == 3u { // Catmull-Rom
        return vec4f(0.5 * (-t3 + 2.0 * t2 - t), 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                     0.5 * (-3.0 * t3 + 4.0 * t2 + t), 0.5 * (t3 - t2));
    }
    let s = 1.0 - t;
    return vec4f(s * s * s, 3.0 * t3 - 6.0 * t2 + 4.0, -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, t3)
        * (1.0 / 6.0);
}

// Mirrored border (index −1 reads 1, n reads n − 2), as the CPU's cubic stencil.
fn mirror(m_in: i32, n: i32) -> i32 {
    var m = m_in;
    let last = n - 1;
    if m < 0 { m = -m; }
    if m > last { m = 2 * last - m; }
    return clamp(m, 0, last);
}

struct Stencil {
    i: vec3i,
    wx: vec4f,
    wy: vec4f,
    wz: vec4f,
}

fn stencil(p: vec3f) -> Stencil {
    let q = clamp_position(p);
    let i = cell_of(q);
    let f = q - vec3f(i);
    return Stencil(i, cubic_weights(f.x), cubic_weights(f.y), cubic_weights(f.z));
}

fn tap(s: Stencil, x: i32, y: i32, z: i32) -> f32 {
    let n = dims_i();
    return fetch(vec3i(mirror(s.i.x - 1 + x, n.x), mirror(s.i.y - 1 + y, n.y),
                       mirror(s.i.z - 1 + z, n.z)));
}

fn cubic_taps(s: Stencil) -> f32 {
    var sum = 0.0;
    for (var z = 0; z < 4; z++) {
        var sy = 0.0;
        for (var y = 0; y < 4; y++) {
            let sx = s.wx[0] * tap(s, 0, y, z) + s.wx[1] * tap(s, 1, y, z)
                + s.wx[2] * tap(s, 2, y, z) + s.wx[3] * tap(s, 3, y, z);
            sy += s.wy[y] * sx;
        }
        sum += s.wz[z] * sy;
    }
    return sum;
}

// The cubic B-spline from 8 trilinear fetches [Sigg–Hadwiger]: per axis the two pairs of
// positive weights become one filtered fetch each, placed between the pair's texels.
fn bspline_fetches(s: Stencil) -> f32 {
    let g0 = vec3f(s.wx[0] + s.wx[1], s.wy[0] + s.wy[1], s.wz[0] + s.wz[1]);
    let g1 = vec3f(s.wx[2] + s.wx[3], s.wy[2] + s.wy[3], s.wz[2] + s.wz[3]);
    let base = vec3f(s.i);
    let h0 = base - 1.0 + vec3f(s.wx[1], s.wy[1], s.wz[1]) / g0;
    let h1 = base + 1.0 + vec3f(s.wx[3], s.wy[3], s.wz[3]) / g1;
    let v000 = hw_sample(vec3f(h0.x, h0.y, h0.z));
    let v100 = hw_sample(vec3f(h1.x, h0.y, h0.z));
    let v010 = hw_sample(vec3f(h0.x, h1.y, h0.z));
    let v110 = hw_sample(vec3f(h1.x, h1.y, h0.z));
    let v001 = hw_sample(vec3f(h0.x, h0.y, h1.z));
    let v101 = hw_sample(vec3f(h1.x, h0.y, h1.z));
    let v011 = hw_sample(vec3f(h0.x, h1.y, h1.z));
    let v111 = hw_sample(vec3f(h1.x, h1.y, h1.z));
    let z0 = g0.y * (g0.x * v000 + g1.x * v100) + g1.y * (g0.x * v010 + g1.x * v110);
    let z1 = g0.y * (g0.x * v001 + g1.x * v101) + g1.y * (g0.x * v011 + g1.x * v111);
    return g0.z * z0 + g1.z * z1;
}

fn cubic(p: vec3f) -> f32 {
    let s = stencil(p);
    if FILTER == 2u && HW_FILTER {
        // The fetch trick needs the whole 4³ stencil inside the grid (no mirroring).
        if all(s.i >= vec3i(1)) && all(s.i + 2 <= dims_i() - 1) {
            return bspline_fetches(s);
        }
    }
    return cubic_taps(s);
}

fn value(p: vec3f) -> f32 {
    if FILTER == 0u {
        return fetch(nearest_index(p));
    } else if FILTER == 1u {
        return trilinear(p);
    }
    return cubic(p);
}

fn gradient(p: vec3f) -> vec3f {
    let gx = value(p + vec3f(1.0, 0.0, 0.0)) - value(p - vec3f(1.0, 0.0, 0.0));
    let gy = value(p + vec3f(0.0, 1.0, 0.0)) - value(p - vec3f(0.0, 1.0, 0.0));
    let gz = value(p + vec3f(0.0, 0.0, 1.0)) - value(p - vec3f(0.0, 0.0, 1.0));
    return vec3f(gx, gy, gz) * P.inv_two_spacing.xyz;
}

// ---------------------------------------------------------------- classification (transfer/)

fn lut_index(v: f32) -> u32 {
    let x = clamp((v - P.brick_lo.w) * P.brick_hi.w, 0.0, f32(LUT_ENTRIES - 1u));
    return u32(select(x, 0.0, x != x) + 0.5);
}

fn lookup(v: f32) -> vec4f {
    return tables[lut_index(v)];
}

fn display_lookup(v: f32) -> vec4f {
    return tables[DISPLAY_LUT + lut_index(v)];
}

// Pre-classification: classify the voxels, then interpolate the colours [WMG98].
fn classified(p: vec3f) -> vec4f {
    if FILTER == 0u {
        return lookup(fetch(nearest_index(p)));
    } else if FILTER == 1u {
        let q = clamp_position(p);
        let i = cell_of(q);
        let f = q - vec3f(i);
        let v = trilinear_corners(i);
        let x00 = mix(lookup(v[0]), lookup(v[1]), f.x);
        let x10 = mix(lookup(v[2]), lookup(v[3]), f.x);
        let x01 = mix(lookup(v[4]), lookup(v[5]), f.x);
        let x11 = mix(lookup(v[6]), lookup(v[7]), f.x);
        return mix(mix(x00, x10, f.y), mix(x01, x11, f.y), f.z);
    }
    let s = stencil(p);
    var sum = vec4f(0.0);
    for (var z = 0; z < 4; z++) {
        for (var y = 0; y < 4; y++) {
            for (var x = 0; x < 4; x++) {
                sum += lookup(tap(s, x, y, z)) * (s.wz[z] * s.wy[y] * s.wx[x]);
            }
        }
    }
    // Cubic weights go negative: keep opacity in [0, 1] and colour within opacity.
    let a = clamp(sum.w, 0.0, 1.0);
    return vec4f(clamp(sum.xyz, vec3f(0.0), vec3f(a)), a);
}

fn preintegrated(front: f32, back: f32) -> vec4f {
    let last = f32(PREINT_N - 1u);
    let x = clamp((front - P.tex_dims.w) * P.light.w, 0.0, last);
    let y = clamp((back - P.tex_dims.w) * P.light.w, 0.0, last);
    let i = min(u32(x), PREINT_N - 2u);
    let j = min(u32(y), PREINT_N - 2u);
    let fx = x - f32(i);
    let fy = y - f32(j);
    let r = PREINT + i * PREINT_N + j;
    let r0 = tables[r] + (tables[r + 1u] - tables[r]) * fy;
    let s = r + PREINT_N;
    let r1 = tables[s] + (tables[s + 1u] - tables[s]) * fy;
    return r0 + (r1 - r0) * fx;
}

fn gradient_opacity_entry(i: u32) -> f32 {
    return tables[GRADIENT_OPACITY + i / 4u][i % 4u];
}

fn gradient_opacity(length: f32) -> f32 {
    let x = clamp(length * P.roulette.z, 0.0, f32(GRADIENT_OPACITY_N - 1u));
    let i = min(u32(x), GRADIENT_OPACITY_N - 2u);
    let f = x - f32(i);
    let a = gradient_opacity_entry(i);
    return a + (gradient_opacity_entry(i + 1u) - a) * f;
}

// ---------------------------------------------------------------- shading (shade.rs)

var<private> to_eye: vec3f;
var<private> light_dir: vec3f;
var<private> half_dir: vec3f;

fn powi(x_in: f32, n_in: u32) -> f32 {
    var x = x_in;
    var n = n_in;
    var r = 1.0;
    while n > 0u {
        if (n & 1u) == 1u { r *= x; }
        x *= x;
        n >>= 1u;
    }
    return r;
}

fn shade(c: vec4f, g: vec3f) -> vec4f {
    return shade_min(c, g, P.extent.w);
}

// Blinn-Phong with gradients shorter than min_gradient left unshaded.
fn shade_min(c: vec4f, g: vec3f, min_gradient: f32) -> vec4f {
    let len_sq = dot(g, g);
    if !(len_sq > min_gradient * min_gradient) {
        return c;
    }
    var n = g * -inverseSqrt(len_sq);
    if dot(n, to_eye) < 0.0 {
        n = -n;
    }
    let n_dot_l = max(dot(n, light_dir), 0.0);
    var spec = 0.0;
    if P.shade.z > 0.0 && n_dot_l > 0.0 {
        let n_dot_h = max(dot(n, half_dir), 0.0);
        if INTEGRAL_SHININESS {
            spec = P.shade.z * powi(n_dot_h, u32(P.shade.w));
        } else {
            spec = P.shade.z * pow(n_dot_h, P.shade.w);
        }
    }
    let k = P.shade.x + P.shade.y * n_dot_l;
    let a = c.w;
    return vec4f(min(c.xyz * k + vec3f(spec * a), vec3f(a)), a);
}

