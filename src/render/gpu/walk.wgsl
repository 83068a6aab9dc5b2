// The GPU ray caster: one invocation per pixel. It does what the CPU's tile driver does for
// one pixel centre: the camera ray, the clipping's kept range, the boundary entry from the
// BVH over boundary faces, the walk tet to tet through face adjacency, and the mode's
// integrator on each linear segment. Every decision is the sign of an edge orientation
// computed from vertices projected onto the plane perpendicular to the ray, in f32, with
// the same arithmetic from every tet: `orient` evaluates an edge always from its lower
// vertex id to its higher one and negates for the other direction, so two tets sharing a
// face agree on every edge exactly, and an exact zero is decided by the same symbolic
// perturbation as the CPU's (the origin moved to (eps, eps^2)). See src/gpu/mod.rs.

struct Params {
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    // x: tan(fov/2) (perspective) or half the image height (orthographic); y: aspect
    // width/height; z: the rounding slack of re-entries; w: unused.
    cam: vec4<f32>,
    // width, height, orthographic (0/1), mode (0 DVR, 1 MIP, 2 average, 3 X-ray,
    // 4 isosurfaces with or without the volume between them)
    size: vec4<u32>,
    // tets, transfer-function pieces, cell scalars (0/1), clip planes
    counts: vec4<u32>,
    // re-entries may lie behind the last exit (0/1), crop box (0/1), BVH nodes, first row
    flags: vec4<u32>,
    // x: early termination opacity
    et: vec4<f32>,
    // x: steps per ray (the tet count + 8); y: the tet strictly containing the perspective
    // eye (the CPU located it), or BOUNDARY
    limits: vec4<u32>,
    // The mesh's box (with a margin): a ray starting inside it walks from its first entry
    // behind the origin, so that the pass straddling the origin is found.
    box_lo: vec4<f32>,
    box_hi: vec4<f32>,
    plane_o: array<vec4<f32>, 6>,
    plane_n: array<vec4<f32>, 6>,
    crop_lo: vec4<f32>,
    crop_hi: vec4<f32>,
    // Isosurfaces (mode 4): x the value, y the opacity.
    iso: array<vec4<f32>, 16>,
    // x: isosurfaces, y: the volume is integrated between them (0/1), z: the first hit this
    // pass records (a multiple of HITS), w: unused.
    iso_info: vec4<u32>,
}

// One linear piece of the transfer function between knots.
struct Lin {
    a: vec4<f32>, // lo, hi, origin, k0
    b: vec4<f32>, // c0.rgb, dk
    c: vec4<f32>, // dc.rgb, unused
}

struct Tf {
    lins: array<Lin, 1024>,
}

