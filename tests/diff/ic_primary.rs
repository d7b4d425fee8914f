//! Stage `ic/primary` (gpu/src/ic/primary.rs, shaders/ic/primary.wgsl) and the IC final render on the GPU: the
//! cache at each pixel's primary hit within 1e-4 (≤ 1 pixel may flip at a tie or the minimum weight); the final
//! render sample for sample against the CPU's (plain, with ic/primary and light samples, a cached glossy floor,
//! a cached sky); both fronts take one light sample for a lone sun.
use super::*;

#[test]
fn ic_primary_matches_the_cpu_pixel_for_pixel() {
    use irrcache::reference::{
        ic::primary::{primary_irradiance, PrimaryIrradiance},
        pt::PtContext,
    };
    let Some(ctx) = gpu() else { return };
    let (w, h) = (32, 32);
    let (s, c, l, cam, cache0) = small_cornell_cache(4, w, h);
    // both ways of extrapolating: rotational gradient only (no translational gradient to reuse) and the default,
    // with the translational extrapolation too (CacheInfo.gradients bit 1, scaled by CacheInfo.translational_scale)
    for trans in [false, true] {
        let mut cache = cache0.clone();
        cache.params.translational_extrapolation = trans;
        // an odd scale, so that a shader that drops or squares it differs from the CPU
        cache.params.translational_scale = 0.37;
        let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
        let cpu = primary_irradiance(&pctx, &cache, &cam, w, h);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
        let gb = stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap();
        let gpu: Vec<PrimaryIrradiance> = ctx.read(&gb, (w * h) as usize).unwrap();
        let rel = |a: &[f32], b: &[f32], scale: f32| {
            a.iter().zip(b).map(|(x, y)| (x - y).abs() / scale).fold(0.0f32, f32::max)
        };
        let bad = common::check_stage(Stage::Primary, &format!("translational-{trans}"), &cpu, &gpu, 1, |a, b| {
            let emax = a.e.iter().cloned().fold(1e-3f32, f32::max);
            let gmax = a.grad.iter().flat_map(|g| g[..3].iter()).fold(1e-3f32, |m, v| m.max(v.abs()));
            a.valid == b.valid
                && (a.prim == b.prim || a.valid == 0)
                && rel(&a.pos, &b.pos, 1.0) < 1e-4
                && rel(&a.normal, &b.normal, 1.0) < 1e-4
                && (a.footprint - b.footprint).abs() <= 1e-4 * a.footprint.max(1e-6)
                && rel(&a.e, &b.e, emax) < 1e-4
                && rel(&a.grad.concat(), &b.grad.concat(), gmax) < 1e-3
        });
        let valid = cpu.iter().filter(|p| p.valid == 1).count();
        let with_grad = cpu.iter().filter(|p| p.grad.iter().any(|g| g[..3].iter().any(|v| *v != 0.0))).count();
        eprintln!(
            "ic/primary (translational {trans}): {valid} of {} pixels valid, {with_grad} with a gradient, {bad} differ",
            w * h
        );
        // a pixel may differ only where a tie in the BVH or the minimum weight flips; the cache covers the box
        assert!(bad <= 1, "{bad} pixels differ (dump under target/diff/ic_primary)");
        assert!(valid * 10 >= 9 * (w * h) as usize, "only {valid} pixels valid");
        if trans {
            assert!(with_grad * 2 >= valid, "the translational gradient is carried: {with_grad} of {valid}");
        } else {
            assert_eq!(with_grad, 0, "no translational gradient without its extrapolation");
        }
    }
}

/// The IC final render on the GPU against the CPU at 1 spp with the same random numbers: plain (one lookup per
/// cached vertex, one light sample) and with ic/primary and 4 light samples.
fn final_render_both(primary: bool, light_samples: u32) {
    final_render_of("cornell-box/cornell-box.gltf", None, primary, light_samples);
}

