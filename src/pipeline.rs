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
    ic::primary::{final_pass, final_render_window, primary_irradiance, FinalParams, PrimaryIrradiance},
    ic::refine::{self, refine_for, refine_rays, RefineStats},
    ic::View,
    pt::{self, Budget, Progress, PtContext, PtStats, RenderOutput, Sums, Window},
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
    /// the progressive render's images, one per cycle (empty for a refinement before the final render)
    pub images: Vec<AnytimeImage>,
}

/// One image of the progressive render: when it was ready (seconds since the budget started), its samples per
/// pixel, the records' mean rays then, and the share of the image's cached vertices whose light was brought to
/// the cache of that moment (the rest are octree lookups, which keep the values they were traced with).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct AnytimeImage {
    pub seconds: f64,
    pub spp: u32,
    pub rays_per_record: f64,
    pub current_share: f64,
    /// the squared change of the image (mean over pixels and channels) that this cycle's refinement made
    /// (`ic::progressive::Recomposed::mean_sq_change`: about the records' noise left in the image), 0 without one
    pub cache_change: f64,
    /// the variance of the image's pixel means (mean over pixels and channels): the final render's noise
    pub render_variance: f64,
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
    /// the progressive render refines while a generation removes more of the image's squared error per second
    /// than rendering does (`anytime.balanced`); else refinement takes `share` of every cycle
    pub balanced: bool,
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
    let t0 = std::time::Instant::now();
    let mut st =
        ImproveStats { densify: densify_for(dev, ctx, view, bp, cache, plan, progress)?, ..Default::default() };
    let left = plan.seconds - t0.elapsed().as_secs_f64();
    st.refine =
        with_backend(dev, ctx, |b| refine_for(cache, b, left, plan.seconds_per_ray, refine::REFINE_FOCUS, progress))?;
    st.seconds = t0.elapsed().as_secs_f64();
    Ok(st)
}

/// `improve_cache`'s densification: κ × √2 steps while one more is predicted to fit (see there).
fn densify_for(
    dev: Device,
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    cache: &mut IrradianceCache,
    plan: &TimePlan,
    progress: &dyn Progress,
) -> Result<Vec<DensifyStep>> {
    let TimePlan { seconds, build_seconds, densify_share, seconds_per_ray } = *plan;
    let t0 = std::time::Instant::now();
    let mut steps = Vec::new();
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
            steps.push(DensifyStep {
                kappa,
                records_added: ds.records,
                passes: ds.passes.len(),
                seconds: ds.seconds_total,
            });
            predicted = 2.0 * ds.seconds_total;
            k += 1;
        }
        Ok(())
    })?;
    Ok(steps)
}

/// The progressive render's cycles for `r` seconds: r/2^J, r/2^J, r/2^(J−1), …, r/2 (J + 1 cycles summing to r,
/// each twice the one before but the first two), the shortest at least ~0.25 s, J at most 6; one cycle of r when
/// r is shorter than 0.5 s.
pub fn cycle_lengths(r: f64) -> Vec<f64> {
    let j = ((r / 0.25).max(1.0).log2().floor() as i32).clamp(0, 6);
    (0..=j).map(|c| r / 2f64.powi(j - c.max(1) + 1)).collect()
}

/// Whether a render with this plan runs progressively (`anytime_render`): `anytime.progressive` asked for it, a
/// time budget, refinement on, and a final render whose camera samples reuse `ic/primary` (what recomposition
/// needs; a final gather reads no primary hit).
pub fn runs_progressive(progressive: bool, plan: &ImprovePlan, cache: &IrradianceCache, fp: FinalParams) -> bool {
    progressive
        && plan.share > 0.0
        && matches!(plan.budget, Budget::Time { .. })
        && cache.params.gather == 0
        && fp.primary
        && !cache.records.is_empty()
}

/// The fewest rays per record of a progressive render's refinement generation.
pub const MIN_GENERATION_RAYS: u32 = 256;

/// What the progressive render is given: the view, the build's parameters (densification runs its passes), the
/// final render's settings and the time plan (`plan.budget` a time budget).
#[derive(Clone, Copy)]
pub struct AnytimeJob<'a> {
    pub view: View<'a>,
    pub bp: &'a BuildParams,
    pub fp: FinalParams,
    pub plan: ImprovePlan,
}

