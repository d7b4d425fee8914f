//! Stage `ic/interpolate` on the GPU (`shaders/ic/interpolate.wgsl`): cache lookups at given points.
use crate::cache::*;
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::storage;

/// Stage `ic/interpolate` on the GPU: one lookup per query (p, n); returns (E, Σw) per query and the seconds of
/// the best of `repeats` dispatches (timestamps).
pub fn ic_lookups(
    ctx: &GpuContext,
    cache: &GpuCache,
    queries: &[(glam::Vec3, glam::Vec3)],
    repeats: u32,
) -> Result<(Vec<[f32; 4]>, f64), GpuError> {
    let p = ctx.pipeline("ic/interpolate.wgsl", "main")?;
    let q: Vec<[f32; 8]> = queries.iter().map(|(p, n)| [p.x, p.y, p.z, 0.0, n.x, n.y, n.z, 0.0]).collect();
    let qb = storage(ctx, "queries", &q, rw())?;
    let rb = storage(ctx, "results", &vec![[0f32; 4]; queries.len()], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&qb, &rb])?;
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        best = best.min(ctx.dispatch(
            &p,
            &[&ctx.empty_group, &bg, &cache.bind_group],
            groups_1d(queries.len()),
            irrcache_reference::stage::Stage::Interpolate.id(),
        )?);
    }
    Ok((ctx.read(&rb, queries.len())?, best))
}