struct Node {
    lo: vec3<f32>,
    index: u32,
    hi: vec3<f32>,
    count: u32,
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<uniform> TF: Tf;
@group(0) @binding(2) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> tets: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> nbrs: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read> scalars: array<f32>;
@group(0) @binding(6) var<storage, read> nodes: array<Node>;
@group(0) @binding(7) var<storage, read> faces: array<u32>;
// Modes 0 to 3: one premultiplied RGBA per pixel. Mode 4: per pixel 2 HITS + 1 slots: the
// volume's (premultiplied colour, transmittance) from the last hit (or the ray's start) to
// each recorded hit and after the last (slots 0..=HITS), then the hits (t, tet, isosurface)
// as bits (slots HITS + 1 ..).
@group(0) @binding(8) var<storage, read_write> out_rgba: array<vec4<f32>>;
// x: the mode's value (f32 bits; mode 4: the hits recorded), y: crossings, z: bit 0 a
// segment reached the integrator, bit 1 lost, bit 2 the walk met the mesh within
// [0, t_max], bit 3 more hits than a pass records (mode 4), bits 8.. passes; w: decisions made by the perturbation or by the repair of f32 signs.
@group(0) @binding(9) var<storage, read_write> out_aux: array<vec4<u32>>;

const BOUNDARY: u32 = 0xffffffffu;
// Isosurface hits recorded per pixel and pass (mode 4).
const HITS: u32 = 4u;
const BIG: f32 = 3.0e38;

struct Frame {
    o: vec3<f32>,
    d: vec3<f32>,
    u: vec3<f32>,
    v: vec3<f32>,
}

fn make_frame(o: vec3<f32>, d: vec3<f32>) -> Frame {
    // Duff et al. 2017, "Building an orthonormal basis, revisited"; v = d x u.
    let sg = select(-1.0, 1.0, d.z >= 0.0);
    let a = -1.0 / (sg + d.z);
    let b = d.x * d.y * a;
    let u = vec3<f32>(1.0 + sg * d.x * d.x * a, sg * b, -sg * d.x);
    let v = cross(d, u);
    return Frame(o, d, u, v);
}

fn project(f: Frame, id: u32) -> vec3<f32> {
    let q = points[id].xyz - f.o;
    return vec3<f32>(dot(q, f.u), dot(q, f.v), dot(q, f.d));
}

struct Edge {
    value: f32,
    sign: i32,
    perturbed: u32,
}

// Orientation of the directed edge a -> b about the projected ray (the origin), evaluated
// from the lower id to the higher and negated otherwise: antisymmetric bit for bit whatever
// the compiler fuses. An exact zero: the sign of lo.y - hi.y, then of hi.x - lo.x (the
// origin perturbed to (eps, eps^2)); 0 only for coincident projections.
fn orient(ia: u32, a: vec2<f32>, ib: u32, b: vec2<f32>) -> Edge {
    var lo = a;
    var hi = b;
    var flip = 1;
    if ib < ia {
        lo = b;
        hi = a;
        flip = -1;
    }
    let v = lo.x * hi.y - lo.y * hi.x;
    var s = 0;
    var pert = 0u;
    if v > 0.0 {
        s = 1;
    } else if v < 0.0 {
        s = -1;
    } else {
        pert = 1u;
        if lo.y != hi.y {
            s = select(-1, 1, lo.y > hi.y);
        } else if hi.x != lo.x {
            s = select(-1, 1, hi.x > lo.x);
        }
    }
    return Edge(v * f32(flip), s * flip, pert);
}

const FACE_VERTS: array<vec3<u32>, 4> = array<vec3<u32>, 4>(
    vec3<u32>(1u, 2u, 3u),
    vec3<u32>(0u, 3u, 2u),
    vec3<u32>(0u, 1u, 3u),
    vec3<u32>(0u, 2u, 1u),
);

struct Hit {
    ok: bool,
    t: f32,
    face: u32,
    entering: bool,
    bary: vec3<f32>,
    ids: vec3<u32>,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    raw: vec3<f32>,
    sign: i32,
    perturbed: u32,
}

fn no_hit() -> Hit {
    var h: Hit;
    h.ok = false;
    return h;
}

// A face's vertices, their projections and its three edge orientations.
struct FaceEdges {
    ids: vec3<u32>,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    ab: Edge,
    bc: Edge,
    ca: Edge,
}

fn face_edges(f: Frame, fr: u32) -> FaceEdges {
    let tet = tets[fr >> 2u];
    let l = FACE_VERTS[fr & 3u];
    let ids = vec3<u32>(tet[l.x], tet[l.y], tet[l.z]);
    let p0 = project(f, ids.x);
    let p1 = project(f, ids.y);
    let p2 = project(f, ids.z);
    return FaceEdges(
        ids,
        p0,
        p1,
        p2,
        orient(ids.x, p0.xy, ids.y, p1.xy),
        orient(ids.y, p1.xy, ids.z, p2.xy),
        orient(ids.z, p2.xy, ids.x, p0.xy),
    );
}

// Whether the ray crosses the face: its three edges have one non-zero sign.
fn crosses(e: FaceEdges) -> bool {
    return e.ab.sign != 0 && e.ab.sign == e.bc.sign && e.bc.sign == e.ca.sign;
}

// The barycentric weights of the ray in a crossed face (non-negative, summing to 1).
fn face_bary(e: FaceEdges) -> vec3<f32> {
    let sg = f32(e.ab.sign);
    let w = vec3<f32>(max(sg * e.bc.value, 0.0), max(sg * e.ca.value, 0.0), max(sg * e.ab.value, 0.0));
    let sum = w.x + w.y + w.z;
    if sum > 0.0 && sum < BIG {
        return w / sum;
    }
    return vec3<f32>(1.0 / 3.0);
}

// The crossing distance of the ray with a crossed face.
fn face_t(e: FaceEdges, bary: vec3<f32>) -> f32 {
    return bary.x * e.p0.z + bary.y * e.p1.z + bary.z * e.p2.z;
}

// The crossing of the ray with face `fr` (tet << 2 | face), as the CPU's face_crossing.
fn face_crossing(f: Frame, fr: u32) -> Hit {
    let e = face_edges(f, fr);
    if !crosses(e) {
        return no_hit();
    }
    let bary = face_bary(e);
    var h: Hit;
    h.ok = true;
    h.t = face_t(e, bary);
    h.face = fr;
    h.entering = e.ab.sign < 0;
    h.bary = bary;
    h.ids = e.ids;
    h.p0 = e.p0;
    h.p1 = e.p1;
    h.p2 = e.p2;
    h.raw = vec3<f32>(e.ab.value, e.bc.value, e.ca.value);
    h.sign = e.ab.sign;
    h.perturbed = e.ab.perturbed + e.bc.perturbed + e.ca.perturbed;
    return h;
}

// Entry distance of the line into node n's box within [tmin, tmax], or -1 (no meeting)
// encoded as ok = false.
struct Slab {
    ok: bool,
    t: f32,
}

fn slab(n: u32, f: Frame, inv: vec3<f32>, tmin: f32, tmax: f32) -> Slab {
    let t0 = (nodes[n].lo - f.o) * inv;
    let t1 = (nodes[n].hi - f.o) * inv;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let a = max(max(lo.x, lo.y), max(lo.z, tmin));
    let b = min(min(hi.x, hi.y), min(hi.z, tmax));
    return Slab(a <= b, a);
}

// The first boundary face through which the ray enters at t in [t_lo, t_hi], after the
// previous entry (after_t, after_face) in (t, face) order when has_after; closest-first
// traversal pruned by the best distance found.
// The distance where the ray enters the mesh through boundary face `fr` (the decisions of
// face_crossing, without the rest of its hit); x: the distance, y: 1 when it enters.
fn entry_t(f: Frame, fr: u32) -> vec2<f32> {
    let e = face_edges(f, fr);
    if !crosses(e) || e.ab.sign > 0 {
        return vec2<f32>(0.0, 0.0);
    }
    return vec2<f32>(face_t(e, face_bary(e)), 1.0);
}

fn first_entry(f: Frame, t_lo: f32, t_hi: f32, has_after: bool, after_t: f32, after_face: u32) -> Hit {
    if P.flags.z == 0u {
        return no_hit();
    }
    // The best face so far by (t, face); its whole hit is made once, at the end.
    var best_face = BOUNDARY;
    // A zero direction component is replaced by a tiny one: finite inverses (no 0 * inf),
    // and the other axes bound the slab's range.
    let inv = 1.0 / select(f.d, vec3<f32>(1e-30), abs(f.d) < vec3<f32>(1e-30));
    var best_t = t_hi;
    // 32 levels: a median-split hierarchy of 4 faces per leaf is that deep at 2^33 faces.
    var stack_n: array<u32, 32>;
    var stack_t: array<f32, 32>;
    var sp = 1u;
    stack_n[0] = 0u;
    stack_t[0] = t_lo;
    loop {
        if sp == 0u {
            break;
        }
        sp -= 1u;
        let ni = stack_n[sp];
        if stack_t[sp] > best_t {
            continue;
        }
        let node = nodes[ni];
        if node.count > 0u {
            for (var k = 0u; k < node.count; k++) {
                let fr = faces[node.index + k];
                let e = entry_t(f, fr);
                let t = e.x;
                if e.y == 0.0 || t < t_lo || t > t_hi {
                    continue;
                }
                if has_after && (t < after_t || (t == after_t && fr <= after_face)) {
                    continue;
                }
                if t < best_t || (t == best_t && fr < best_face) {
                    best_t = t;
                    best_face = fr;
                }
            }
            continue;
        }
        let l = ni + 1u;
        let r = node.index;
        let sl = slab(l, f, inv, t_lo, best_t);
        let sr = slab(r, f, inv, t_lo, best_t);
        // The farther child first, so that the nearer is visited next.
        if sl.ok && sr.ok && sl.t <= sr.t {
            if sp < 31u {
                stack_n[sp] = r;
                stack_t[sp] = sr.t;
                stack_n[sp + 1u] = l;
                stack_t[sp + 1u] = sl.t;
                sp += 2u;
            }
        } else {
            if sl.ok && sp < 32u {
                stack_n[sp] = l;
                stack_t[sp] = sl.t;
                sp += 1u;
            }
            if sr.ok && sp < 32u {
                stack_n[sp] = r;
                stack_t[sp] = sr.t;
                sp += 1u;
            }
        }
    }
    if best_face == BOUNDARY {
        return no_hit();
    }
    // The distance is entry_t's, so that the next search's (t, face) order compares the
    // same numbers (a compiler may round face_crossing's differently).
    var h = face_crossing(f, best_face);
    h.t = best_t;
    return h;
}

// ---- transfer function ----

// The piece containing s approached from below: the number of knots <= s.
fn lin_right(s: f32) -> u32 {
    var lo = 1u;
    var hi = P.counts.y;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if TF.lins[mid].a.x <= s {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo - 1u;
}

// The piece containing s approached from above: the number of knots < s.
fn lin_left(s: f32) -> u32 {
    var lo = 1u;
    var hi = P.counts.y;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if TF.lins[mid].a.x < s {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo - 1u;
}

fn lin_kappa(j: u32, s: f32) -> f32 {
    let l = TF.lins[j];
    return max(l.a.w + l.b.w * (s - l.a.z), 0.0);
}

fn lin_color(j: u32, s: f32) -> vec3<f32> {
    let l = TF.lins[j];
    return l.b.xyz + l.c.xyz * (s - l.a.z);
}

// ---- exact emission-absorption of one linear piece (src/integrate/dvr.rs, in f32) ----

// exp(-x) - 1 for x >= 0: Taylor below 0.125 (degree 7, truncation below 1e-11).
fn expm1_neg(x: f32) -> f32 {
    if x < 0.125 {
        let y = -x;
        return y * (1.0 + y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y * (1.0 / 120.0 + y * (1.0 / 720.0 + y * (1.0 / 5040.0)))))));
    }
    return exp(-x) - 1.0;
}