fn final_render_of(file: &str, env: Option<[f32; 3]>, primary: bool, light_samples: u32) {
    use irrcache::reference::{
        ic::primary::{primary_irradiance, FinalCache},
        pt::{self, PtContext},
    };
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    let (s, c, l, cam, cache) = small_cache(file, env, 4, w, h);
    assert_eq!(cache.params.cache_environment, env.is_some());
    let params = PtParams { seed: 4, ..Default::default() };
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
    let pr = primary_irradiance(&pctx, &cache, &cam, w, h);
    let fc = FinalCache { cache: &cache, primary: primary.then_some(&pr[..]), light_samples, window: None };
    let cpu = pt::render(&PtContext { cache: Some(&fc), ..pctx }, &cam, w, h, Budget::Spp(1), &());
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let gp = if primary { Some(stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap()) } else { None };
    let fin = stages::GpuFinal { cache: &gc, primary: gp.as_ref(), light_samples, gather: cache.params.gather };
    let gpu = stages::pt_with_cache(&ctx, &gs, Some(&fin), View::new(&cam, w, h), &params, 1, None).unwrap();
    let close = cpu
        .image
        .data
        .iter()
        .zip(&gpu.image.data)
        .filter(|(a, b)| (**a - **b).abs().max_element() <= 1e-3 * a.max_element().max(1e-2))
        .count();
    eprintln!(
        "IC final render (primary {primary}, {light_samples} light samples): {close} of {} pixels within 1e-3; lookups cpu {} gpu {}, reused cpu {} gpu {}, misses cpu {} gpu {}, shadow rays cpu {} gpu {}",
        w * h, cpu.stats.ic_lookups, gpu.stats.ic_lookups, cpu.stats.ic_reused, gpu.stats.ic_reused, cpu.stats.ic_misses, gpu.stats.ic_misses, cpu.stats.rays_shadow, gpu.stats.rays_shadow
    );
    assert!(close * 100 >= 99 * (w * h) as usize, "only {close} of {} pixels agree", w * h);
    // a sample on the border of the reuse test may flip between reuse and lookup under float rounding
    assert!(
        (cpu.stats.ic_lookups as i64 - gpu.stats.ic_lookups as i64).abs() <= 2,
        "the same vertices look the cache up"
    );
    assert!(
        (cpu.stats.ic_reused as i64 - gpu.stats.ic_reused as i64).abs() <= 2,
        "the same vertices reuse the pixel's interpolation"
    );
    assert!((cpu.stats.ic_misses as i64 - gpu.stats.ic_misses as i64).abs() <= 2, "misses differ");
    assert!(
        (cpu.stats.rays_shadow as i64 - gpu.stats.rays_shadow as i64).abs() <= 2 * light_samples as i64,
        "shadow rays differ"
    );
    if primary {
        assert!(
            cpu.stats.ic_reused > 4 * cpu.stats.ic_lookups,
            "ic/primary serves most cached vertices (24 px: many edge pixels): {} reused, {} lookups",
            cpu.stats.ic_reused,
            cpu.stats.ic_lookups
        );
    } else {
        assert_eq!(cpu.stats.ic_reused, 0);
    }
}

#[test]
fn ic_final_render_matches_the_cpu_sample_for_sample() {
    final_render_both(false, 1);
}

#[test]
fn ic_final_render_with_primary_and_light_samples_matches_the_cpu() {
    final_render_both(true, 4);
}

#[test]
fn ic_final_render_with_a_cached_glossy_floor_matches_the_cpu() {
    // the floor (GGX α 0.09 over a diffuse base) is cached: its diffuse lobe reads the cache, its BSDF ray counts
    // emission with the whole BSDF and continues with the specular lobe's weight (pt.rs specular_beta)
    // (plain lookups: see the cached-sky case below)
    final_render_of("stability/glossy-floor.gltf", None, false, 1);
    // the teapot (roughness 0.5) under a cached white sky: the specular lobe's ray counts the sky
    final_render_of("teapot/utah-teapot.gltf", Some([1.0, 1.0, 1.0]), false, 1);
}

