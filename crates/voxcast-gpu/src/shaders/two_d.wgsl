
// ---------------------------------------------------------------- 2D transfer function (transfer/two_d)

const TWO_D_TABLE: u32 = 73984u; // GRADIENT_OPACITY + 1024 / 4 (two_d.rs, OFFSET)

// The table's entry at (value v, world gradient length g): bilinear, clamped to the edges,
// NaN on the low edge (Table2d::lookup).
fn two_d_lookup(v: f32, g: f32) -> vec4f {
    let n = vec2u(P.two_d_shape.xy);
    var x = clamp((v - P.two_d.x) * P.two_d.y, 0.0, f32(n.x - 1u));
    var y = clamp((g * P.two_d_shape.z - P.two_d.z) * P.two_d.w, 0.0, f32(n.y - 1u));
    x = select(x, 0.0, x != x);
    y = select(y, 0.0, y != y);
    let i = min(u32(x), n.x - 2u);
    let j = min(u32(y), n.y - 2u);
    let fx = x - f32(i);
    let fy = y - f32(j);
    let at = TWO_D_TABLE + j * n.x + i;
    let below = tables[at] + (tables[at + 1u] - tables[at]) * fx;
    let above = tables[at + n.x] + (tables[at + n.x + 1u] - tables[at + n.x]) * fx;
    return below + (above - below) * fy;
}

// segment() under the 2D table: every sample pays for its gradient (integrate/two_d.rs).
fn segment_two_d(t: f32, len: f32, p: vec3f) -> vec4f {
    let g = gradient(p);
    var c = two_d_lookup(value(p), length(g));
    if len != lattice.step && c.w > 0.0 {
        let a = 1.0 - pow(1.0 - min(c.w, 1.0), len / lattice.step);
        c *= a / c.w;
    }
    if SHADING && c.w > 0.0 {
        c = shade(c, shading_gradient(t, g));
    }
    return c;
}
