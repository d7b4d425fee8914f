// Stage: test/rng · Twin: reference/src/rng.rs golden vectors
//#include "lib/rng.wgsl"

@group(1) @binding(0) var<storage, read> keys: array<vec4<u32>>;
@group(1) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&keys)) {
        return;
    }
    let k = keys[gid.x];
    out[gid.x] = hash_u32(k.x, k.y, k.z, k.w);
}
