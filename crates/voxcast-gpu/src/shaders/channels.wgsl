
// ---------------------------------------------------------------- channels (channel/, integrate/channels.rs)
//
// A multi-channel volume: texel component c of the brick is channel c (CHANNELS of them, all
// mapped back to data by the same scale and offset), so one fetch reconstructs every channel.
// tables[CHANNEL_HEADER] is the visible mask; tables[CHANNEL_HEADER + 1 + c] channel c's
// (LUT lo, LUT scale, gradient-opacity scale or −1 without, min gradient); from
// CHANNEL_TABLES, per channel, its step LUT and its gradient-opacity factors (channels.rs).

const CHANNEL_HEADER: u32 = 73984u; // two_d.rs OFFSET (channels.rs HEADER)
const CHANNEL_TABLES: u32 = 73992u; // CHANNEL_HEADER + 8
const CHANNEL_STRIDE: u32 = 4352u; // LUT_ENTRIES + GRADIENT_OPACITY_N / 4
// A channel's one-step opacity is held below 1 by 2⁻²⁴ before its extinction is taken.
const MAX_CHANNEL_OPACITY: f32 = 1.0 - 1.0 / 16777216.0;

fn to_data4(texel: vec4f) -> vec4f {
    return texel * P.inv_two_spacing.w + P.dims.w;
}

fn fetch4(i: vec3i) -> vec4f {
    return to_data4(textureLoad(volume, i - P.tex_origin.xyz, 0));
}

fn hw_sample4(q: vec3f) -> vec4f {
    let u = (q + 0.5 - vec3f(P.tex_origin.xyz)) / P.tex_dims.xyz;
    return to_data4(textureSampleLevel(volume, volume_sampler, u, 0.0));
}

// blend() per component: z first, then y, then x.
fn trilinear4(p: vec3f) -> vec4f {
    let q = clamp_position(p);
    if HW_FILTER {
        return hw_sample4(q);
    }
    let i = cell_of(q);
    let f = q - vec3f(i);
    let c0 = fetch4(i);
    let m0 = c0 + (fetch4(i + vec3i(0, 0, 1)) - c0) * f.z;
    let c1 = fetch4(i + vec3i(1, 0, 0));
    let m1 = c1 + (fetch4(i + vec3i(1, 0, 1)) - c1) * f.z;
    let c2 = fetch4(i + vec3i(0, 1, 0));
    let m2 = c2 + (fetch4(i + vec3i(0, 1, 1)) - c2) * f.z;
    let c3 = fetch4(i + vec3i(1, 1, 0));
    let m3 = c3 + (fetch4(i + vec3i(1, 1, 1)) - c3) * f.z;
    let n0 = m0 + (m2 - m0) * f.y;
    let n1 = m1 + (m3 - m1) * f.y;
    return n0 + (n1 - n0) * f.x;
}

fn tap4(s: Stencil, x: i32, y: i32, z: i32) -> vec4f {
    let n = dims_i();
    return fetch4(vec3i(mirror(s.i.x - 1 + x, n.x), mirror(s.i.y - 1 + y, n.y),
                        mirror(s.i.z - 1 + z, n.z)));
}

fn cubic_taps4(s: Stencil) -> vec4f {
    var sum = vec4f(0.0);
    for (var z = 0; z < 4; z++) {
        var sy = vec4f(0.0);
        for (var y = 0; y < 4; y++) {
            let sx = s.wx[0] * tap4(s, 0, y, z) + s.wx[1] * tap4(s, 1, y, z)
                + s.wx[2] * tap4(s, 2, y, z) + s.wx[3] * tap4(s, 3, y, z);
            sy += s.wy[y] * sx;
        }
        sum += s.wz[z] * sy;
    }
    return sum;
}

// bspline_fetches() for every channel at once.
fn bspline_fetches4(s: Stencil) -> vec4f {
    let g0 = vec3f(s.wx[0] + s.wx[1], s.wy[0] + s.wy[1], s.wz[0] + s.wz[1]);
    let g1 = vec3f(s.wx[2] + s.wx[3], s.wy[2] + s.wy[3], s.wz[2] + s.wz[3]);
    let base = vec3f(s.i);
    let h0 = base - 1.0 + vec3f(s.wx[1], s.wy[1], s.wz[1]) / g0;
    let h1 = base + 1.0 + vec3f(s.wx[3], s.wy[3], s.wz[3]) / g1;
    let v000 = hw_sample4(vec3f(h0.x, h0.y, h0.z));
    let v100 = hw_sample4(vec3f(h1.x, h0.y, h0.z));
    let v010 = hw_sample4(vec3f(h0.x, h1.y, h0.z));
    let v110 = hw_sample4(vec3f(h1.x, h1.y, h0.z));
    let v001 = hw_sample4(vec3f(h0.x, h0.y, h1.z));
    let v101 = hw_sample4(vec3f(h1.x, h0.y, h1.z));
    let v011 = hw_sample4(vec3f(h0.x, h1.y, h1.z));
    let v111 = hw_sample4(vec3f(h1.x, h1.y, h1.z));
    let z0 = g0.y * (g0.x * v000 + g1.x * v100) + g1.y * (g0.x * v010 + g1.x * v110);
    let z1 = g0.y * (g0.x * v001 + g1.x * v101) + g1.y * (g0.x * v011 + g1.x * v111);
    return g0.z * z0 + g1.z * z1;
}