/// The progressive IC final render under a time budget (`anytime.progressive`): cycles that each refine the
/// records by one generation and add passes of camera samples, the earlier samples brought to the refined cache
/// (`ic::progressive`); the first cycle renders only, and the densification that `improve_cache` plans comes
/// after it, so the first image comes soon after the build. The cycles double in length (the first two equal), so the images after each come at about 1×, 2×, 4×, … the first's time; refinement
/// takes `plan.share` of each cycle after the first. `on_image` sees the image after each cycle (the seconds since
/// `plan.started`, the cycle, the image; its own time is left out of the budget's clock), and the last one is
/// returned.
pub fn anytime_render(
    dev: Device,
    ctx: &PtContext,
    cache: &mut IrradianceCache,
    job: &AnytimeJob,
    on_image: &mut dyn FnMut(f64, usize, &RenderOutput),
    progress: &dyn Progress,
) -> Result<(RenderOutput, ImproveStats)> {
    let AnytimeJob { view, bp, fp, ref plan } = *job;
    let Budget::Time { seconds, max_spp } = plan.budget else { bail!("the progressive render takes a time budget") };
    let started = plan.started;
    // the budget's clock, less the time `on_image` takes (an audit scoring each image must not slow the render)
    let paused = std::cell::Cell::new(0.0f64);
    let elapsed = || started.elapsed().as_secs_f64() - paused.get();
    let t_improve = std::time::Instant::now();
    let mut st = ImproveStats::default();
    // densification as improve_cache plans it, after the first image (its refinement is the cycles')
    let left = seconds - elapsed();
    let densify_plan = (plan.share > 0.0 && left > 0.0 && !cache.records.is_empty()).then_some(TimePlan {
        seconds: plan.share as f64 * left,
        build_seconds: plan.build_seconds,
        densify_share: plan.densify_share as f64,
        seconds_per_ray: plan.seconds_per_ray,
    });
    let mut densify_seconds = 0.0;
    let (w, h) = (view.width, view.height);
    let mut sums = Sums::new(w, h, Window::full(w, h));
    let mut per_ray = plan.seconds_per_ray.filter(|c| *c > 0.0 && c.is_finite());
    // (a generation has a fixed cost, ~0.15 s on Sponza at 256 px: none smaller than 256 rays)
    let min_rays = (2 * cache.params.group_rays).max(MIN_GENERATION_RAYS).next_power_of_two();
    let mut n_rec = cache.records.len() as f64;
    // cycles: lengths r/2^J, r/2^J, r/2^(J−1), …, r/2 of the time r left, the shortest about 0.25 s
    let r = (seconds - elapsed()).max(0.0);
    let lengths = cycle_lengths(r);
    let cycles = lengths.len() as u32 - 1;
    let mut deadline = seconds - r;
    let (mut state, mut primary) = FinalState::new(dev, ctx, cache, view, fp)?;
    let mut baked = primary.clone();
    let mut spp = 0u32;
    let mut batch = 1u32;
    let mut g = 1u32;
    let mut seconds_primary = 0.0;
    // the records' noise left in the image (`recompose`'s measure, scaled), and the final render's variance
    let mut cache_mse = None;
    let mut render_variance = f64::INFINITY;
    for cycle in 0..=cycles {
        let mut cache_change = 0.0;
        let len = lengths[cycle as usize];
        deadline += len;
        if let (1, Some(tp)) = (cycle, densify_plan.as_ref()) {
            let td = std::time::Instant::now();
            st.densify = densify_for(dev, ctx, view, bp, cache, tp, progress)?;
            densify_seconds = td.elapsed().as_secs_f64();
            if !st.densify.is_empty() {
                // new records and narrower supports: the first image's samples brought to them
                let tp = std::time::Instant::now();
                (state, primary, _) = FinalState::refresh(dev, ctx, cache, (view, fp), &mut sums, &mut baked)?;
                seconds_primary += tp.elapsed().as_secs_f64();
            }
        }
        if cycle > 0 && plan.share > 0.0 && !cache.records.is_empty() {
            // one generation, as many rays as the records hold (or fewer, down to min_rays), so that refinement
            // has had its share of the cycles' time by this cycle's end (a cycle too short for a generation leaves
            // its share to the next)
            let allow = plan.share as f64 * (deadline - (seconds - r)) - st.refine.seconds - densify_seconds;
            let mut rays = (refine::mean_samples(cache) as u32).max(min_rays).next_power_of_two();
            if let Some(c) = per_ray {
                while rays > min_rays && c * rays as f64 * n_rec > allow {
                    rays /= 2;
                }
            }
            n_rec = cache.records.len() as f64;
            let n_before = refine::mean_samples(cache);
            let go = match (plan.balanced, cache_mse, per_ray) {
                // by the error each would remove per second: the generation takes the records' noise in the image
                // from m to m·N/(N + rays); rendering as long as the final render has so far halves its variance
                (true, Some(m), Some(c)) => {
                    let gain_refine = m * rays as f64 / (n_before + rays as f64) / (c * rays as f64 * n_rec);
                    let gain_render = 0.5 * render_variance / sums.seconds.max(1e-6);
                    gain_refine > gain_render
                }
                // the first generation measures m
                (true, None, _) => true,
                _ => per_ray.is_none_or(|c| c * rays as f64 * n_rec <= 1.25 * allow),
            };
            if go {
                progress.start(1, &format!("ic: refine {g} (+{rays} rays), cycle {} of {}", cycle + 1, cycles + 1));
                let gs = with_backend(dev, ctx, |b| {
                    refine::refine_generation_focused(cache, b, g, rays, refine::REFINE_FOCUS)
                })?;
                progress.finish();
                per_ray = Some(gs.seconds / (gs.rays_per_record as f64 * gs.records as f64).max(1.0));
                st.refine.rays_hemisphere += gs.rays_per_record as u64 * gs.records as u64;
                st.refine.seconds += gs.seconds;
                st.refine.generations.push(gs);
                g += 1;
                let tp = std::time::Instant::now();
                let recomposed;
                (state, primary, recomposed) = FinalState::refresh(dev, ctx, cache, (view, fp), &mut sums, &mut baked)?;
                cache_change = recomposed.mean_sq_change;
                // the change of a merge of a rays into N − a has a/(N − a) of the merged estimate's variance
                let (n_after, a) = (refine::mean_samples(cache), rays as f64);
                cache_mse = Some(cache_change * (n_after - a).max(0.0) / a);
                seconds_primary += tp.elapsed().as_secs_f64();
            }
        }
        // passes of camera samples until the cycle's deadline (each twice the last while they are short)
        // the bar counts the cycle's milliseconds; its name says which image comes next and how old the last one is
        let (cycle_start, ms) = (elapsed(), ((deadline - elapsed()).max(0.0) * 1000.0) as u64);
        let age =
            if st.images.is_empty() { String::new() } else { format!(", image {} of {spp} spp", st.images.len()) };
        progress.start(ms.max(1), &format!("ic final render, cycle {} of {}{age}", cycle + 1, cycles + 1));
        loop {
            let tp = std::time::Instant::now();
            let s1 = (spp + batch).min(max_spp.max(1));
            state.pass(ctx, (cache, fp), view, &primary, &mut sums, (spp, s1))?;
            spp = s1;
            let pass = tp.elapsed().as_secs_f64();
            let into = elapsed() - cycle_start;
            progress.advance(((into * 1000.0) as u64).saturating_sub(((into - pass).max(0.0) * 1000.0) as u64));
            if spp >= max_spp || elapsed() + 0.5 * pass >= deadline || irrcache_reference::files::interrupted() {
                break;
            }
            if pass < 0.1 {
                batch *= 2;
            }
        }
        progress.finish();
        let mut out = sums.output();
        out.stats.seconds_primary = seconds_primary;
        let cached = (out.stats.ic_reused + out.stats.ic_lookups - out.stats.ic_misses).max(1) as f64;
        st.images.push(AnytimeImage {
            seconds: elapsed(),
            spp,
            rays_per_record: refine::mean_samples(cache),
            current_share: out.stats.ic_reused as f64 / cached,
            cache_change,
            render_variance: out.variance.data.iter().map(|v| v.element_sum() as f64 / 3.0).sum::<f64>()
                / out.variance.data.len().max(1) as f64,
        });
        render_variance = st.images.last().map_or(f64::INFINITY, |i| i.render_variance);
        let tc = std::time::Instant::now();
        on_image(elapsed(), cycle as usize, &out);
        paused.set(paused.get() + tc.elapsed().as_secs_f64());
        if spp >= max_spp || irrcache_reference::files::interrupted() {
            break;
        }
    }
    st.refine.mean_samples_per_record = refine::mean_samples(cache);
    st.seconds = t_improve.elapsed().as_secs_f64() - paused.get() - sums.seconds - seconds_primary;
    let mut out = sums.output();
    out.stats.seconds_primary = seconds_primary;
    out.stats.seconds_render += seconds_primary;
    Ok((out, st))
}

