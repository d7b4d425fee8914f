// Stage: pt · Twin: reference/src/pt.rs (render, Budget::Spp over a sample range)
//#include "lib/types.wgsl"
//#include "lib/rng.wgsl"
//#include "lib/sampling.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"
//#include "lib/bsdf.wgsl"
//#include "lib/lights.wgsl"
//#include "lib/camera.wgsl"
//#include "lib/cache.wgsl"
//#include "lib/pt.wgsl"

@group(1) @binding(0) var<uniform> cam: Camera;
@group(1) @binding(1) var<uniform> pt_params: PtParams;
// per pixel: Σ L (xyz) and the sample count (w); Σ L² (xyz); counters (closest, shadow) per pixel
@group(1) @binding(2) var<storage, read_write> sums: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read_write> sums2: array<vec4<f32>>;
// per pixel two entries: (closest, shadow, lookups, misses), (reused, 0, 0, 0)
@group(1) @binding(4) var<storage, read_write> counts: array<vec4<u32>>;
// group 2: the cache (lib/cache.wgsl); binding 5: ic/primary, one per pixel (read when pt_params.primary != 0)
@group(1) @binding(5) var<storage, read> primary: array<PrimaryIrradiance>;
// per pixel four entries (pt.rs Accum's deferred part): Σk, then per channel c Σ k_c · offset (w unused)
@group(1) @binding(6) var<storage, read_write> deferred: array<vec4<f32>>;

fn primary_pos(pixel: u32) -> vec3<f32> {
    return primary[pixel].pos;
}

// twin of reference/src/ic/primary.rs::PrimaryIrradiance::reuse: (E, 1) on the pixel's surface, else 0
fn primary_reuse(pixel: u32, prim: u32, p: vec3<f32>, ng: vec3<f32>) -> vec4<f32> {
    if (pt_params.primary == 0u) {
        return vec4<f32>(0.0);
    }
    let pi = primary[pixel];
    if (pi.valid == 0u) {
        return vec4<f32>(0.0);
    }
    let d = p - pi.pos;
    let lim = PRIMARY_MAX_OFFSET * pi.footprint;
    if (dot(d, d) > lim * lim || dot(ng, pi.normal) < PRIMARY_SAME_NORMAL_COS) {
        return vec4<f32>(0.0);
    }
    if (prim != pi.prim && abs(dot(d, pi.normal)) > PRIMARY_PLANE * pi.footprint) {
        return vec4<f32>(0.0);
    }
    let e = vec3<f32>(pi.e.x + dot(d, pi.grad[0].xyz), pi.e.y + dot(d, pi.grad[1].xyz), pi.e.z + dot(d, pi.grad[2].xyz));
    // w = 2: a channel clamped at 0, so the value is not linear in the pixel's (E, ∇E) (no deferred part)
    return vec4<f32>(max(e, vec3<f32>(0.0)), select(2.0, 1.0, min(e.x, min(e.y, e.z)) >= 0.0));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= cam.width || gid.y >= cam.height) {
        return;
    }
    let pix = gid.y * cam.width + gid.x;
    var s1 = sums[pix];
    var s2 = sums2[pix];
    var c = counts[2u * pix];
    var c2 = counts[2u * pix + 1u];
    var dk = deferred[4u * pix];
    var dr = deferred[4u * pix + 1u];
    var dg = deferred[4u * pix + 2u];
    var db = deferred[4u * pix + 3u];
    for (var k = 0u; k < pt_params.sample_count; k++) {
        let s = pt_params.sample_begin + k;
        var j: vec2<f32>;
        if (pt_params.stratified != 0u) {
            j = qmc_2d(pt_params.seed, pix, s, QMC_JITTER);
        } else {
            var rj = rng_at(rng_new(pt_params.seed, pix, s), DIM_PIXEL_JITTER);
            let jx = rng_next(&rj);
            let jy = rng_next(&rj);
            j = vec2<f32>(jx, jy);
        }
        let d = camera_dir(cam, f32(gid.x) + j.x, f32(gid.y) + j.y);
        let r = trace_path(cam.position, d, 0.0, rng_new(pt_params.seed, pix, s), 0u, true, true, pix, pt_params.nee_only_last != 0u, true);
        s1 += vec4<f32>(r.l, 1.0);
        s2 += vec4<f32>(r.l * r.l, 0.0);
        c += vec4<u32>(r.closest, r.shadow, r.lookups, r.misses);
        c2.x += r.reused;
        dk += vec4<f32>(r.def_k, 0.0);
        dr += vec4<f32>(r.def_d * r.def_k.x, 0.0);
        dg += vec4<f32>(r.def_d * r.def_k.y, 0.0);
        db += vec4<f32>(r.def_d * r.def_k.z, 0.0);
    }
    deferred[4u * pix] = dk;
    deferred[4u * pix + 1u] = dr;
    deferred[4u * pix + 2u] = dg;
    deferred[4u * pix + 3u] = db;
    sums[pix] = s1;
    sums2[pix] = s2;
    counts[2u * pix] = c;
    counts[2u * pix + 1u] = c2;
}
