// voxcast's ray caster as one WGSL compute shader: the GPU twin of the engine's integrators
// (crates/voxcast/src/integrate). Every constant in UPPER CASE is prepended by shader.rs for
// the scene at hand, so each pipeline carries only the code its scene uses.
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
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var volume: texture_3d<f32>;
@group(0) @binding(2) var volume_sampler: sampler;
// tables: [0, 4096) the step-corrected LUT, [4096, 8192) the display LUT, then the
// pre-integration table (256² entries), then the gradient-opacity factors packed 4 a texel.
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
    let len_sq = dot(g, g);
    let min_gradient = P.extent.w;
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

// ---------------------------------------------------------------- the ray (camera.rs, render.rs)

struct Ray {
    origin: vec3f,    // index space, t = 0 at the volume's entry
    direction: vec3f, // index units per world unit
    view: vec3f,      // unit, world (grid axes)
    length: f32,      // world distance from entry to exit
    hit: bool,
}

fn safe_inverse(d: vec3f) -> vec3f {
    return select(1.0 / d, vec3f(BIG), d == vec3f(0.0));
}

fn camera_ray(pixel: vec2u) -> Ray {
    let x = f32(pixel.x) + 0.5;
    let y = f32(pixel.y) + 0.5;
    let u = (2.0 * x / f32(P.image.x) - 1.0) * P.forward.w * P.eye.w;
    let v = (1.0 - 2.0 * y / f32(P.image.y)) * P.eye.w;
    var origin = P.eye.xyz;
    var direction = P.forward.xyz;
    if ORTHOGRAPHIC {
        origin += P.right.xyz * u + P.up.xyz * v;
    } else {
        direction = normalize(P.forward.xyz + P.right.xyz * u + P.up.xyz * v);
    }
    let inv = safe_inverse(direction);
    let ta = (vec3f(0.0) - origin) * inv;
    let tb = (P.extent.xyz - origin) * inv;
    let lo = min(ta, tb);
    let hi = max(ta, tb);
    let t0 = max(max(max(lo.x, lo.y), lo.z), 0.0);
    let t1 = min(min(hi.x, hi.y), hi.z);
    var r: Ray;
    r.hit = t1 > t0;
    let entry = origin + direction * t0;
    r.origin = entry * P.inv_spacing.xyz;
    r.direction = direction * P.inv_spacing.xyz;
    r.view = direction;
    r.length = t1 - t0;
    return r;
}

fn at(r: Ray, t: f32) -> vec3f {
    return r.origin + r.direction * t;
}

// ---------------------------------------------------------------- the lattice (integrate/mod.rs)

struct Lattice {
    step: f32,
    offset: f32,
    full: u32,
    last: f32,
}

fn lattice_new(length: f32, step: f32, offset: f32) -> Lattice {
    let n = floor(length / step);
    var last = max(length - n * step, 0.0);
    if !(last > step * 1e-3) {
        last = 0.0;
    }
    return Lattice(step, offset, u32(n), last);
}

fn lattice_count(l: Lattice) -> u32 {
    return l.full + select(0u, 1u, l.last > 0.0);
}

// (distance, length) of segment k's sample.
fn lattice_sample(l: Lattice, k: u32) -> vec2f {
    if k < l.full {
        return vec2f((f32(k) + l.offset) * l.step, l.step);
    }
    return vec2f(f32(l.full) * l.step + l.offset * l.last, l.last);
}

// The segments whose samples fall inside [t0, t1]: (first, end).
fn lattice_segments(l: Lattice, t0: f32, t1: f32) -> vec2u {
    let count = f32(lattice_count(l));
    let first = u32(min(max(ceil(t0 / l.step - l.offset), 0.0), count));
    var end = u32(min(max(floor(t1 / l.step - l.offset) + 1.0, 0.0), f32(l.full)));
    if l.last > 0.0 && end == l.full {
        let t = lattice_sample(l, l.full).x;
        if t >= t0 && t <= t1 {
            end = l.full + 1u;
        }
    }
    return vec2u(first, max(end, first));
}

