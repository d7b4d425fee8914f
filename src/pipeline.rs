//! One pipeline, two backends: the irradiance-cache build and the final render (PT, or PT reading the cache) on
//! the CPU or the GPU, written once for `render`, `audit` and the tests. The stages live in `irrcache-reference`
//! (`ic::build::create_ic_with` over an `ic::backend::IcBackend`) and `irrcache-gpu` (`ic::build::GpuBackend`,
//! `stages::pt`, `stages::ic_final_render`); this module only chooses between them.
use anyhow::{bail, Result};
use irrcache_gpu::{
    ic::build::GpuBackend,
    stages::{self, GpuPtStats},
    GpuContext, GpuScene,
};
use irrcache_reference::{
    gbuffer::GBuffer,
    ic::backend::{CpuBackend, IcBackend},
    ic::build::{create_ic, create_ic_with, densify_with, BuildParams, BuildStats, Densify},
    ic::cache::IrradianceCache,
    ic::primary::{final_render_window, FinalParams},
    ic::refine::{self, refine_for, refine_rays, RefineStats},
    ic::View,
    pt::{self, Budget, Progress, PtContext, PtStats, RenderOutput, Window},
};

/// Where the stages run.
#[derive(Clone, Copy)]
pub enum Device<'a> {
    Cpu,
    /// the scene already uploaded (its BVH build counts in no stage's time, as the CPU caster's does not)
    Gpu {
        ctx: &'a GpuContext,
        scene: &'a GpuScene,
    },
}

/// `Create_IC` on the device: every heavy stage there, insertion on the CPU; a GPU stage's failure ends the build.
pub fn build_cache(
    dev: Device,
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    dump: Option<&std::path::Path>,
    progress: &dyn Progress,
) -> Result<(IrradianceCache, GBuffer, BuildStats)> {
    Ok(match dev {
        Device::Cpu => create_ic(ctx, view, bp, dump, progress),
        Device::Gpu { ctx: g, scene } => {
            let backend = GpuBackend::new(g, ctx, scene);
            let (cache, gb, mut st) = create_ic_with(ctx, view, bp, dump, progress, &backend)?;
            st.device_cache_bytes = backend.cache_writes.into_inner().unwrap_or_else(|e| e.into_inner());
            st.device_cache_full_bytes = irrcache_gpu::stages::GpuCache::upload_bytes(&cache);
            (cache, gb, st)
        }
    })
}

/// Stage `ic/refine` on the device (`ic::refine`): the records' new rays traced by the device's `ic/evaluate`,
/// merged on the CPU.
pub fn refine_cache(
    dev: Device,
    ctx: &PtContext,
    cache: &mut IrradianceCache,
    budget: RefineBudget,
    progress: &dyn Progress,
) -> Result<RefineStats> {
    Ok(with_backend(dev, ctx, |b| match budget {
        RefineBudget::Seconds { seconds, seconds_per_ray } => {
            refine_for(cache, b, seconds, seconds_per_ray, refine::REFINE_FOCUS, progress)
        }
        RefineBudget::Rays(r) => refine_rays(cache, b, r, refine::REFINE_FOCUS, progress),
    })?)
}

/// `f` on the device's `IcBackend`.
fn with_backend<T>(dev: Device, ctx: &PtContext, f: impl FnOnce(&dyn IcBackend) -> T) -> T {
    match dev {
        Device::Cpu => f(&CpuBackend(ctx)),
        Device::Gpu { ctx: g, scene } => f(&GpuBackend::new(g, ctx, scene)),
    }
}

/// What `improve_cache` (or an spp budget's refinement) did: the densifications (κ after each, records added,
/// seconds) and the refinement.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ImproveStats {
    pub densify: Vec<DensifyStep>,
    pub refine: RefineStats,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct DensifyStep {
    pub kappa: f32,
    pub records_added: usize,
    pub passes: usize,
    pub seconds: f64,
}

/// The largest κ densification goes to: beyond it the supports R/κ of records at their minimum radius fall below
/// the spacing the passes keep between records, holes open that the passes fill slowly, and the final render path
/// traces them (at 256², --time 32, κ 4 against κ 2√2: −2.6 dB on the Cornell box, −1.6 dB on the teapot;
/// BENCHMARKS.md, "The anytime cache").
pub const MAX_KAPPA: f32 = 2.0 * std::f32::consts::SQRT_2;

/// A time budget's improvement: `seconds` to spend, at most `densify_share` of it densifying; the build's time and
/// seconds per hemisphere ray size the first steps.
#[derive(Clone, Copy, Debug)]
pub struct TimePlan {
    pub seconds: f64,
    pub build_seconds: f64,
    pub densify_share: f64,
    pub seconds_per_ray: Option<f64>,
}

