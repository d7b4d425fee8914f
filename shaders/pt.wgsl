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
@group(1) @binding(4) var<storage, read_write> counts: array<vec4<u32>>;  // closest, shadow, lookups, misses

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= cam.width || gid.y >= cam.height) {
        return;
    }
    let pix = gid.y * cam.width + gid.x;
    var s1 = sums[pix];
    var s2 = sums2[pix];
    var c = counts[pix];
    for (var k = 0u; k < pt_params.sample_count; k++) {
        let s = pt_params.sample_begin + k;
        var rj = rng_at(rng_new(pt_params.seed, pix, s), DIM_PIXEL_JITTER);
        let jx = rng_next(&rj);
        let jy = rng_next(&rj);
        let d = camera_dir(cam, f32(gid.x) + jx, f32(gid.y) + jy);
        let r = trace_path(cam.position, d, 0.0, rng_new(pt_params.seed, pix, s), 0u, true);
        s1 += vec4<f32>(r.l, 1.0);
        s2 += vec4<f32>(r.l * r.l, 0.0);
        c += vec4<u32>(r.closest, r.shadow, r.lookups, r.misses);
    }
    sums[pix] = s1;
    sums2[pix] = s2;
    counts[pix] = c;
}
