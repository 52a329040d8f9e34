// The ray-casting half of voxcast's GPU shader: camera rays, the sample lattice, the
// integrators (composite, projections, isosurface), skipping and the entry point. shader.rs
// appends it to field.wgsl (bindings, reconstruction, classification, shading).

// ---------------------------------------------------------------- the ray (camera.rs, render.rs)

struct Ray {
    origin: vec3f,    // index space, t = 0 at the volume's entry
    direction: vec3f, // index units per world unit
    view: vec3f,      // unit, world (grid axes)
    length: f32,      // world distance from entry to exit
    hit: bool,
    clip: vec2f,      // the stretch the clip keeps, within [0, length] (clip.rs)
    cut: vec4f,       // cut-face shading: outward normal, and t up to which it shades (-BIG: none)
}

// The clip's stretch of the ray from `entry` (relative to the low corner) along unit
// `direction` over [0, length], and the cut face it entered through (clip.rs, Clip::span).
fn clip_ray(r: ptr<function, Ray>, entry: vec3f, direction: vec3f) {
    var t0 = 0.0;
    var t1 = (*r).length;
    var entered = -1;
    let count = u32(P.clip.x);
    for (var i = 0u; i < count; i++) {
        let h = P.clip_planes[i];
        let along = dot(h.xyz, direction);
        let dist = dot(h.xyz, entry) + h.w;
        if along == 0.0 {
            if dist < 0.0 {
                t1 = -1.0;
            }
            continue;
        }
        let t = -dist / along;
        if along > 0.0 {
            if t > t0 {
                t0 = t;
                entered = i32(i);
            }
        } else if t < t1 {
            t1 = t;
        }
    }
    (*r).clip = vec2f(t0, t1);
    (*r).hit = (*r).hit && t1 > t0;
    (*r).cut = vec4f(0.0, 0.0, 0.0, -BIG);
    if P.clip.y > 0.0 && entered >= 0 {
        let n = P.clip_planes[u32(entered)].xyz;
        (*r).cut = vec4f(-n, t0 + P.clip.y / dot(n, direction));
    }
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
    r.clip = vec2f(0.0, r.length);
    r.cut = vec4f(0.0, 0.0, 0.0, -BIG);
    if P.clip.x > 0.0 && r.hit {
        clip_ray(&r, entry, direction);
    }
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

// The gradient that shades a sample at t: within the reach of the cut face the ray entered
// through, that face's normal (clip.rs, shading_gradient); else the field's own.
fn shading_gradient(t: f32, g: vec3f) -> vec3f {
    if t < ray.cut.w {
        return -ray.cut.xyz * 1e18;
    }
    return g;
}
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
    if CHANNELS != 0u {
        return channel_segment(t, len, p);
    }
    if LABELS != 0u {
        return label_segment(t, len, p);
    }
    if TWO_D_ON {
        return segment_two_d(t, len, p);
    }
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
            c = shade(c, shading_gradient(t, g));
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
    // The shortened last segment, when the span reaches it (a span starting past it has an
    // empty range that still ends beyond the full segments).
    if range.x <= lattice.full && range.y > lattice.full {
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

// MIP / MinIP skipping (projection.rs, accel/extremes.rs): occupancy holds each walked
// block's threshold (f32 bits; P.blocks its grid, P.roulette.y its edge in cells) and
// P.roulette.x the extreme at which the ray stops. Larger keys first: MinIP's negated.
fn extreme_key(c: vec3i) -> f32 {
    let v = bitcast<f32>(occupancy[u32(c.x) + P.blocks.x * (u32(c.y) + P.blocks.y * u32(c.z))]);
    return select(-v, v, MODE == 1u);
}

fn ray_extreme() -> f32 {
    return select(-aux.y, aux.x, MODE == 1u);
}

// A block's stretch widened by a quarter step either way (rounding at its faces).
fn project_block(t0: f32, t1: f32) {
    let m = 0.25 * P.right.w;
    project_interval(max(t0 - m, 0.0), min(t1 + m, ray.length));
}

fn extreme_walker_at(t: f32) -> Walker {
    let edge = P.roulette.y;
    let p = at(ray, t);
    var w: Walker;
    w.cell = clamp(vec3i(floor(p / edge)), vec3i(0), vec3i(P.blocks.xyz) - 1);
    for (var a = 0; a < 3; a++) {
        let d = ray.direction[a];
        w.step[a] = 0;
        w.t_delta[a] = BIG;
        w.t_max[a] = BIG;
        if d > 0.0 {
            w.step[a] = 1;
            w.t_delta[a] = edge / d;
            w.t_max[a] = t + (f32(w.cell[a] + 1) * edge - p[a]) / d;
        } else if d < 0.0 {
            w.step[a] = -1;
            w.t_delta[a] = -edge / d;
            w.t_max[a] = t + (f32(w.cell[a]) * edge - p[a]) / d;
        }
    }
    return w;
}

// The walk's next block: (its exit, axis, whether it is the last one within hi).
fn extreme_next(w: Walker, hi: f32) -> vec3f {
    var axis = 2;
    if w.t_max.x <= w.t_max.y && w.t_max.x <= w.t_max.z {
        axis = 0;
    } else if w.t_max.y <= w.t_max.z {
        axis = 1;
    }
    let next = w.cell[axis] + w.step[axis];
    let last = w.t_max[axis] >= hi || next < 0 || next >= i32(P.blocks[axis]);
    return vec3f(select(w.t_max[axis], hi, last), f32(axis), select(0.0, 1.0, last));
}

// The blocks between lo and hi: the most promising one first, then the others in order,
// passing over those at their threshold; done once the extreme reaches the stop value.
fn project_skipping(lo: f32, hi: f32) {
    var w = extreme_walker_at(lo);
    var t = lo;
    var best = vec3f(-BIG, 0.0, 0.0); // key, t0, t1
    loop {
        let n = extreme_next(w, hi);
        let key = extreme_key(w.cell);
        if key > best.x {
            best = vec3f(key, t, n.x);
        }
        if n.z != 0.0 { break; }
        let axis = i32(n.y);
        w.cell[axis] += w.step[axis];
        t = n.x;
        w.t_max[axis] += w.t_delta[axis];
    }
    project_block(best.y, best.z);
    let stop = select(-P.roulette.x, P.roulette.x, MODE == 1u);
    w = extreme_walker_at(lo);
    t = lo;
    loop {
        let n = extreme_next(w, hi);
        let seen = aux.w > 0.0;
        if t != best.y && !(seen && ray_extreme() >= extreme_key(w.cell)) {
            project_block(t, n.x);
        }
        if (aux.w > 0.0 && ray_extreme() >= stop) || n.z != 0.0 { break; }
        let axis = i32(n.y);
        w.cell[axis] += w.step[axis];
        t = n.x;
        w.t_max[axis] += w.t_delta[axis];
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
    // The clip only narrows the pass's stretch (clip.rs): the lattice stays.
    let brick = brick_span();
    let span = vec2f(max(brick.x, ray.clip.x), min(brick.y, ray.clip.y));
    span_t0 = span.x;
    span_t1 = span.y;
    span_is_end = brick.y >= ray.length || ray.clip.y <= brick.y;
    let composite_done = MODE == 0u && !BACK_TO_FRONT && (aux.x <= P.up.w);
    let iso_done = MODE == 4u && colour.w >= 1.0 - P.up.w;
    if MODE == 4u && ray.hit && brick.x == 0.0 && brick.y >= brick.x {
        // The entry point itself brackets the first sample, even where the clip keeps
        // nothing of the entry brick (the stretch below is then empty).
        aux = vec4f(aux.xy, 0.0, value(at(ray, 0.0)));
    }
    if ray.hit && span.y >= span.x && !composite_done && !iso_done {
        if (MODE == 1u || MODE == 2u) && SKIPPING {
            project_skipping(max(span.x, 0.0), min(span.y, ray.length));
        } else if MODE == 1u || MODE == 2u || MODE == 3u {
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