/// What the anytime cache's improvement after the build is given (`improve_for_budget`): the render's budget and
/// when it started, the share of what the build left that goes to the cache and the share of that densification
/// may take, and the build's time and seconds per hemisphere ray (None without a build).
#[derive(Clone, Copy, Debug)]
pub struct ImprovePlan {
    pub budget: Budget,
    pub started: std::time::Instant,
    pub share: f32,
    pub densify_share: f32,
    pub build_seconds: f64,
    pub seconds_per_ray: Option<f64>,
}

/// The anytime cache with `seconds` to spend after the build (`build_seconds` long): densify (κ × √2 up to
/// `MAX_KAPPA`, the passes again: `build::densify_with`) while one more densification is predicted to take at most
/// `densify_share` of the time left (the first as long as the build, each later one twice the one before) and the
/// refinement it calls for (`refine::rays_to_hold_noise`) fits in the rest, then refine the records with what is left
/// (`refine::refine_for`).
pub fn improve_cache(
    dev: Device,
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    cache: &mut IrradianceCache,
    plan: &TimePlan,
    progress: &dyn Progress,
) -> Result<ImproveStats> {
    let TimePlan { seconds, build_seconds, densify_share, seconds_per_ray } = *plan;
    let t0 = std::time::Instant::now();
    let mut st = ImproveStats::default();
    let left = |t0: &std::time::Instant| seconds - t0.elapsed().as_secs_f64();
    let mut predicted = build_seconds;
    let (kappa0, n0) = (cache.params.kappa, refine::mean_samples(cache));
    with_backend(dev, ctx, |b| -> Result<()> {
        // each densification draws its passes from streams of its own
        let mut k = 1u32;
        while densify_share > 0.0 && !cache.records.is_empty() && predicted <= densify_share * left(&t0) {
            let kappa = cache.params.kappa * std::f32::consts::SQRT_2;
            if kappa > MAX_KAPPA * 1.001 {
                break;
            }
            // a lookup at κ averages (κ₀/κ)² as many records, so the records need (κ/κ₀)² the build's rays to keep
            // the image's record noise (densifying without them lost 2–3 dB on the stability suite's skylight and
            // tiny light): densify only if that refinement fits too, for about twice the records (each √2 step
            // doubled them on the Cornell box and the teapot)
            let need = refine::rays_to_hold_noise(n0, kappa0, kappa);
            let Some(c) = seconds_per_ray else { break };
            let n = cache.records.len() as f64;
            let refine_after = c * (n * (need - refine::mean_samples(cache)).max(0.0) + n * need);
            if predicted + refine_after > left(&t0) {
                break;
            }
            // (its time is this function's to plan: no build deadline)
            let ds = densify_with(
                ctx,
                view,
                &BuildParams { max_seconds: None, ..bp.clone() },
                cache,
                Densify { kappa, pass_base: 1000 * k },
                progress,
                b,
            )?;
            st.densify.push(DensifyStep {
                kappa,
                records_added: ds.records,
                passes: ds.passes.len(),
                seconds: ds.seconds_total,
            });
            predicted = 2.0 * ds.seconds_total;
            k += 1;
        }
        st.refine = refine_for(cache, b, left(&t0), seconds_per_ray, refine::REFINE_FOCUS, progress)?;
        Ok(())
    })?;
    st.seconds = t0.elapsed().as_secs_f64();
    Ok(st)
}

/// The anytime cache's improvement after the build, as the budget calls for it (`plan`): under `Budget::Time`
/// (started at `started`) densification and refinement for `share` of what the build left (`improve_cache`); under
/// `Budget::Spp` refinement alone by `refine::rays_for_spp` rays per record (deterministic); nothing under
/// `Budget::Accuracy`, at share 0, without records, or once the time is spent. `build_seconds` and
/// `seconds_per_ray` (the build's, where there was one) size the first densification and refinement.
pub fn improve_for_budget(
    dev: Device,
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    cache: &mut IrradianceCache,
    plan: &ImprovePlan,
    progress: &dyn Progress,
) -> Result<Option<ImproveStats>> {
    let ImprovePlan { budget, started, share, densify_share, build_seconds, seconds_per_ray } = *plan;
    if !(share > 0.0) || cache.records.is_empty() {
        return Ok(None);
    }
    match budget {
        Budget::Time { seconds, .. } => {
            let left = seconds - started.elapsed().as_secs_f64();
            if left <= 0.0 {
                return Ok(None);
            }
            let plan = TimePlan {
                seconds: share as f64 * left,
                build_seconds,
                densify_share: densify_share as f64,
                seconds_per_ray,
            };
            Ok(Some(improve_cache(dev, ctx, view, bp, cache, &plan, progress)?))
        }
        Budget::Spp(n) => {
            let rays = refine::rays_for_spp(share, n, view.width as u64 * view.height as u64, cache.records.len());
            let refine = refine_cache(dev, ctx, cache, RefineBudget::Rays(rays), progress)?;
            Ok(Some(ImproveStats { seconds: refine.seconds, densify: vec![], refine }))
        }
        Budget::Accuracy { .. } => Ok(None),
    }
}

