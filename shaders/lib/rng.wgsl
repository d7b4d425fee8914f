// The shared counter-based random stream: twin of reference/src/rng.rs (PCG4D, Jarzynski & Olano 2020).
// Golden vectors: reference/src/rng.rs tests, checked on the GPU by tests/diff/rng.rs.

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

// dimension dim is lane dim mod 4 of PCG4D(seed, index, sample, dim - dim mod 4) (rng::hash_u32)
fn hash_u32(seed: u32, index: u32, sample: u32, dim: u32) -> u32 {
    return pcg4d(vec4<u32>(seed, index, sample, dim & ~3u))[dim & 3u];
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

// dimensions dim..dim+3 (dim 4-aligned) in one call (Rng::unit4)
fn rng_unit4(r: Rng, dim: u32) -> vec4<f32> {
    let h = pcg4d(vec4<u32>(r.seed, r.index, r.sample, dim));
    return vec4<f32>(h >> vec4<u32>(8u)) * (1.0 / 16777216.0);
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

// Stratified samples for a camera path's first vertex: twin of reference/src/rng.rs::qmc (Sobol (0,2)-sequence,
// index shuffled and points Owen-scrambled by hashes of (seed, pixel, stream), Burley 2020). QMC_* from the prelude.
fn laine_karras(x_in: u32, seed: u32) -> u32 {
    var x = x_in + seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

fn owen(x: u32, seed: u32) -> u32 {
    return reverseBits(laine_karras(reverseBits(x), seed));
}

fn sobol2(i_in: u32) -> vec2<u32> {
    let x = reverseBits(i_in);
    var y = 0u;
    var v = 1u << 31u;
    var i = i_in;
    while (i != 0u) {
        if ((i & 1u) != 0u) {
            y ^= v;
        }
        i >>= 1u;
        v ^= v >> 1u;
    }
    return vec2<u32>(x, y);
}

// the scrambling seeds: lanes of one PCG4D call (QMC_SEED_DIM is 4-aligned)
fn qmc_2d(seed: u32, pixel: u32, sample: u32, stream: u32) -> vec2<f32> {
    let h = pcg4d(vec4<u32>(seed, pixel, stream, QMC_SEED_DIM));
    let p = sobol2(owen(sample, h.x));
    return vec2<f32>(to_unit_f32(owen(p.x, h.y)), to_unit_f32(owen(p.y, h.z)));
}

fn qmc_1d(seed: u32, pixel: u32, sample: u32, stream: u32) -> f32 {
    let h = pcg4d(vec4<u32>(seed, pixel, stream, QMC_SEED_DIM));
    return to_unit_f32(owen(reverseBits(owen(sample, h.x)), h.y));
}