#[test]
fn ic_final_render_with_a_cached_sky_matches_the_cpu() {
    // the cache holds the sky's light: NEE at a cached vertex samples the sun only, its BSDF ray counts no sky
    // (plain lookups: whether a border sample reuses its pixel's interpolation flips under float rounding, which
    // the Cornell case covers; here 4 such flips on 24 px would change 9 pixels)
    final_render_of("stability/skylight.gltf", SKY, false, 1);
    final_render_of("stability/skylight.gltf", SKY, false, 4);
}

#[test]
fn the_final_render_fronts_take_one_light_sample_for_a_lone_sun_on_both_backends() {
    // Lights::cached_light_samples on the CPU front, GpuScene::cached_light_samples on the GPU's: with the sky
    // cached, 4 asked light samples at the skylight room's cached vertices are one shadow ray to the sun
    use irrcache::reference::ic::primary::{final_render, FinalParams};
    use irrcache::reference::pt::PtContext;
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    for env in [SKY, None] {
        let (s, c, l, cam, cache) = small_cache("stability/skylight.gltf", env, 4, w, h);
        let params = PtParams { seed: 4, ..Default::default() };
        let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let mut rays = vec![];
        for light_samples in [1, 4] {
            let fp = FinalParams { light_samples, primary: false };
            let cpu = final_render(&pctx, &cache, fp, View::new(&cam, w, h), Budget::Spp(1), &());
            let fin = stages::IcFinal { cache: &cache, params: fp };
            let gpu = stages::ic_final_render(&ctx, &gs, &fin, View::new(&cam, w, h), &params, 1, None).unwrap();
            let cached = cpu.stats.ic_reused + cpu.stats.ic_lookups - cpu.stats.ic_misses;
            eprintln!(
                "env {env:?}, {light_samples} asked: {cached} cached vertices, shadow rays cpu {} gpu {}",
                cpu.stats.rays_shadow, gpu.stats.rays_shadow
            );
            assert!(cached > (w * h / 2) as u64, "few cached vertices ({cached})");
            assert!((cpu.stats.rays_shadow as i64 - gpu.stats.rays_shadow as i64).abs() <= 2, "shadow rays differ");
            rays.push((cpu.stats.rays_shadow, gpu.stats.rays_shadow));
        }
        // with the sky cached (or absent) the sun is the only light NEE can pick: 4 asked are 1 taken, on both
        assert_eq!(rays[0], rays[1], "env {env:?}: 4 light samples of a lone sun cast more shadow rays than 1");
        assert!(rays[0].0 > 0, "the sun reaches some cached vertices");
    }
}