// P = integral_0^1 (1 - exp(-(a x + b x^2))) dx from its moment series (tau <= 0.1).
fn series_p(a: f32, b: f32) -> f32 {
    let q0 = a * (0.5 + a * (-0.16666666666666666 + a * (0.041666666666666664 + a * (-0.008333333333333333 + a * (0.001388888888888889 + a * -0.0001984126984126984)))));
    let q1 = 0.3333333333333333 + a * (-0.25 + a * (0.1 + a * (-0.027777777777777776 + a * (0.005952380952380952 + a * -0.0010416666666666667))));
    let q2 = -0.1 + a * (0.08333333333333333 + a * (-0.03571428571428571 + a * (0.010416666666666666 + a * -0.0023148148148148147)));
    let q3 = 0.023809523809523808 + a * (-0.020833333333333332 + a * (0.009259259259259259 + a * -0.002777777777777778));
    let q4 = -0.004629629629629629 + a * (0.004166666666666667 + a * -0.001893939393939394);
    let q5 = 0.0007575757575757576 + a * -0.0006944444444444445;
    let q6 = -0.00010683760683760684;
    return q0 + b * (q1 + b * (q2 + b * (q3 + b * (q4 + b * (q5 + b * q6)))));
}

// P by 3-point Gauss-Legendre on sub-intervals of optical depth <= 0.25.
fn quadrature_p(a: f32, b: f32, m: f32) -> f32 {
    let n = u32(clamp(ceil(m / 0.25), 1.0, 4096.0));
    let w = 1.0 / f32(n);
    var p = 0.0;
    for (var j = 0u; j < n; j++) {
        let x0 = f32(j) * w;
        let e0 = a * x0 + b * x0 * x0;
        if e0 > 20.0 {
            p += 1.0 - x0;
            break;
        }
        let xa = x0 + 0.1127016653792583 * w;
        let xb = x0 + 0.5 * w;
        let xc = x0 + 0.8872983346207417 * w;
        p += w * ((5.0 / 18.0) * -expm1_neg(a * xa + b * xa * xa)
            + (8.0 / 18.0) * -expm1_neg(a * xb + b * xb * xb)
            + (5.0 / 18.0) * -expm1_neg(a * xc + b * xc * xc));
    }
    return p;
}

