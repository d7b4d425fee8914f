//! The path tracer on the GPU (`shaders/pt.wgsl`), plain or as the IC final render reading a `GpuCache`: the
//! same estimator and random numbers as `reference::pt`.
use crate::cache::*;
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::{storage, uniform, GpuScene};
use crate::types::*;
use irrcache_reference::ic::primary::PrimaryIrradiance;
use irrcache_reference::ic::View;
use irrcache_reference::image::Image;
use irrcache_reference::pt::{PtParams, Sums, Window};
use std::time::Instant;

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GpuPtStats {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub dispatches: u32,
    pub seconds_gpu: f64,
    pub seconds_wall: f64,
    pub rays_closest: u64,
    pub rays_shadow: u64,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    pub ic_lookups: u64,
    pub ic_misses: u64,
    /// cached vertices served by the pixel's ic/primary interpolation
    pub ic_reused: u64,
    /// the IC final render's ic/primary stage (wall seconds, not in `seconds_wall`)
    pub seconds_primary: f64,
}

/// What the GPU IC final render reads: the cache, the per-pixel `ic/primary` interpolation (None: every cached
/// vertex walks the octree) and the light samples at a cached vertex (twin of `ic::primary::FinalCache`).
pub struct GpuFinal<'a> {
    pub cache: &'a GpuCache,
    pub primary: Option<&'a wgpu::Buffer>,
    pub light_samples: u32,
    /// diffuse bounces path traced before the cache is read (`IcParams::gather`)
    pub gather: u32,
}

pub struct GpuRender {
    pub image: Image,
    pub variance: Image,
    pub stats: GpuPtStats,
}

/// Path trace `spp` samples per pixel (samples 0..spp of the shared stream), or until `seconds` pass, in dispatches
/// sized to stay short. Same estimator and random numbers as `reference::pt`.
pub fn pt(
    ctx: &GpuContext,
    gs: &GpuScene,
    view: View,
    params: &PtParams,
    spp: u32,
    seconds: Option<f64>,
) -> Result<GpuRender, GpuError> {
    pt_with_cache(ctx, gs, None, view, params, spp, seconds)
}

/// The path tracer, or with `cache` the IC final render (§3.3), on the GPU.
pub fn pt_with_cache(
    ctx: &GpuContext,
    gs: &GpuScene,
    fin: Option<&GpuFinal>,
    view: View,
    params: &PtParams,
    spp: u32,
    seconds: Option<f64>,
) -> Result<GpuRender, GpuError> {
    let (w, h) = (view.width, view.height);
    let n = (w * h) as usize;
    let raw = run(ctx, gs, fin, view, params, (0, spp), seconds)?;
    // the image and its variance as the CPU reads its own sums (pt::Sums::output)
    let mut sums = Sums::new(w, h, Window::full(w, h));
    raw.add_to(&mut sums);
    let out = sums.output();
    let c = sums.counters;
    let mut st = raw.stats;
    (st.rays_closest, st.rays_shadow) = (c.closest, c.shadow);
    (st.ic_lookups, st.ic_misses, st.ic_reused) = (c.lookups, c.misses, c.reused);
    let secs = st.seconds_gpu.max(1e-9);
    st.rays_per_second = (st.rays_closest + st.rays_shadow) as f64 / secs;
    st.samples_per_second = (n as f64 * st.spp as f64) / secs;
    Ok(GpuRender { image: out.image, variance: out.variance, stats: st })
}

/// One pass's per-pixel sums as the shader leaves them: Σ L and the count (w), Σ L², the counters (two entries
/// per pixel: closest, shadow, lookups, misses; reused), and the deferred part (four entries: Σk, then Σ k_c ·
/// offset per channel; `pt::Accum`).
pub struct GpuSums {
    pub sums: Vec<[f32; 4]>,
    pub sums2: Vec<[f32; 4]>,
    pub counts: Vec<[u32; 4]>,
    pub deferred: Vec<[f32; 4]>,
    /// timing and the samples traced (`spp`); the ray counters are in `counts`
    pub stats: GpuPtStats,
}

impl GpuSums {
    /// Add this pass to the host's sums (a whole frame's): per pixel Σ L, Σ L², the count, the deferred part and
    /// the lookups; the counters to `sums.counters`.
    pub fn add_to(&self, sums: &mut Sums) {
        let v = |x: [f32; 4]| glam::DVec3::new(x[0] as f64, x[1] as f64, x[2] as f64);
        for (i, a) in sums.acc.iter_mut().enumerate() {
            a.sum += v(self.sums[i]);
            a.sum2 += v(self.sums2[i]);
            a.n += self.sums[i][3] as u32;
            a.k += v(self.deferred[4 * i]);
            for c in 0..3 {
                a.kd[c] += v(self.deferred[4 * i + 1 + c]);
            }
            let (c, c2) = (self.counts[2 * i], self.counts[2 * i + 1]);
            a.lookups += c[2];
            sums.counters.closest += c[0] as u64;
            sums.counters.shadow += c[1] as u64;
            sums.counters.lookups += c[2] as u64;
            sums.counters.misses += c[3] as u64;
            sums.counters.reused += c2[0] as u64;
        }
    }
}

