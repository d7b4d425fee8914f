//! Stage `ic/primary` (`shaders/ic/primary.wgsl`) and the IC final render on the GPU (twin of
//! `reference::ic::primary`).
use crate::cache::*;
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::pt::*;
use crate::scene::{storage, uniform, GpuScene};
use irrcache_reference::ic::View;
use irrcache_reference::ic::{
    primary::{FinalParams, PrimaryIrradiance},
    IrradianceCache,
};
use irrcache_reference::pt::PtParams;
use irrcache_reference::scene::Camera;
use std::time::Instant;

/// Stage `ic/primary` on the GPU: the cache at every pixel centre's primary hit (one `PrimaryIrradiance` per
/// pixel, left on the device for the final render; read it back with `ctx.read`).
pub fn ic_primary(
    ctx: &GpuContext,
    gs: &GpuScene,
    cache: &GpuCache,
    cam: &Camera,
    w: u32,
    h: u32,
) -> Result<wgpu::Buffer, GpuError> {
    let p = ctx.pipeline("ic/primary.wgsl", "main")?;
    let n = (w * h) as usize;
    ctx.check_size("ic/primary", (n * std::mem::size_of::<PrimaryIrradiance>()) as u64)?;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let ob = storage(ctx, "ic/primary", &vec![PrimaryIrradiance::default(); n], rw())?;
    let bg = ctx.bind(&p, STAGE, &[&cb, &ob])?;
    ctx.dispatch(
        &p,
        &[&gs.bind_group, &bg, &cache.bind_group],
        (w.div_ceil(8), h.div_ceil(8), 1),
        irrcache_reference::stage::Stage::Primary.id(),
    )?;
    Ok(ob)
}

/// The cache the IC final render reads and how, as the host holds them (`ic_final_render` uploads them into a
/// `GpuFinal`; the CPU's `final_render` takes the same pair).
#[derive(Clone, Copy)]
pub struct IcFinal<'a> {
    /// the built cache
    pub cache: &'a IrradianceCache,
    /// `ic/primary` on or off, and the light samples at a cached vertex
    pub params: FinalParams,
}

/// The IC final render on the GPU (twin of `ic::primary::final_render`): the cache uploaded, `ic/primary` when
/// `fin.params.primary`, then the path tracer reading both.
pub fn ic_final_render(
    ctx: &GpuContext,
    gs: &GpuScene,
    fin: &IcFinal,
    view: View,
    params: &PtParams,
    spp: u32,
    seconds: Option<f64>,
) -> Result<GpuRender, GpuError> {
    let IcFinal { cache, params: fp } = *fin;
    let (cam, w, h) = (view.cam, view.width, view.height);
    let gc = GpuCache::upload(ctx, Some(cache))?;
    let t = Instant::now();
    // (a final gather reads the cache at no primary hit)
    let primary =
        if fp.primary && cache.params.gather == 0 { Some(ic_primary(ctx, gs, &gc, cam, w, h)?) } else { None };
    let seconds_primary = t.elapsed().as_secs_f64();
    let fin = GpuFinal {
        cache: &gc,
        primary: primary.as_ref(),
        light_samples: gs.cached_light_samples(fp.light_samples, cache.params.cache_environment),
        gather: cache.params.gather,
    };
    let mut r = pt_with_cache(ctx, gs, Some(&fin), view, params, spp, seconds)?;
    r.stats.seconds_primary = seconds_primary;
    Ok(r)
}