/// The progressive render's device state: on the GPU the cache and its `ic/primary` stay on the device between
/// passes (uploaded again after each refinement).
enum FinalState<'a> {
    Cpu,
    Gpu {
        ctx: &'a GpuContext,
        scene: &'a GpuScene,
        // (boxed: the CPU variant carries nothing)
        cache: Box<stages::GpuCache>,
        primary: Option<irrcache_gpu::wgpu::Buffer>,
    },
}

impl<'a> FinalState<'a> {
    /// The state for `cache` on `dev`, and the cache at every pixel centre's primary hit (`ic/primary`; empty
    /// where the final render does not reuse it), read back for `ic::progressive::recompose`.
    fn new(
        dev: Device<'a>,
        ctx: &PtContext,
        cache: &IrradianceCache,
        view: View,
        fp: FinalParams,
    ) -> Result<(FinalState<'a>, Vec<PrimaryIrradiance>)> {
        let use_primary = fp.primary && cache.params.gather == 0;
        let (cam, w, h) = (view.cam, view.width, view.height);
        Ok(match dev {
            Device::Cpu => {
                let p = if use_primary { primary_irradiance(ctx, cache, cam, w, h) } else { vec![] };
                (FinalState::Cpu, p)
            }
            Device::Gpu { ctx: g, scene } => {
                let gc = stages::GpuCache::upload(g, Some(cache))?;
                let (buf, p) = if use_primary {
                    let b = stages::ic_primary(g, scene, &gc, cam, w, h)?;
                    let p: Vec<PrimaryIrradiance> = g.read(&b, (w * h) as usize)?;
                    (Some(b), p)
                } else {
                    (None, vec![])
                };
                (FinalState::Gpu { ctx: g, scene, cache: Box::new(gc), primary: buf }, p)
            }
        })
    }