var<private> acc_c: vec3<f32>;
var<private> acc_t: f32;
// The transmittance in front of the accumulation (mode 4: of the surfaces and volume
// before the current chunk), so that early termination is on the whole ray.
var<private> et_scale: f32;

// Composite one piece of length h, extinction ka -> kb, colour ca -> cb; true once the
// opacity reaches the early termination.
fn dvr_piece(h: f32, ka: f32, kb: f32, ca: vec3<f32>, cb: vec3<f32>) -> bool {
    if ka == 0.0 && kb == 0.0 {
        return false;
    }
    let a = ka * h;
    let b = 0.5 * (kb - ka) * h;
    let tau = a + b;
    let em = expm1_neg(tau);
    let o = -em;
    var c: vec3<f32>;
    if all(ca == cb) {
        c = ca * o;
    } else {
        let m = max(ka, kb) * h;
        var p: f32;
        if tau <= 0.1 && m <= 0.2 {
            p = series_p(a, b);
        } else {
            p = quadrature_p(a, b, m);
        }
        let q = max(o - p, 0.0);
        c = ca * p + cb * q;
    }
    acc_c += acc_t * c;
    acc_t *= 1.0 + em;
    return 1.0 - et_scale * acc_t >= P.et.x;
}

var<private> xray_depth: f32;