fn cubic4(p: vec3f) -> vec4f {
    let s = stencil(p);
    if FILTER == 2u && HW_FILTER {
        if all(s.i >= vec3i(1)) && all(s.i + 2 <= dims_i() - 1) {
            return bspline_fetches4(s);
        }
    }
    return cubic_taps4(s);
}

// Every channel's value at p (component c: channel c).
fn value4(p: vec3f) -> vec4f {
    if FILTER == 0u {
        return fetch4(nearest_index(p));
    } else if FILTER == 1u {
        return trilinear4(p);
    }
    return cubic4(p);
}

fn channel_lookup(c: u32, v: f32) -> vec4f {
    let h = tables[CHANNEL_HEADER + 1u + c];
    let x = clamp((v - h.x) * h.y, 0.0, f32(LUT_ENTRIES - 1u));
    return tables[CHANNEL_TABLES + c * CHANNEL_STRIDE + u32(select(x, 0.0, x != x) + 0.5)];
}

fn channel_gradient_opacity(c: u32, length: f32, scale: f32) -> f32 {
    let base = CHANNEL_TABLES + c * CHANNEL_STRIDE + LUT_ENTRIES;
    let x = clamp(length * scale, 0.0, f32(GRADIENT_OPACITY_N - 1u));
    let i = min(u32(x), GRADIENT_OPACITY_N - 2u);
    let f = x - f32(i);
    let a = tables[base + i / 4u][i % 4u];
    let b = tables[base + (i + 1u) / 4u][(i + 1u) % 4u];
    return a + (b - a) * f;
}

// ln(1 + x) accurate for small x [Kahan].
fn ln_1p(x: f32) -> f32 {
    let u = 1.0 + x;
    if u == 1.0 {
        return x;
    }
    return log(u) * x / (u - 1.0);
}

// e^x − 1 accurate for small x [Kahan].
fn exp_m1(x: f32) -> f32 {
    let u = exp(x);
    if u == 1.0 {
        return x;
    }
    let v = u - 1.0;
    if v == -1.0 {
        return -1.0;
    }
    return v * x / log(u);
}

// segment() for the channels (Integrator::channel_sample): each visible channel classified
// by its own LUT, step-corrected, gradient-opacity-modulated and shaded with its own
// gradient; one drawn channel is its colour, several mix by extinction.
fn channel_segment(t: f32, len: f32, p: vec3f) -> vec4f {
    let shown = tables[CHANNEL_HEADER];
    let v = value4(p);
    var classified: array<vec4f, 4>;
    var live = false;
    for (var c = 0u; c < CHANNELS; c++) {
        classified[c] = vec4f(0.0);
        if shown[c] == 0.0 {
            continue;
        }
        var k = channel_lookup(c, v[c]);
        if k.w <= 0.0 {
            continue;
        }
        if len != lattice.step {
            let a = 1.0 - pow(1.0 - min(k.w, 1.0), len / lattice.step);
            k *= a / k.w;
        }
        classified[c] = k;
        live = true;
    }
    if !live {
        return vec4f(0.0);
    }
    // Central differences of every channel at once (gradient() per component).
    var gx = vec4f(0.0);
    var gy = vec4f(0.0);
    var gz = vec4f(0.0);
    if SHADING || GRADIENT_OPACITY_ON {
        gx = (value4(p + vec3f(1.0, 0.0, 0.0)) - value4(p - vec3f(1.0, 0.0, 0.0)))
            * P.inv_two_spacing.x;
        gy = (value4(p + vec3f(0.0, 1.0, 0.0)) - value4(p - vec3f(0.0, 1.0, 0.0)))
            * P.inv_two_spacing.y;
        gz = (value4(p + vec3f(0.0, 0.0, 1.0)) - value4(p - vec3f(0.0, 0.0, 1.0)))
            * P.inv_two_spacing.z;
    }
    var drawn = 0u;
    var first = vec4f(0.0);
    var extinction = 0.0;
    var emission = vec3f(0.0);
    for (var c = 0u; c < CHANNELS; c++) {
        var k = classified[c];
        if !(k.w > 0.0) {
            continue;
        }
        let h = tables[CHANNEL_HEADER + 1u + c];
        if SHADING || GRADIENT_OPACITY_ON {
            let g = vec3f(gx[c], gy[c], gz[c]);
            if GRADIENT_OPACITY_ON && h.z >= 0.0 {
                k *= channel_gradient_opacity(c, length(g), h.z);
            }
            if SHADING {
                k = shade_min(k, shading_gradient(t, g), h.w);
            }
        }
        if !(k.w > 0.0) {
            continue;
        }
        drawn += 1u;
        first = k;
        // τ_c / α_c weighs this channel's (premultiplied) colour in the mix.
        let a = min(k.w, MAX_CHANNEL_OPACITY);
        let tau = -ln_1p(-a);
        extinction += tau;
        emission += k.xyz * (tau / a);
    }
    if drawn == 0u {
        return vec4f(0.0);
    }
    if drawn == 1u {
        return first;
    }
    let alpha = -exp_m1(-extinction);
    return vec4f(emission * (alpha / extinction), alpha);
}