    /// After the cache changed (a refinement, a densification): the state and `ic/primary` for it, and the samples
    /// so far (traced with the interpolations `baked`) brought to it (`ic::progressive::recompose`).
    fn refresh(
        dev: Device<'a>,
        ctx: &PtContext,
        cache: &IrradianceCache,
        (view, fp): (View, FinalParams),
        sums: &mut Sums,
        baked: &mut [PrimaryIrradiance],
    ) -> Result<(FinalState<'a>, Vec<PrimaryIrradiance>, irrcache_reference::ic::progressive::Recomposed)> {
        let (state, primary) = FinalState::new(dev, ctx, cache, view, fp)?;
        let r = irrcache_reference::ic::progressive::recompose(&mut sums.acc, baked, &primary);
        Ok((state, primary, r))
    }

    /// Samples [s0, s1) of the IC final render added to `sums`.
    fn pass(
        &self,
        ctx: &PtContext,
        fin: (&IrradianceCache, FinalParams),
        view: View,
        primary: &[PrimaryIrradiance],
        sums: &mut Sums,
        range: (u32, u32),
    ) -> Result<()> {
        let (cache, fp) = fin;
        match self {
            FinalState::Cpu => final_pass(ctx, cache, fp, view.cam, primary, sums, range),
            FinalState::Gpu { ctx: g, scene, cache: gc, primary: buf } => {
                let t = std::time::Instant::now();
                let gf = stages::GpuFinal {
                    cache: gc,
                    primary: buf.as_ref(),
                    light_samples: scene.cached_light_samples(fp.light_samples, cache.params.cache_environment),
                    gather: cache.params.gather,
                };
                stages::pt_pass(g, scene, Some(&gf), view, &ctx.params, range)?.add_to(sums);
                sums.seconds += t.elapsed().as_secs_f64();
            }
        }
        Ok(())
    }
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
    let ImprovePlan { budget, started, share, densify_share, build_seconds, seconds_per_ray, .. } = *plan;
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
            Ok(Some(ImproveStats { seconds: refine.seconds, densify: vec![], refine, images: vec![] }))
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

#[cfg(test)]
mod tests {
    use super::cycle_lengths;

    #[test]
    fn cycles_double_and_sum_to_the_time_left() {
        for r in [0.0, 0.1, 0.49, 0.5, 1.0, 3.7, 13.0, 1000.0] {
            let l = cycle_lengths(r);
            assert!(!l.is_empty() && l.len() <= 7, "{r}: {l:?}");
            assert!((l.iter().sum::<f64>() - r).abs() <= 1e-9 * r.max(1.0), "{r}: {l:?} sums to r");
            if l.len() > 1 {
                assert_eq!(l[0], l[1], "{r}: the first two cycles are equal");
                assert!(l.windows(2).skip(1).all(|p| (p[1] - 2.0 * p[0]).abs() < 1e-9 * r), "{r}: {l:?} doubles");
                assert!(l[0] >= 0.25 || l.len() == 7, "{r}: the shortest cycle is at least 0.25 s: {l:?}");
            }
        }
        assert_eq!(cycle_lengths(0.3), vec![0.3], "under 0.5 s: one cycle");
        assert_eq!(cycle_lengths(13.0).len(), 6);
    }
}