// The pieces of a segment of length len from scalar s0 to s1 between knots, each sent to
// DVR (mode 0) or summed into the optical depth (mode 3); true when DVR stops the ray.
fn pieces(s0: f32, s1: f32, len: f32) -> bool {
    let mode = P.size.w;
    if !(len > 0.0) {
        return false;
    }
    if s0 == s1 {
        let j = lin_right(s0);
        let k = lin_kappa(j, s0);
        if mode == 3u {
            xray_depth += k * len;
            return false;
        }
        let c = lin_color(j, s0);
        return dvr_piece(len, k, k, c, c);
    }
    let up = s1 > s0;
    var j = select(lin_left(s0), lin_right(s0), up);
    let ds = s1 - s0;
    var s = s0;
    var t = 0.0;
    for (var guard = 0u; guard <= P.counts.y; guard++) {
        let l = TF.lins[j];
        var end: f32;
        if up {
            end = min(l.a.y, s1);
        } else {
            end = max(l.a.x, s1);
        }
        let last = end == s1;
        var t_end = len;
        if !last {
            t_end = clamp((end - s0) / ds * len, t, len);
        }
        let h = t_end - t;
        if h > 0.0 {
            let ka = lin_kappa(j, s);
            let kb = lin_kappa(j, end);
            if mode == 3u {
                xray_depth += 0.5 * (ka + kb) * h;
            } else if dvr_piece(h, ka, kb, lin_color(j, s), lin_color(j, end)) {
                return true;
            }
        }
        if last {
            return false;
        }
        s = end;
        t = t_end;
        j = select(lin_left(s), lin_right(s), up);
    }
    return false;
}

// ---- the per-pixel integrators ----

var<private> any_segment: bool;
var<private> mip_max: f32;
var<private> mip_seen: bool;
var<private> avg_integral: f32;
var<private> avg_length: f32;
var<private> avg_first: f32;
var<private> avg_has_first: bool;

// One segment (already cut to the kept range) from (t0, s0) to (t1, s1) in tet `cell`;
// true when the ray stops.
fn segment(t0: f32, t1: f32, s0: f32, s1: f32, cell: u32) -> bool {
    any_segment = true;
    let len = t1 - t0;
    let mode = P.size.w;
    if mode == 4u {
        return surf_segment(t0, t1, s0, s1, cell);
    }
    if mode == 1u {
        mip_max = max(mip_max, max(s0, s1));
        mip_seen = true;
        return false;
    }
    if mode == 2u {
        if !avg_has_first {
            avg_has_first = true;
            avg_first = s0;
        }
        avg_integral += 0.5 * (s0 + s1) * len;
        avg_length += len;
        return false;
    }
    return pieces(s0, s1, len);
}

// ---- isosurfaces (mode 4; src/integrate/composite.rs, the colours on the CPU) ----

var<private> pix_base: u32;
// The volume since the last hit: premultiplied colour and transmittance.
var<private> chunk_c: vec3<f32>;
var<private> chunk_t: f32;
// The transmittance of everything so far (volume and surfaces), for early termination.
var<private> total_t: f32;
var<private> hits_seen: u32;
var<private> hits_kept: u32;
var<private> overflow: bool;
var<private> last_hit: array<f32, 16>;

// The volume on [a, b] of the segment (t0, s0) -> (t1, s1), into the chunk; true when the
// ray stops.
fn surf_volume(t0: f32, s0: f32, t1: f32, s1: f32, a: f32, b: f32) -> bool {
    if !(b > a) || P.iso_info.y == 0u {
        return false;
    }
    let len = t1 - t0;
    var sa = s0;
    var sb = s1;
    if len > 0.0 {
        sa = s0 + (s1 - s0) * ((a - t0) / len);
        if b != t1 {
            sb = s0 + (s1 - s0) * ((b - t0) / len);
        }
    }
    // The sub-segment's volume alone, composited into the chunk; early termination on the
    // whole ray's transmittance.
    acc_c = vec3<f32>(0.0);
    acc_t = 1.0;
    et_scale = total_t;
    let stopped = pieces(sa, sb, b - a);
    et_scale = 1.0;
    chunk_c += chunk_t * acc_c;
    chunk_t *= acc_t;
    total_t *= acc_t;
    return stopped;
}

// A hit of isosurface i at t in tet `cell`; true when the ray stops.
fn surf_hit(i: u32, cell: u32, t: f32) -> bool {
    if hits_seen >= P.iso_info.z + HITS {
        overflow = true;
        return true;
    }
    if hits_seen >= P.iso_info.z {
        let k = hits_seen - P.iso_info.z;
        out_rgba[pix_base + k] = vec4<f32>(chunk_c, chunk_t);
        out_rgba[pix_base + HITS + 1u + k] = vec4<f32>(t, bitcast<f32>(cell), bitcast<f32>(i), 0.0);
        hits_kept = k + 1u;
    }
    hits_seen += 1u;
    chunk_c = vec3<f32>(0.0);
    chunk_t = 1.0;
    total_t *= 1.0 - P.iso[i].y;
    return P.et.x < 1.5 && 1.0 - total_t >= P.et.x;
}