/// The final gather on the GPU (`IcParams::gather` = 1): the records evaluated one bounce deeper (`ic/evaluate`,
/// through a refinement generation on both backends) and the final render reading the cache at secondary
/// vertices, sample for sample against the CPU at 1 spp; the gather must change both (not a no-op).
#[test]
fn a_final_gather_matches_the_cpu() {
    use irrcache::reference::{
        ic::{backend::CpuBackend, primary::FinalCache, refine::refine_generation},
        pt::{self, PtContext},
    };
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    let (s, c, l, cam, mut cache) = small_cache("cornell-box/cornell-box.gltf", None, 5, w, h);
    let params = PtParams { seed: 5, ..Default::default() };
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let before = cache.records.clone();
    let mut paper = cache.clone();
    refine_generation(&mut paper, &CpuBackend(&pctx), 1, 256).unwrap();
    cache.params.gather = 1;
    let (mut cpu_c, mut gpu_c) = (cache.clone(), cache.clone());
    refine_generation(&mut cpu_c, &CpuBackend(&pctx), 1, 256).unwrap();
    refine_generation(&mut gpu_c, &irrcache_gpu::ic::build::GpuBackend::new(&ctx, &pctx, &gs), 1, 256).unwrap();
    let rel = |x: f32, y: f32| (x - y).abs() / x.abs().max(1e-6);
    let v =
        |r: &irrcache::reference::ic::IrradianceCache| r.records.iter().map(|x| (x.e, x.samples)).collect::<Vec<_>>();
    common::check_stage(Stage::Evaluate, "gather-1", &v(&cpu_c), &v(&gpu_c), cpu_c.records.len() / 20, |a, b| {
        (0..3).all(|k| rel(a.0[k], b.0[k]) <= 1e-3 || (a.0[k] - b.0[k]).abs() < 1e-5) && a.1 == b.1
    });
    // one bounce fewer in the records: dimmer than the paper's refinement of the same records on the same stream
    let lum = |r: &irrcache::reference::ic::IrradianceCache| {
        r.records.iter().map(|x| x.e.iter().sum::<f32>() as f64).sum::<f64>()
    };
    assert!(
        lum(&cpu_c) < 0.98 * lum(&paper),
        "gathered records {} against {} (records before: {})",
        lum(&cpu_c),
        lum(&paper),
        before.len()
    );
    let fc = FinalCache { cache: &cpu_c, primary: None, light_samples: 1, window: None };
    let cpu = pt::render(&PtContext { cache: Some(&fc), ..pctx }, &cam, w, h, Budget::Spp(1), &());
    let gc = stages::GpuCache::upload(&ctx, Some(&cpu_c)).unwrap();
    let fin = stages::GpuFinal { cache: &gc, primary: None, light_samples: 1, gather: 1 };
    let gpu = stages::pt_with_cache(&ctx, &gs, Some(&fin), View::new(&cam, w, h), &params, 1, None).unwrap();
    let close = cpu
        .image
        .data
        .iter()
        .zip(&gpu.image.data)
        .filter(|(a, b)| (**a - **b).abs().max_element() <= 1e-3 * a.max_element().max(1e-2))
        .count();
    eprintln!(
        "gathered final render: {close} of {} pixels within 1e-3; lookups cpu {} gpu {}, misses cpu {} gpu {}",
        w * h,
        cpu.stats.ic_lookups,
        gpu.stats.ic_lookups,
        cpu.stats.ic_misses,
        gpu.stats.ic_misses
    );
    assert!(close * 100 >= 99 * (w * h) as usize, "only {close} of {} pixels agree", w * h);
    assert!(
        (cpu.stats.ic_lookups as i64 - gpu.stats.ic_lookups as i64).abs() <= 2,
        "the same vertices look the cache up"
    );
    // lookups at secondary vertices only: at most one per camera path, and none served by ic/primary
    assert!(
        cpu.stats.ic_lookups > 0
            && cpu.stats.ic_lookups <= (w * h) as u64
            && cpu.stats.ic_reused == 0
            && gpu.stats.ic_reused == 0,
        "{} lookups",
        cpu.stats.ic_lookups
    );
}

