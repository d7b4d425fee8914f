// Stage: gbuffer · Twin: reference/src/gbuffer.rs
//#include "lib/types.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"
//#include "lib/camera.wgsl"

@group(1) @binding(0) var<uniform> cam: Camera;
@group(1) @binding(1) var<storage, read_write> gbuf: array<GPixel>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= cam.width || gid.y >= cam.height) {
        return;
    }
    let i = gid.y * cam.width + gid.x;
    let d = camera_dir(cam, f32(gid.x) + 0.5, f32(gid.y) + 0.5);
    let h = closest(cam.position, d, 0.0, f32_inf());
    if (h.prim == NO_HIT) {
        gbuf[i] = GPixel(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0u, f32_inf(), NO_HIT, vec2<u32>(0u));
        return;
    }
    let s = surface(cam.position, d, h.t, h.prim);
    var n = s.ng;
    if (dot(s.ng, d) > 0.0) {
        n = -s.ng;
    }
    // gbuffer::footprint: t · 2·tan(fov/2) / height / max(|cos|, 0.2)
    let fp = h.t * 2.0 * cam.tan_half_fov / f32(cam.height) / max(abs(dot(n, d)), 0.2);
    gbuf[i] = GPixel(s.p, fp, n, s.material, h.t, h.prim, vec2<u32>(0u));
}