// ---------------------------------------------------------------- per-pixel state

var<private> ray: Ray;
var<private> lattice: Lattice;
var<private> pixel_index: u32;
var<private> random_seed: u32;
var<private> colour: vec4f;       // composite / isosurface: premultiplied RGBA so far
var<private> aux: vec4f;          // composite: (T, roulette draws, cache t, cache v); iso: (-, -, prev t, prev v); projections: (max, min, sum, length)
var<private> finished: bool;
var<private> samples: u32;
// This pass's stretch of the ray: samples at t in [span_t0, span_t1) (the last brick along
// the ray keeps its end) belong to it.
var<private> span_t0: f32;
var<private> span_t1: f32;
var<private> span_is_end: bool;

// The samples of [t0, t1] that belong to this pass.
fn owned_segments(t0: f32, t1: f32) -> vec2u {
    var r = lattice_segments(lattice, max(t0, span_t0), min(t1, span_t1));
    if BRICKED && !span_is_end && r.y > r.x {
        if lattice_sample(lattice, r.y - 1u).x >= span_t1 {
            r.y -= 1u;
        }
    }
    return r;
}

fn hash(x_in: u32) -> u32 {
    // PCG output permutation [O'Neill]: a good 32-bit mix.
    let state = x_in * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn uniform_draw(draw: u32) -> f32 {
    return f32(hash(random_seed ^ hash(draw)) >> 8u) / 16777216.0;
}

// ---------------------------------------------------------------- compositing (composite.rs)

// The classified, shaded, step-corrected colour of the segment sampled at (t, len), p.
fn segment(t: f32, len: f32, p: vec3f) -> vec4f {
    var c: vec4f;
    if CLASSIFICATION == 0u {
        c = lookup(value(p));
    } else if CLASSIFICATION == 1u {
        c = classified(p);
    } else {
        let ta = t - 0.5 * len;
        let tb = t + 0.5 * len;
        var front: f32;
        if aux.z == ta {
            front = aux.w;
        } else {
            front = value(at(ray, ta));
        }
        let back = value(at(ray, tb));
        aux.z = tb;
        aux.w = back;
        c = preintegrated(front, back);
    }
    if len != lattice.step && c.w > 0.0 {
        let a = 1.0 - pow(1.0 - min(c.w, 1.0), len / lattice.step);
        c *= a / c.w;
    }
    if (SHADING || GRADIENT_OPACITY_ON) && c.w > 0.0 {
        let g = gradient(p);
        if GRADIENT_OPACITY_ON {
            c *= gradient_opacity(length(g));
        }
        if SHADING {
            c = shade(c, g);
        }
    }
    return c;
}

// Front to back over the samples of [t0, t1] this pass owns; true once the ray is done.
fn composite_interval(t0: f32, t1: f32) -> bool {
    let range = owned_segments(t0, t1);
    let step = lattice.step;
    let base = at(ray, lattice.offset * step);
    let delta = ray.direction * step;
    let floor_t = P.up.w;
    let full_end = min(range.y, lattice.full);
    var transmittance = aux.x;
    for (var k = range.x; k < full_end; k++) {
        let kf = f32(k);
        let c = segment((kf + lattice.offset) * step, step, base + delta * kf);
        samples += 1u;
        colour += c * transmittance;
        transmittance *= 1.0 - c.w;
        if transmittance <= floor_t {
            aux.x = transmittance;
            return true;
        }
        if ROULETTE {
            if transmittance < P.roulette.x {
                // [DH92]: survive with probability p and carry 1/p of the light from here on.
                aux.y += 1.0;
                if uniform_draw(u32(aux.y)) >= P.roulette.y {
                    aux.x = -1.0;
                    return true;
                }
                transmittance /= P.roulette.y;
            }
        }
    }
    if range.y > full_end {
        let s = lattice_sample(lattice, lattice.full);
        let c = segment(s.x, s.y, at(ray, s.x));
        samples += 1u;
        colour += c * transmittance;
        transmittance *= 1.0 - c.w;
    }
    aux.x = transmittance;
    return transmittance <= floor_t;
}

// Back to front (eq. 5) over this pass's samples, last first.
fn composite_backward() {
    let range = owned_segments(0.0, ray.length);
    let step = lattice.step;
    let base = at(ray, lattice.offset * step);
    let delta = ray.direction * step;
    for (var k = range.y; k > range.x; k--) {
        let s = lattice_sample(lattice, k - 1u);
        var p: vec3f;
        if k - 1u < lattice.full {
            p = base + delta * f32(k - 1u);
        } else {
            p = at(ray, s.x);
        }
        let c = segment(s.x, s.y, p);
        samples += 1u;
        colour = colour * (1.0 - c.w) + c;
    }
}

// ---------------------------------------------------------------- projections (projection.rs)

fn project_interval(t0: f32, t1: f32) {
    let range = owned_segments(t0, t1);
    for (var k = range.x; k < range.y; k++) {
        let s = lattice_sample(lattice, k);
        let v = value(at(ray, s.x));
        samples += 1u;
        if v != v {
            continue;
        }
        aux.x = max(aux.x, v);
        aux.y = min(aux.y, v);
        aux.z += v * s.y;
        aux.w += s.y;
    }
}

// ---------------------------------------------------------------- isosurface (isosurface.rs)

fn refine(a_in: vec2f, b_in: vec2f) -> f32 {
    let iso = P.inv_spacing.w;
    var a = a_in;
    var b = b_in;
    var steps = SECANT_STEPS;
    if REFINE_BISECTION {
        steps = BISECTION_STEPS;
    }
    for (var n = 0u; n < steps; n++) {
        var tm: f32;
        if REFINE_BISECTION {
            tm = 0.5 * (a.x + b.x);
        } else {
            let d = b.y - a.y;
            if d == 0.0 {
                tm = 0.5 * (a.x + b.x);
            } else {
                tm = clamp(a.x + (iso - a.y) / d * (b.x - a.x), min(a.x, b.x), max(a.x, b.x));
            }
        }
        let vm = value(at(ray, tm));
        if vm == iso {
            return tm;
        }
        if (a.y - iso) * (vm - iso) < 0.0 {
            b = vec2f(tm, vm);
        } else {
            a = vec2f(tm, vm);
        }
    }
    let d = b.y - a.y;
    if d == 0.0 {
        return 0.5 * (a.x + b.x);
    }
    return a.x + (iso - a.y) / d * (b.x - a.x);
}

// Each crossing of the iso value in this pass's samples, shaded and composited; true when
// the ray is done.
fn iso_interval(t0: f32, t1: f32) -> bool {
    let iso = P.inv_spacing.w;
    let base = display_lookup(iso);
    let range = owned_segments(t0, t1);
    for (var k = range.x; k < range.y; k++) {
        let s = lattice_sample(lattice, k);
        let v = value(at(ray, s.x));
        samples += 1u;
        let da = aux.w - iso;
        let db = v - iso;
        if da == 0.0 {
            // Landed exactly on the surface at the previous sample: counted there.
        } else if db == 0.0 || (da < 0.0) != (db < 0.0) {
            var th = s.x;
            if db != 0.0 {
                th = refine(aux.zw, vec2f(s.x, v));
            }
            var c = base;
            if SHADING {
                c = shade(base, gradient(at(ray, th)));
            }
            colour += c * (1.0 - colour.w);
            if colour.w >= 1.0 - P.up.w {
                aux = vec4f(aux.xy, s.x, v);
                return true;
            }
        }
        aux = vec4f(aux.xy, s.x, v);
    }
    return false;
}

// ---------------------------------------------------------------- skipping (accel/dda.rs)

fn occupied(c: vec3i) -> u32 {
    return occupancy[u32(c.x) + P.blocks.x * (u32(c.y) + P.blocks.y * u32(c.z))];
}

// Hands one stretch of samples to the mode's integrator; true when the ray is done.
fn visit(t0: f32, t1: f32) -> bool {
    if MODE == 4u {
        return iso_interval(t0, t1);
    }
    return composite_interval(t0, t1);
}

var<private> pending: vec2f;
var<private> has_pending: bool;

// Widens a run of occupied blocks by the margin, merges it with the pending stretch or
// visits the pending one; true when the ray is done.
fn emit(t0: f32, t1: f32, lo: f32, hi: f32) -> bool {
    let margin = P.roulette.w;
    let iv = vec2f(max(t0 - margin, lo), min(t1 + margin, hi));
    if has_pending && iv.x <= pending.y {
        pending.y = max(pending.y, iv.y);
        return false;
    }
    var done = false;
    if has_pending {
        done = visit(pending.x, pending.y);
    }
    pending = iv;
    has_pending = true;
    return done;
}

struct Walker {
    cell: vec3i,
    step: vec3i,
    t_max: vec3f,
    t_delta: vec3f,
}

fn walker_at(t: f32) -> Walker {
    let p = at(ray, t);
    var w: Walker;
    let blocks = vec3i(P.blocks.xyz);
    w.cell = clamp(vec3i(floor(p / BLOCK)), vec3i(0), blocks - 1);
    for (var a = 0; a < 3; a++) {
        let d = ray.direction[a];
        w.step[a] = 0;
        w.t_delta[a] = BIG;
        w.t_max[a] = BIG;
        if d > 0.0 {
            w.step[a] = 1;
            w.t_delta[a] = BLOCK / d;
            w.t_max[a] = t + (f32(w.cell[a] + 1) * BLOCK - p[a]) / d;
        } else if d < 0.0 {
            w.step[a] = -1;
            w.t_delta[a] = -BLOCK / d;
            w.t_max[a] = t + (f32(w.cell[a]) * BLOCK - p[a]) / d;
        }
    }
    return w;
}

fn cube_exit(w: Walker, t: f32, radius: i32) -> f32 {
    let p = at(ray, t);
    var exit = BIG;
    for (var a = 0; a < 3; a++) {
        let d = ray.direction[a];
        if d > 0.0 {
            exit = min(exit, t + (f32(w.cell[a] + radius + 1) * BLOCK - p[a]) / d);
        } else if d < 0.0 {
            exit = min(exit, t + (f32(w.cell[a] - radius) * BLOCK - p[a]) / d);
        }
    }
    return exit;
}

// The DDA over the macrocells between lo and hi (world t), visiting occupied stretches.
fn walk(lo: f32, hi: f32) {
    has_pending = false;
    var t = lo;
    var w = walker_at(t);
    var run_start = -1.0;
    var in_run = false;
    let blocks = vec3i(P.blocks.xyz);
    loop {
        let o = occupied(w.cell);
        let is_occupied = (o & 0xffu) != 0u;
        if is_occupied && !in_run {
            run_start = t;
            in_run = true;
        } else if !is_occupied && in_run {
            if emit(run_start, t, lo, hi) { return; }
            in_run = false;
        }
        if !is_occupied {
            let distance = i32(o >> 8u);
            if distance >= 2 {
                let exit = cube_exit(w, t, distance - 1);
                if exit >= hi {
                    break;
                }
                if exit > t {
                    t = exit;
                    w = walker_at(t);
                    continue;
                }
            }
        }
        var axis = 2;
        if w.t_max.x <= w.t_max.y && w.t_max.x <= w.t_max.z {
            axis = 0;
        } else if w.t_max.y <= w.t_max.z {
            axis = 1;
        }
        let t_exit = min(w.t_max[axis], hi);
        if t_exit >= hi {
            break;
        }
        w.cell[axis] += w.step[axis];
        if w.cell[axis] < 0 || w.cell[axis] >= blocks[axis] {
            break;
        }
        t = t_exit;
        w.t_max[axis] += w.t_delta[axis];
    }
    if in_run {
        if emit(run_start, hi, lo, hi) { return; }
    }
    if has_pending {
        _ = visit(pending.x, pending.y);
    }
}

// ---------------------------------------------------------------- the pass

// The ray's stretch inside this pass's brick (index box), as world t within [0, length].
fn brick_span() -> vec2f {
    if !BRICKED {
        return vec2f(0.0, ray.length);
    }
    let inv = safe_inverse(ray.direction);
    let ta = (P.brick_lo.xyz - ray.origin) * inv;
    let tb = (P.brick_hi.xyz - ray.origin) * inv;
    let lo = min(ta, tb);
    let hi = max(ta, tb);
    return vec2f(max(max(max(lo.x, lo.y), lo.z), 0.0), min(min(min(hi.x, hi.y), hi.z), ray.length));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) groups: vec3u) {
    if gid.x >= P.image.x || gid.y >= P.image.y {
        return;
    }
    pixel_index = gid.y * P.image.x + gid.x;
    let first_pass = P.image.z == 0u;
    let last_pass = P.image.w != 0u;
    ray = camera_ray(gid.xy);
    to_eye = -ray.view;
    light_dir = to_eye;
    if DIRECTIONAL {
        light_dir = P.light.xyz;
    }
    let h = light_dir + to_eye;
    half_dir = select(vec3f(0.0), normalize(h), dot(h, h) > 0.0);
    if first_pass {
        colour = vec4f(0.0);
        if MODE == 0u {
            aux = vec4f(1.0, 0.0, -BIG, 0.0);
        } else if MODE == 4u {
            aux = vec4f(0.0, 0.0, 0.0, 0.0);
        } else {
            aux = vec4f(-BIG, BIG, 0.0, 0.0);
        }
    } else {
        colour = colour_state[pixel_index];
        aux = aux_state[pixel_index];
    }
    samples = 0u;
    var offset = 0.5;
    if JITTER {
        offset = offsets[pixel_index];
    }
    lattice = lattice_new(ray.length, P.right.w, offset);
    random_seed = hash(P.blocks.w ^ hash(pixel_index));
    let span = brick_span();
    span_t0 = span.x;
    span_t1 = span.y;
    span_is_end = span.y >= ray.length;
    let composite_done = MODE == 0u && !BACK_TO_FRONT && (aux.x <= P.up.w);
    let iso_done = MODE == 4u && colour.w >= 1.0 - P.up.w;
    if ray.hit && span.y >= span.x && !composite_done && !iso_done {
        if MODE == 4u && span.x == 0.0 {
            // The entry point itself brackets the first sample.
            aux = vec4f(aux.xy, 0.0, value(at(ray, 0.0)));
        }
        if MODE == 1u || MODE == 2u || MODE == 3u {
            project_interval(0.0, ray.length);
        } else if MODE == 0u && BACK_TO_FRONT {
            composite_backward();
        } else if SKIPPING {
            let margin = P.roulette.w;
            walk(max(span.x - margin, 0.0), min(span.y + margin, ray.length));
        } else {
            _ = visit(0.0, ray.length);
        }
    }
    if last_pass && (MODE == 1u || MODE == 2u || MODE == 3u) {
        if aux.w == 0.0 {
            colour = vec4f(0.0);
        } else if MODE == 1u {
            colour = display_lookup(aux.x);
        } else if MODE == 2u {
            colour = display_lookup(aux.y);
        } else {
            colour = display_lookup(aux.z / aux.w);
        }
    }
    colour_state[pixel_index] = colour;
    aux_state[pixel_index] = aux;
    if samples > 0u {
        atomicAdd(&sample_counts[wid.y * groups.x + wid.x], samples);
    }
}
