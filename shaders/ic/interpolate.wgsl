// Stage: ic/interpolate · Twin: reference/src/ic/interpolate.rs (a batch of lookups, for `bench lookups`)
//#include "lib/types.wgsl"
//#include "lib/cache.wgsl"

struct Query {
    p: vec3<f32>,
    _pad0: u32,
    n: vec3<f32>,
    _pad1: u32,
}

@group(1) @binding(0) var<storage, read> queries: array<Query>;
// interpolated E (xyz), Σw (w)
@group(1) @binding(1) var<storage, read_write> results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * 65535u * 64u;
    if (i >= arrayLength(&queries)) {
        return;
    }
    let q = queries[i];
    results[i] = ic_lookup(q.p, q.n);
}
