// Stage: ic/primary · Twin: reference/src/ic/primary.rs (the cache at every pixel centre's primary hit, with
// the gradient of the interpolated E, for the IC final render's camera samples on that surface)
//#include "lib/types.wgsl"
//#include "lib/sampling.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"
//#include "lib/bsdf.wgsl"
//#include "lib/camera.wgsl"
//#include "lib/cache.wgsl"

@group(1) @binding(0) var<uniform> cam: Camera;
@group(1) @binding(1) var<storage, read_write> out: array<PrimaryIrradiance>;
// group 2: the cache (lib/cache.wgsl)

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= cam.width || gid.y >= cam.height) {
        return;
    }
    let i = gid.y * cam.width + gid.x;
    let zero = array<vec4<f32>, 3>(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0));
    let d = camera_dir(cam, f32(gid.x) + 0.5, f32(gid.y) + 0.5);
    let h = closest(cam.position, d, 0.0, f32_inf());
    if (h.prim == NO_HIT) {
        out[i] = PrimaryIrradiance(vec3<f32>(0.0), 0u, vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0u, zero);
        return;
    }
    let s = surface(cam.position, d, h.t, h.prim);
    let mat = materials[s.material];
    // the facing rule of lib/pt.wgsl
    let fs = facing(s, -d);
    let ng = fs.ng;
    let bsdf = bsdf_new(albedo(mat, s), mat.metallic, mat.roughness, mat.ior);
    // gbuffer::footprint
    let fp = h.t * 2.0 * cam.tan_half_fov / f32(cam.height) / max(abs(dot(ng, d)), 0.2);
    var r = PrimaryIrradiance(s.p, h.prim, ng, fp, vec3<f32>(0.0), 0u, zero);
    if (bsdf_has_diffuse(bsdf)) {
        let lk = ic_lookup_grad(s.p, ng);
        if (lk.e.w >= cache_info.min_weight) {
            r.e = lk.e.xyz;
            r.valid = 1u;
            r.grad = lk.grad;
        }
    }
    out[i] = r;
}
