//! Stage `gbuffer` (`shaders/gbuffer.wgsl`): the primary hit at every pixel centre, twin of `reference::gbuffer`.
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::{storage, uniform, GpuScene};
use irrcache_reference::gbuffer::{GBuffer, GPixel};
use irrcache_reference::scene::Camera;

pub fn gbuffer(ctx: &GpuContext, gs: &GpuScene, cam: &Camera, w: u32, h: u32) -> Result<(GBuffer, f64), GpuError> {
    let p = ctx.pipeline("gbuffer.wgsl", "main")?;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let n = (w * h) as usize;
    let gb = storage(ctx, "gbuffer", &vec![GPixel::default(); n], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&cb, &gb])?;
    let secs = ctx.dispatch(
        &p,
        &[&gs.bind_group, &bg],
        (w.div_ceil(8), h.div_ceil(8), 1),
        irrcache_reference::stage::Stage::Gbuffer.id(),
    )?;
    Ok((GBuffer { width: w, height: h, pixels: ctx.read(&gb, n)? }, secs))
}
