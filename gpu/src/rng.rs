//! The RNG probe: the shared counter-based stream (`shaders/lib/rng.wgsl`) evaluated on the GPU for given keys.
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::storage;

/// The shared RNG on the GPU, for the golden vectors.
pub fn rng_probe(ctx: &GpuContext, keys: &[[u32; 4]]) -> Result<Vec<u32>, GpuError> {
    let p = ctx.pipeline("test/rng_probe.wgsl", "main")?;
    let kb = storage(ctx, "keys", keys, rw())?;
    let ob = storage(ctx, "out", &vec![0u32; keys.len()], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&kb, &ob])?;
    ctx.dispatch(&p, &[&ctx.empty_group, &bg], groups_1d(keys.len()), "rng")?;
    ctx.read(&ob, keys.len())
}