/// `bp` for a budget: under `Budget::Time` the build's passes stop by `share` of it (`anytime.build_share`; unless
/// `bp` has a deadline of its own).
pub fn build_params_for(bp: &BuildParams, budget: Budget, share: f64) -> BuildParams {
    let mut b = bp.clone();
    if let Budget::Time { seconds, .. } = budget {
        b.max_seconds = b.max_seconds.or(Some(share * seconds));
    }
    b
}

/// How much `refine_cache` refines: for about so many seconds (a time budget), or by so many rays per record (an
/// spp budget: deterministic).
#[derive(Clone, Copy, Debug)]
pub enum RefineBudget {
    Seconds { seconds: f64, seconds_per_ray: Option<f64> },
    Rays(u64),
}

/// The build's evaluation seconds per hemisphere ray (None before any ray).
pub fn evaluation_rate(st: &BuildStats) -> Option<f64> {
    let rays: u64 = st.inserts.iter().map(|i| i.evaluate.rays_hemisphere).sum();
    (rays > 0 && st.seconds_evaluate > 0.0).then(|| st.seconds_evaluate / rays as f64)
}

/// The final image over window `win` of the view's frame: PT, or with `ic` (a cache and how to use it) the IC
/// final render (§3.3). On the GPU also its own statistics; the GPU renders whole frames with `--spp` or `--time`
/// budgets.
pub fn final_render(
    dev: Device,
    ctx: &PtContext,
    ic: Option<(&IrradianceCache, FinalParams)>,
    view: View,
    win: Window,
    budget: Budget,
    progress: &dyn Progress,
) -> Result<(RenderOutput, Option<GpuPtStats>)> {
    let (cam, w, h) = (view.cam, view.width, view.height);
    match dev {
        Device::Cpu => Ok((
            match ic {
                Some((c, fp)) => final_render_window(ctx, c, fp, view, win, budget, progress),
                None => pt::render_window(ctx, cam, w, h, win, budget, progress),
            },
            None,
        )),
        Device::Gpu { ctx: g, scene } => {
            if win != Window::full(w, h) {
                bail!("the GPU backend renders whole frames (no --crop)");
            }
            let (spp, secs) = match budget {
                Budget::Spp(n) => (n.max(1), None),
                Budget::Time { seconds, max_spp } => (max_spp.max(1), Some(seconds)),
                Budget::Accuracy { .. } => bail!("--accuracy (adaptive sampling) is not on the GPU backend in this build; use --spp or --time with --backend gpu, or --backend cpu"),
            };
            progress.start(1, if ic.is_some() { "ic final render (gpu)" } else { "pt (gpu)" });
            let r = match ic {
                Some((c, fp)) => stages::ic_final_render(
                    g,
                    scene,
                    &stages::IcFinal { cache: c, params: fp },
                    View::new(cam, w, h),
                    &ctx.params,
                    spp,
                    secs,
                )?,
                None => stages::pt(g, scene, View::new(cam, w, h), &ctx.params, spp, secs)?,
            };
            progress.finish();
            let st = &r.stats;
            let stats = PtStats {
                width: w,
                height: h,
                rays_closest: st.rays_closest,
                rays_shadow: st.rays_shadow,
                rays_total: st.rays_closest + st.rays_shadow,
                seconds_render: st.seconds_wall + st.seconds_primary,
                rays_per_second: st.rays_per_second,
                samples_per_second: st.samples_per_second,
                spp_mean: st.spp as f64,
                spp_min: st.spp,
                spp_max: st.spp,
                nonfinite_samples: 0,
                threads: 0,
                ic_lookups: st.ic_lookups,
                ic_misses: st.ic_misses,
                ic_reused: st.ic_reused,
                seconds_primary: st.seconds_primary,
            };
            let n = (w * h) as usize;
            let gst = r.stats.clone();
            Ok((RenderOutput { image: r.image, variance: r.variance, spp: vec![st.spp; n], stats }, Some(gst)))
        }
    }
}
