//! Stage `raycast`: closest hit and occlusion of given rays (`shaders/raycast.wgsl`), and the ray-rate benchmark.
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::{storage, GpuScene};
use crate::types::*;
use irrcache_reference::accel::Ray;

pub(crate) fn gpu_rays(rays: &[Ray]) -> Vec<GpuRay> {
    rays.iter()
        .map(|r| GpuRay {
            origin: r.origin.to_array(),
            tmin: r.tmin,
            dir: r.dir.to_array(),
            tmax: r.tmax.min(f32::MAX),
        })
        .collect()
}

/// Closest hit and occlusion of each ray.
pub fn raycast(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray]) -> Result<(Vec<GpuHit>, f64), GpuError> {
    raycast_with(ctx, gs, rays, "main")
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Query {
    Closest,
    Occluded,
}

/// Seconds (timestamps) to answer one kind of query for all rays (best of `repeats` dispatches).
pub fn ray_rate(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray], q: Query, repeats: u32) -> Result<f64, GpuError> {
    let f = match q {
        Query::Closest => "closest_only",
        Query::Occluded => "occluded_only",
    };
    let p = ctx.pipeline("raycast.wgsl", f)?;
    let gr = gpu_rays(rays);
    let rb = storage(ctx, "rays", &gr, rw())?;
    let hb = storage(ctx, "hits", &vec![GpuHit::default(); rays.len()], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&rb, &hb])?;
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        best = best.min(ctx.dispatch(
            &p,
            &[&gs.bind_group, &bg],
            groups_1d(rays.len()),
            irrcache_reference::stage::Stage::Raycast.id(),
        )?);
    }
    Ok(best)
}

fn raycast_with(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray], function: &str) -> Result<(Vec<GpuHit>, f64), GpuError> {
    let p = ctx.pipeline("raycast.wgsl", function)?;
    let gr = gpu_rays(rays);
    let rb = storage(ctx, "rays", &gr, rw())?;
    let hb = storage(ctx, "hits", &vec![GpuHit::default(); rays.len()], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&rb, &hb])?;
    let secs = ctx.dispatch(
        &p,
        &[&gs.bind_group, &bg],
        groups_1d(rays.len()),
        irrcache_reference::stage::Stage::Raycast.id(),
    )?;
    Ok((ctx.read(&hb, rays.len())?, secs))
}
