// Stage: raycast · Twin: reference/src/accel (RayCaster::closest / occluded)
//#include "lib/types.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"

@group(1) @binding(0) var<storage, read> rays: array<RayIn>;
@group(1) @binding(1) var<storage, read_write> hits: array<HitOut>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * 65535u * 64u;
    if (i >= arrayLength(&rays)) {
        return;
    }
    let r = rays[i];
    let h = closest(r.origin, r.dir, r.tmin, r.tmax);
    var occ = 0u;
    if (occluded(r.origin, r.dir, r.tmin, r.tmax)) {
        occ = 1u;
    }
    hits[i] = HitOut(select(-1.0, h.t, h.prim != NO_HIT), h.prim, occ, 0u);
}

// benchmark entry points: one query kind each
@compute @workgroup_size(64)
fn closest_only(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * 65535u * 64u;
    if (i >= arrayLength(&rays)) {
        return;
    }
    let r = rays[i];
    let h = closest(r.origin, r.dir, r.tmin, r.tmax);
    hits[i] = HitOut(select(-1.0, h.t, h.prim != NO_HIT), h.prim, 0u, 0u);
}

@compute @workgroup_size(64)
fn occluded_only(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * 65535u * 64u;
    if (i >= arrayLength(&rays)) {
        return;
    }
    let r = rays[i];
    hits[i] = HitOut(-1.0, NO_HIT, select(0u, 1u, occluded(r.origin, r.dir, r.tmin, r.tmax)), 0u);
}