/// Samples [s0, s1) of every pixel of the IC final render (or of plain PT without `fin`): the raw sums, which the
/// progressive render adds to its own (`ic::progressive`).
pub fn pt_pass(
    ctx: &GpuContext,
    gs: &GpuScene,
    fin: Option<&GpuFinal>,
    view: View,
    params: &PtParams,
    range: (u32, u32),
) -> Result<GpuSums, GpuError> {
    run(ctx, gs, fin, view, params, range, None)
}

/// Samples [s0, s1) per pixel (or until `seconds` pass), in dispatches sized to stay short; the raw sums.
fn run(
    ctx: &GpuContext,
    gs: &GpuScene,
    fin: Option<&GpuFinal>,
    view: View,
    params: &PtParams,
    (s0, s1): (u32, u32),
    seconds: Option<f64>,
) -> Result<GpuSums, GpuError> {
    let spp = s1.saturating_sub(s0);
    let (cam, w, h) = (view.cam, view.width, view.height);
    let none;
    let cache = match fin {
        Some(f) => f.cache,
        None => {
            none = GpuCache::upload(ctx, None)?;
            &none
        }
    };
    let p = ctx.pipeline("pt.wgsl", "main")?;
    let n = (w * h) as usize;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let primary = fin.and_then(|f| f.primary);
    let mut gp = GpuPtParams {
        seed: params.seed,
        max_diffuse_bounces: params.max_diffuse_bounces,
        max_depth: params.max_depth,
        rr_start: params.rr_start,
        sample_begin: 0,
        sample_count: 1,
        light_samples: fin.map_or(1, |f| f.light_samples.max(1)),
        primary: primary.is_some() as u32,
        stratified: params.stratified as u32,
        // the CPU's rule (PtContext::final_nee_only_last; per vertex, nee_alone_ok in lib/lights.wgsl)
        nee_only_last: fin.is_some() as u32,
        gather: fin.map_or(0, |f| f.gather),
        ..Default::default()
    };
    let pb = uniform(ctx, "pt params", &gp);
    let sb1 = storage(ctx, "sums", &vec![[0f32; 4]; n], rw())?;
    let sb2 = storage(ctx, "sums2", &vec![[0f32; 4]; n], rw())?;
    let cnt = storage(ctx, "counts", &vec![[0u32; 4]; 2 * n], rw())?;
    let def = storage(ctx, "deferred", &vec![[0f32; 4]; 4 * n], rw())?;
    let no_primary;
    let primary = match primary {
        Some(b) => b,
        None => {
            no_primary = storage(ctx, "ic/primary (unused)", &[PrimaryIrradiance::default()], rw())?;
            &no_primary
        }
    };
    let bg = ctx.bind(&p, STAGE, &[&cb, &pb, &sb1, &sb2, &cnt, primary, &def])?;
    let mut st = GpuPtStats { width: w, height: h, ..Default::default() };
    let t0 = Instant::now();
    let mut done = 0u32;
    let mut batch = 1u32;
    while done < spp {
        gp.sample_begin = s0 + done;
        gp.sample_count = batch.min(spp - done);
        ctx.queue.write_buffer(&pb, 0, bytemuck::bytes_of(&gp));
        let secs = ctx.dispatch(
            &p,
            &[&gs.bind_group, &bg, &cache.bind_group],
            (w.div_ceil(8), h.div_ceil(8), 1),
            irrcache_reference::stage::Stage::Pt.id(),
        )?;
        st.seconds_gpu += secs;
        st.dispatches += 1;
        done += gp.sample_count;
        if let Some(limit) = seconds {
            if t0.elapsed().as_secs_f64() >= limit {
                break;
            }
        }
        // keep dispatches around 50 ms (no watchdog on compute devices, but stay responsive); on a CPU device
        // (lavapipe) at most 32 paths per invocation: longer per-invocation loops stopped early there
        let cap = if ctx.info.device_type == wgpu::DeviceType::Cpu { 32 } else { 256 };
        if secs < 0.025 && batch < cap {
            batch *= 2;
        }
    }
    st.seconds_wall = t0.elapsed().as_secs_f64();
    st.spp = done;
    let sums: Vec<[f32; 4]> = ctx.read(&sb1, n)?;
    if let Some(i) = sums.iter().position(|v| v[3] as u32 != done) {
        return Err(GpuError::Validation(format!(
            "pt: pixel {i} got {} of {done} samples (the device dropped work)",
            sums[i][3]
        )));
    }
    Ok(GpuSums {
        sums,
        sums2: ctx.read(&sb2, n)?,
        counts: ctx.read(&cnt, 2 * n)?,
        deferred: ctx.read(&def, 4 * n)?,
        stats: st,
    })
}