// One segment of the surfaces compositor: the crossings of every isosurface in ray order
// (exact roots of the linear scalar), the volume between them.
fn surf_segment(t0: f32, t1: f32, s0: f32, s1: f32, cell: u32) -> bool {
    var ht: array<f32, 16>;
    var hi: array<u32, 16>;
    var n = 0u;
    for (var i = 0u; i < P.iso_info.x; i++) {
        let v = P.iso[i].x;
        var t = -1.0;
        var found = false;
        if s0 == v {
            t = t0;
            found = true;
        } else if s1 == v {
            t = t1;
            found = true;
        } else if (s0 < v) != (s1 < v) {
            let x = (v - s0) / (s1 - s0);
            t = clamp(t0 + x * (t1 - t0), t0, t1);
            found = true;
        }
        if found && t != last_hit[i] {
            // Insertion in (t, i) order.
            var j = n;
            while j > 0u && ht[j - 1u] > t {
                ht[j] = ht[j - 1u];
                hi[j] = hi[j - 1u];
                j -= 1u;
            }
            ht[j] = t;
            hi[j] = i;
            n += 1u;
        }
    }
    var a = t0;
    for (var k = 0u; k < n; k++) {
        if surf_volume(t0, s0, t1, s1, a, ht[k]) {
            return true;
        }
        a = max(a, ht[k]);
        last_hit[hi[k]] = ht[k];
        if surf_hit(hi[k], cell, ht[k]) {
            return true;
        }
    }
    return surf_volume(t0, s0, t1, s1, a, t1);
}

var<private> clip_t0: f32;

// A tet crossing from (t0, s0) to (t1, s1), cut at the kept range's start clip_t0 (>= 0)
// and at the far limit t_max, as the CPU's push_crossing and clip; 0: go on, 1: the ray
// stops here (the far limit, or the integrator).
fn push(t0: f32, t1: f32, s0: f32, s1: f32, t_max: f32, cell: u32) -> bool {
    if (!(t1 >= clip_t0)) || (t1 <= clip_t0 && clip_t0 > 0.0) {
        return false;
    }
    var a = t0;
    var sa = s0;
    let len = t1 - t0;
    if a < clip_t0 {
        a = clip_t0;
        if len > 0.0 {
            sa = s0 + (s1 - s0) * ((clip_t0 - t0) / len);
        }
    }
    if t1 >= t_max {
        if a < t_max {
            var sb = s1;
            if len > 0.0 {
                sb = s0 + (s1 - s0) * ((t_max - t0) / len);
            }
            segment(a, t_max, sa, sb, cell);
        }
        return true;
    }
    return segment(a, t1, sa, s1, cell);
}

fn point_scalar(id: u32) -> f32 {
    if P.counts.z == 1u {
        return 0.0;
    }
    return scalars[id];
}

var<private> met: bool;
var<private> steps_left: u32;
var<private> crossings: u32;
var<private> lost: bool;
var<private> decided: u32;

struct PassEnd {
    stop: bool,
    t_end: f32,
}

