// The shared counter-based random stream: twin of reference/src/rng.rs (PCG4D, Jarzynski & Olano 2020).
// Golden vectors: reference/src/rng.rs tests, checked on the GPU by tests/gpu_diff.rs.

fn pcg4d(v_in: vec4<u32>) -> vec4<u32> {
    var v = v_in * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v = v ^ (v >> vec4<u32>(16u));
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}

fn hash_u32(seed: u32, index: u32, sample: u32, dim: u32) -> u32 {
    return pcg4d(vec4<u32>(seed, index, sample, dim)).x;
}

fn to_unit_f32(h: u32) -> f32 {
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

struct Rng {
    seed: u32,
    index: u32,
    sample: u32,
    dim: u32,
}

fn rng_new(seed: u32, index: u32, sample: u32) -> Rng {
    return Rng(seed, index, sample, 0u);
}

fn rng_at(r: Rng, dim: u32) -> Rng {
    return Rng(r.seed, r.index, r.sample, dim);
}

fn rng_next(r: ptr<function, Rng>) -> f32 {
    let h = hash_u32((*r).seed, (*r).index, (*r).sample, (*r).dim);
    (*r).dim += 1u;
    return to_unit_f32(h);
}

// the dimension layout (DIM_* constants) comes from the Rust prelude (gpu/src/shaders.rs), generated from rng::dims
fn dim_bounce(k: u32) -> u32 {
    return DIM_FIRST_BOUNCE + k * DIM_PER_BOUNCE;
}
