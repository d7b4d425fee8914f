// Irradiance-cache lookup: twin of reference/src/ic/octree.rs (stackless multiple-reference walk) and
// reference/src/ic/interpolate.rs (Tabellion–Lamorlette weights, gradients). Bindings: group 2, its own (gpu/src/layout.rs).
// cache_info is a storage buffer, not a uniform: a fourth uniform buffer in this shader crashed Mesa 22.3's lavapipe
// (SIGSEGV while running pt.wgsl).

@group(2) @binding(0) var<storage, read> ic_records: array<IcRecord>;
@group(2) @binding(1) var<storage, read> oct_nodes: array<OctNode>;
@group(2) @binding(2) var<storage, read> oct_refs: array<u32>;
@group(2) @binding(3) var<storage, read> cache_info: CacheInfo;

fn ic_weight(r: IcRecord, p: vec3<f32>, n: vec3<f32>) -> f32 {
    let dn = dot(n, r.normal);
    if (dn <= 0.0) {
        return 0.0;
    }
    // interpolate.rs: the early outs for a weight ≤ 0, no square root or division, a margin above rounding
    let k2 = cache_info.kappa * cache_info.kappa;
    if ((1.0 - dn) * k2 > (SQRT_1_MINUS_COS10 * SQRT_1_MINUS_COS10) * 1.0001) {
        return 0.0;
    }
    let dp = p - r.pos;
    if (dot(dp, dp) * k2 > r.radius * r.radius * 1.0001) {
        return 0.0;
    }
    if (dot(dp, n + r.normal) * 0.5 < -0.05 * r.radius) {
        return 0.0;
    }
    let ep = length(dp) / r.radius;
    let en = sqrt(max(1.0 - min(dn, 1.0), 0.0)) / SQRT_1_MINUS_COS10;
    return max(1.0 - cache_info.kappa * max(ep, en), 0.0);
}

fn ic_extrapolate(r: IcRecord, p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    if (cache_info.gradients == 0u) {
        return r.e;
    }
    // bit 1: the translational extrapolation too (IcParams::translational_extrapolation)
    let dp = select(vec3<f32>(0.0), (p - r.pos) * cache_info.translational_scale, (cache_info.gradients & 2u) != 0u);
    let rot = cross(r.normal, n);
    return max(vec3<f32>(
        r.e.x + dot(rot, r.grad_r[0].xyz) + dot(dp, r.grad_t[0].xyz),
        r.e.y + dot(rot, r.grad_r[1].xyz) + dot(dp, r.grad_t[1].xyz),
        r.e.z + dot(rot, r.grad_r[2].xyz) + dot(dp, r.grad_t[2].xyz)), vec3<f32>(0.0));
}

struct IcLookupGrad {
    e: vec4<f32>,                  // interpolated irradiance, Σw
    grad: array<vec4<f32>, 3>,     // Σ w ∇ₜEᵢ / Σ w per channel (ic::interpolate::interpolate_with_gradient)
}

// (interpolated irradiance, Σw)
fn ic_lookup(p: vec3<f32>, n: vec3<f32>) -> vec4<f32> {
    return ic_lookup_impl(p, n, false).e;
}

fn ic_lookup_grad(p: vec3<f32>, n: vec3<f32>) -> IcLookupGrad {
    return ic_lookup_impl(p, n, true);
}

fn ic_lookup_impl(p: vec3<f32>, n: vec3<f32>, with_grad: bool) -> IcLookupGrad {
    var out = IcLookupGrad(vec4<f32>(0.0), array<vec4<f32>, 3>(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0)));
    var lo = cache_info.origin;
    var size = cache_info.size;
    let rel = p - lo;
    if (min(rel.x, min(rel.y, rel.z)) < 0.0 || max(rel.x, max(rel.y, rel.z)) > size) {
        return out;
    }
    var acc = vec3<f32>(0.0);
    var g0 = vec3<f32>(0.0);
    var g1 = vec3<f32>(0.0);
    var g2 = vec3<f32>(0.0);
    var wsum = 0.0;
    var ni = 0u;
    for (var depth = 0u; depth <= OCT_MAX_DEPTH + 1u; depth++) {
        let nd = oct_nodes[ni];
        for (var k = 0u; k < nd.rec_count; k++) {
            let r = ic_records[oct_refs[nd.rec_begin + k]];
            let w = ic_weight(r, p, n);
            if (w > 0.0) {
                acc += ic_extrapolate(r, p, n) * w;
                if (with_grad && (cache_info.gradients & 2u) != 0u) {
                    g0 += r.grad_t[0].xyz * w;
                    g1 += r.grad_t[1].xyz * w;
                    g2 += r.grad_t[2].xyz * w;
                }
                wsum += w;
            }
        }
        if (nd.child_base == OCT_LEAF) {
            break;
        }
        size *= 0.5;
        let c = lo + vec3<f32>(size);
        let bx = select(0u, 1u, p.x >= c.x);
        let by = select(0u, 1u, p.y >= c.y);
        let bz = select(0u, 1u, p.z >= c.z);
        lo += vec3<f32>(f32(bx), f32(by), f32(bz)) * size;
        ni = nd.child_base + bx + 2u * by + 4u * bz;
    }
    if (wsum > 0.0) {
        out.e = vec4<f32>(acc / wsum, wsum);
        let s = cache_info.translational_scale;
        out.grad = array<vec4<f32>, 3>(vec4<f32>(g0 / wsum * s, 0.0), vec4<f32>(g1 / wsum * s, 0.0), vec4<f32>(g2 / wsum * s, 0.0));
    }
    return out;
}