// Walk one pass from the boundary entry h, segments from max(t_floor, clip start) on.
fn walk(f: Frame, h: Hit, t_floor: f32, t_max: f32) -> PassEnd {
    var tet = h.face >> 2u;
    var fin = h.face & 3u;
    var vid = array<u32, 3>(h.ids.x, h.ids.y, h.ids.z);
    var vp = array<vec3<f32>, 3>(h.p0, h.p1, h.p2);
    var vs = array<f32, 3>(point_scalar(h.ids.x), point_scalar(h.ids.y), point_scalar(h.ids.z));
    var raw = array<f32, 3>(h.raw.x, h.raw.y, h.raw.z);
    let sigma = h.sign;
    let sg = f32(sigma);
    var t_in = max(h.t, t_floor);
    var s_in: f32;
    let cell = P.counts.z == 1u;
    if cell {
        s_in = scalars[tet];
    } else {
        s_in = h.bary.x * vs[0] + h.bary.y * vs[1] + h.bary.z * vs[2];
    }
    loop {
        if steps_left == 0u {
            lost = true;
            return PassEnd(true, t_in);
        }
        steps_left -= 1u;
        let ids = tets[tet];
        let nrow = nbrs[tet];
        let wid = ids[fin];
        let wp = project(f, wid);
        let ws = point_scalar(wid);
        var rw: array<f32, 3>;
        var q: array<i32, 3>;
        for (var k = 0u; k < 3u; k++) {
            let e = orient(wid, wp.xy, vid[k], vp[k].xy);
            decided += e.perturbed;
            rw[k] = e.value;
            q[k] = e.sign * sigma;
        }
        var code = u32(q[2] < 0 && q[1] > 0) | (u32(q[0] < 0 && q[2] > 0) << 1u) | (u32(q[1] < 0 && q[0] > 0) << 2u);
        if code == 0u {
            // All three signs agree, which exact arithmetic never gives: f32 rounding put
            // the ray on the wrong side of an edge it passes within rounding of. Flip the
            // sign of the smallest orientation (the one rounding can have got wrong): the
            // walk goes on through a face of this tet, so it still cannot leak.
            var j = 0u;
            if abs(rw[1]) < abs(rw[j]) {
                j = 1u;
            }
            if abs(rw[2]) < abs(rw[j]) {
                j = 2u;
            }
            if q[0] == 0 || q[1] == 0 || q[2] == 0 {
                lost = true;
                return PassEnd(true, t_in);
            }
            q[j] = -q[j];
            decided += 1u;
            code = u32(q[2] < 0 && q[1] > 0) | (u32(q[0] < 0 && q[2] > 0) << 1u) | (u32(q[1] < 0 && q[0] > 0) << 2u);
            if code == 0u {
                lost = true;
                return PassEnd(true, t_in);
            }
        }
        let k = firstTrailingBit(code);
        let k1 = (k + 1u) % 3u;
        let k2 = (k + 2u) % 3u;
        let vk_id = vid[k];
        vid[k] = wid;
        vp[k] = wp;
        vs[k] = ws;
        raw[k] = rw[k1];
        raw[k2] = -rw[k2];
        let wt = vec3<f32>(max(sg * raw[k1], 0.0), max(sg * raw[k2], 0.0), max(sg * raw[k], 0.0));
        let sum = wt.x + wt.y + wt.z;
        var t_face: f32;
        var s_face: f32;
        if sum > 0.0 && sum < BIG {
            let inv = 1.0 / sum;
            t_face = (wt.x * vp[k].z + wt.y * vp[k1].z + wt.z * vp[k2].z) * inv;
            s_face = (wt.x * vs[k] + wt.y * vs[k1] + wt.z * vs[k2]) * inv;
        } else {
            t_face = (vp[k].z + vp[k1].z + vp[k2].z) / 3.0;
            s_face = (vs[k] + vs[k1] + vs[k2]) / 3.0;
        }
        let t_out = max(t_face, t_in);
        var s0 = s_in;
        var s1 = s_face;
        if cell {
            s0 = scalars[tet];
            s1 = s0;
        }
        crossings += 1u;
        // The ray met the mesh within [0, t_max] (the CPU's rays_hit, before clipping).
        met = met || (t_out >= 0.0 && t_in < t_max);
        if t_out >= 0.0 && push(t_in, t_out, s0, s1, t_max, tet) {
            return PassEnd(true, min(t_out, t_max));
        }
        // The exit face's local index is that of the vertex opposite it.
        var fl = 4u;
        for (var i = 0u; i < 4u; i++) {
            if ids[i] == vk_id {
                fl = i;
            }
        }
        if fl == 4u {
            lost = true;
            return PassEnd(true, t_out);
        }
        let nb = nrow[fl];
        if nb == BOUNDARY {
            return PassEnd(false, t_out);
        }
        tet = nb >> 2u;
        fin = nb & 3u;
        t_in = t_out;
        s_in = s1;
    }
    return PassEnd(true, t_in);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let col = gid.x;
    let row = gid.y + P.flags.w;
    let width = P.size.x;
    if col >= width || row >= P.size.y {
        return;
    }
    // The band's own pixel: the output buffers hold one band of rows.
    let pix = gid.y * width + col;
    // A later pass of the isosurfaces (mode 4) goes on only where the last one overflowed.
    if P.size.w == 4u && P.iso_info.z > 0u && (out_aux[pix].z & 8u) == 0u {
        return;
    }
    // The camera ray through the pixel centre (base::camera::Camera::ray_ndc).
    let x = 2.0 * (f32(col) + 0.5) / f32(width) - 1.0;
    let y = 1.0 - 2.0 * (f32(row) + 0.5) / f32(P.size.y);
    var o = P.eye.xyz;
    var d = P.forward.xyz;
    if P.size.z == 1u {
        o = P.eye.xyz + P.right.xyz * (x * P.cam.x * P.cam.y) + P.up.xyz * (y * P.cam.x);
    } else {
        d = normalize(P.forward.xyz + P.right.xyz * (x * P.cam.x * P.cam.y) + P.up.xyz * (y * P.cam.x));
    }
    acc_c = vec3<f32>(0.0);
    acc_t = 1.0;
    et_scale = 1.0;
    xray_depth = 0.0;
    any_segment = false;
    mip_max = -BIG;
    mip_seen = false;
    avg_integral = 0.0;
    avg_length = 0.0;
    avg_has_first = false;
    avg_first = 0.0;
    pix_base = gid.y * width * (2u * HITS + 1u) + col * (2u * HITS + 1u);
    chunk_c = vec3<f32>(0.0);
    chunk_t = 1.0;
    total_t = 1.0;
    hits_seen = 0u;
    hits_kept = 0u;
    overflow = false;
    for (var i = 0u; i < 16u; i++) {
        last_hit[i] = -BIG;
    }
    crossings = 0u;
    lost = false;
    met = false;
    decided = 0u;
    steps_left = P.limits.x;
    // The clipping's kept range [t0, t1] (base::clip::Clipping::kept).
    var t0 = 0.0;
    var t1 = BIG;
    var removed = false;
    for (var i = 0u; i < P.counts.w; i++) {
        let a = dot(o - P.plane_o[i].xyz, P.plane_n[i].xyz);
        let b = dot(d, P.plane_n[i].xyz);
        if b > 0.0 {
            t0 = max(t0, -a / b);
        } else if b < 0.0 {
            t1 = min(t1, -a / b);
        } else if a < 0.0 {
            removed = true;
        }
    }
    if P.flags.y == 1u {
        for (var k = 0u; k < 3u; k++) {
            let lo = P.crop_lo[k];
            let hi = P.crop_hi[k];
            let ok = o[k];
            let dk = d[k];
            if dk > 0.0 {
                t0 = max(t0, (lo - ok) / dk);
                t1 = min(t1, (hi - ok) / dk);
            } else if dk < 0.0 {
                t0 = max(t0, (hi - ok) / dk);
                t1 = min(t1, (lo - ok) / dk);
            } else if ok < lo || ok > hi {
                removed = true;
            }
        }
    }
    var passes = 0u;
    if !removed && t0 < t1 {
        clip_t0 = t0;
        let t_max = t1;
        let f = make_frame(o, d);
        // A ray starting outside the mesh's box searches its entries ahead of the origin;
        // one starting inside it from far behind (the segments behind it are cut off).
        let inside = all(o >= P.box_lo.xyz) && all(o <= P.box_hi.xyz);
        var q_lo = select(0.0, -BIG, inside);
        var has_after = false;
        var after_t = 0.0;
        var after_face = 0u;
        var t_done = -BIG;
        var go_on = true;
        // A perspective eye inside the mesh, in the tet the CPU located: the first pass
        // starts there, from the one face the ray enters that tet through (behind the eye;
        // the CPU's start_in_origin_tet), and re-entries are searched from its end. Without
        // exactly one such face (rounding) the ray walks from behind, as any ray in the box.
        let ot = P.limits.y;
        if ot != BOUNDARY && P.size.z == 0u {
            var start = no_hit();
            var entering = 0u;
            for (var k = 0u; k < 4u; k++) {
                let h = face_crossing(f, (ot << 2u) | k);
                if h.ok && h.entering {
                    start = h;
                    entering += 1u;
                }
            }
            if entering == 1u {
                passes += 1u;
                let e = walk(f, start, -BIG, t_max);
                go_on = !e.stop;
                t_done = e.t_end;
                q_lo = select(e.t_end - P.cam.z, 0.0, P.flags.x == 1u);
            }
        }
        loop {
            if !go_on {
                break;
            }
            let h = first_entry(f, q_lo, t_max, has_after, after_t, after_face);
            if !h.ok {
                break;
            }
            passes += 1u;
            var t_floor = -BIG;
            if P.flags.x == 1u {
                t_floor = t_done;
            }
            let e = walk(f, h, t_floor, t_max);
            if e.stop {
                break;
            }
            t_done = max(t_done, e.t_end);
            if P.flags.x == 1u {
                q_lo = h.t;
            } else {
                q_lo = e.t_end - P.cam.z;
            }
            has_after = true;
            after_t = h.t;
            after_face = h.face;
        }
    }
    // The pixel: premultiplied colour for DVR and X-ray; the value for MIP and average
    // (mapped through the transfer function on the CPU, as its integrators do).
    var value = 0.0;
    let mode = P.size.w;
    if mode == 0u {
        out_rgba[pix] = vec4<f32>(acc_c, 1.0 - acc_t);
    } else if mode == 4u {
        // The volume after the last recorded hit (unused when the hits overflowed), and
        // in the value the number of hits recorded.
        if !overflow {
            out_rgba[pix_base + hits_kept] = vec4<f32>(chunk_c, chunk_t);
        }
        value = bitcast<f32>(hits_kept);
    } else if mode == 3u {
        let a = -expm1_neg(xray_depth);
        out_rgba[pix] = vec4<f32>(a, a, a, a);
        value = xray_depth;
    } else if mode == 1u {
        value = mip_max;
    } else {
        if avg_length > 0.0 {
            value = avg_integral / avg_length;
        } else {
            value = avg_first;
        }
    }
    let flags = u32(any_segment) | (u32(lost) << 1u) | (u32(met) << 2u) | (u32(overflow) << 3u) | (min(passes, 0xffffffu) << 8u);
    out_aux[pix] = vec4<u32>(bitcast<u32>(value), crossings, flags, decided);
}