/// One pass of the progressive render (`ic::progressive`) on the GPU against the CPU's: per pixel the sums, the
/// deferred part (Σk and Σ k_c·offset, within 1e-3 of their scale) and the lookups, samples [3, 5) of the same
/// streams; then both brought to a refined cache by the CPU's `recompose` from their own `ic/primary`.
#[test]
fn a_progressive_pass_and_its_deferred_sums_match_the_cpu() {
    use irrcache::reference::{
        ic::backend::CpuBackend,
        ic::primary::{final_pass, primary_irradiance, FinalParams, PrimaryIrradiance},
        ic::progressive::recompose,
        ic::refine::refine_generation,
        pt::{Accum, PtContext, Sums, Window},
    };
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    let n = (w * h) as usize;
    let (s, c, l, cam, mut cache) = small_cornell_cache(4, w, h);
    let params = PtParams { seed: 4, ..Default::default() };
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
    let fp = FinalParams::default();
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let gpu_pass = |cache: &irrcache::reference::ic::IrradianceCache, sums: &mut Sums| -> Vec<PrimaryIrradiance> {
        let gc = stages::GpuCache::upload(&ctx, Some(cache)).unwrap();
        let gp = stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap();
        let light_samples = gs.cached_light_samples(fp.light_samples, cache.params.cache_environment);
        let fin = stages::GpuFinal { cache: &gc, primary: Some(&gp), light_samples, gather: cache.params.gather };
        // (the pipeline's own way of adding a GPU pass to the host's sums)
        stages::pt_pass(&ctx, &gs, Some(&fin), View::new(&cam, w, h), &params, (3, 5)).unwrap().add_to(sums);
        ctx.read(&gp, n).unwrap()
    };
    let cpu_pass = |cache: &irrcache::reference::ic::IrradianceCache, sums: &mut Sums| -> Vec<PrimaryIrradiance> {
        let p = primary_irradiance(&pctx, cache, &cam, w, h);
        final_pass(&pctx, cache, fp, &cam, &p, sums, (3, 5));
        p
    };
    // per pixel: Σ L (3), n, Σk (3), Σ k_c·offset (9), lookups
    let flat = |s: &Sums| -> Vec<Vec<f64>> {
        s.acc
            .iter()
            .map(|a: &Accum| {
                let mut v = a.sum.to_array().to_vec();
                v.push(a.n as f64);
                v.extend(a.k.to_array());
                a.kd.iter().for_each(|d| v.extend(d.to_array()));
                v.push(a.lookups as f64);
                v
            })
            .collect()
    };
    let close = |a: &Vec<f64>, b: &Vec<f64>| {
        let near = |r: std::ops::Range<usize>, scale: f64| {
            r.into_iter().all(|i| (a[i] - b[i]).abs() <= 1e-3 * scale.max(1e-3))
        };
        let ks = a[4..7].iter().cloned().fold(0.0, f64::max);
        a[3] == b[3]
            && near(0..3, a[..3].iter().cloned().fold(0.0, f64::max))
            && near(4..7, ks)
            && near(7..16, ks * 0.05)
            && (a[16] - b[16]).abs() <= 1.0
    };
    let (mut cs, mut gsum) = (Sums::new(w, h, Window::full(w, h)), Sums::new(w, h, Window::full(w, h)));
    let (mut cp, mut gp) = (cpu_pass(&cache, &mut cs), gpu_pass(&cache, &mut gsum));
    let deferred = cs.acc.iter().filter(|a| a.k != glam::DVec3::ZERO).count();
    assert!(deferred * 10 >= 8 * n, "most pixels reuse their interpolation: {deferred} of {n}");
    // a sample on the border of the reuse test may flip between reuse and lookup under float rounding
    let bad = common::check_stage(Stage::Primary, "progressive-pass", &flat(&cs), &flat(&gsum), n / 50, close);
    eprintln!("progressive pass: {bad} of {n} pixels differ, {deferred} with a deferred part");
    // refined, each side's samples brought to the new cache from its own ic/primary
    refine_generation(&mut cache, &CpuBackend(&pctx), 1, 128).unwrap();
    let cp2 = primary_irradiance(&pctx, &cache, &cam, w, h);
    let gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let gp2: Vec<PrimaryIrradiance> = ctx.read(&stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap(), n).unwrap();
    let moved = (recompose(&mut cs.acc, &mut cp, &cp2).moved, recompose(&mut gsum.acc, &mut gp, &gp2).moved);
    assert!(moved.0 * 10 >= 8 * n && moved.0.abs_diff(moved.1) <= n / 50, "pixels moved: {moved:?}");
    common::check_stage(Stage::Primary, "progressive-recomposed", &flat(&cs), &flat(&gsum), n / 50, close);
}
