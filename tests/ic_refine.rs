//! The anytime cache (`ic/refine`, `build::densify_with`): refining records keeps their expectation and cuts their
//! error as the rays grow (against a 16k-ray evaluation of the same records), a refined cache still loads, the
//! result does not depend on threads; densification raises κ, adds records and keeps every lookup's support valid.
mod common;
use irrcache::reference::{
    accel::{self, CasterKind},
    ic::{
        backend::CpuBackend,
        build::{create_ic, densify_with, BuildParams, Densify},
        evaluate::{evaluate, Content},
        refine::{refine_generation, refine_rays},
        IcParams, IcRecord, IrradianceCache, View,
    },
    lights::Lights,
    pt::{PtContext, PtParams},
    sampling::luminance,
};

fn cornell() -> (irrcache::reference::scene::Scene, Box<dyn accel::RayCaster>, Lights) {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = (accel::build(&s, CasterKind::default_kind()).unwrap(), Lights::new(&s));
    (s, c, l)
}

/// A quick build: 128-ray first rounds, at most `passes` passes.
fn small_build(passes: u32) -> BuildParams {
    let mut bp = BuildParams::default();
    bp.ic.initial_rays = 128;
    bp.max_passes = passes;
    bp
}

fn fixed(rays: u32) -> IcParams {
    IcParams { initial_rays: rays, max_round_rays: rays, accuracy: 0.0, seed: 7, ..Default::default() }
}

#[test]
fn refinement_keeps_the_mean_and_its_error_falls_with_the_rays() {
    let (s, c, l) = cornell();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let batch = common::cornell_records(&s, c.as_ref(), 24, 3);
    let mut truth = batch.clone();
    evaluate(&mut truth, 0, &ctx, &IcParams { seed: 99, ..fixed(16384) }, Content::Indirect, None);
    let mut records = batch.clone();
    evaluate(&mut records, 0, &ctx, &fixed(128), Content::Indirect, None);
    for r in &mut records {
        r.radius = 0.05;
        r.r_unclamped = 0.05;
    }
    let mut cache = IrradianceCache { records, params: fixed(128), ..Default::default() };
    let lum = |r: &IcRecord| luminance(r.irradiance()) as f64;
    let rms = |v: &[IcRecord]| {
        (v.iter().zip(&truth).map(|(a, t)| ((lum(a) - lum(t)) / lum(t)).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let mean_ratio = |v: &[IcRecord]| v.iter().map(lum).sum::<f64>() / truth.iter().map(lum).sum::<f64>();
    let e0 = rms(&cache.records);
    let radii: Vec<f32> = cache.records.iter().map(|r| r.radius).collect();
    // 128 → 1024 rays: three generations of 128, 256, 512 (doubling)
    let st = refine_rays(&mut cache, &CpuBackend(&ctx), 896, 1.0, &()).unwrap();
    assert_eq!(st.generations.iter().map(|g| g.rays_per_record).collect::<Vec<_>>(), vec![128, 256, 512]);
    assert!(cache.records.iter().all(|r| r.samples == 1024));
    let e1 = rms(&cache.records);
    eprintln!(
        "{} records: rms relative error {e0:.4} at 128 rays, {e1:.4} refined to 1024; mean ratio {:.4}",
        cache.records.len(),
        mean_ratio(&cache.records)
    );
    assert!(cache.records.len() > 100);
    // the Monte Carlo rate: √8 ≈ 2.8× less error (stratification within each set gives a little more)
    assert!(e1 < 0.5 * e0, "refinement must cut the records' error: {e0} -> {e1}");
    assert!(
        (mean_ratio(&cache.records) - 1.0).abs() < 0.01,
        "refinement must keep the mean: {}",
        mean_ratio(&cache.records)
    );
    assert_eq!(
        radii,
        cache.records.iter().map(|r| r.radius).collect::<Vec<_>>(),
        "refinement changes values, not supports"
    );
    // the gradient bound a cache file is checked against still holds
    for r in &cache.records {
        for ch in 0..3 {
            let g = r.grad_t[ch];
            assert!(
                (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt() * r.r_unclamped.max(r.radius)
                    <= r.e[ch] * 1.001 + 1e-6
            );
        }
    }
}

#[test]
fn refinement_does_not_depend_on_threads_and_a_refined_cache_loads() {
    let (s, c, l) = cornell();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let bp = small_build(2);
    let (base, _, _) = create_ic(&ctx, View::new(&cam, 24, 24), &bp, None, &());
    let run = |threads: usize| {
        let mut cc = base.clone();
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| refine_generation(&mut cc, &CpuBackend(&ctx), 1, 128).unwrap());
        cc
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.records, b.records);
    assert!(a.records.iter().zip(&base.records).all(|(x, y)| x.samples == y.samples + 128));
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("refined.icache");
    irrcache::reference::ic::file::save(&f, &a, s.hash).unwrap();
    let back = irrcache::reference::ic::file::load(&f, s.hash).unwrap();
    assert_eq!(back.records, a.records);
}

#[test]
fn densification_narrows_the_supports_and_fills_them() {
    let (s, c, l) = cornell();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let mut bp = small_build(4);
    // a 32² build: the full-size pass rule (100 new records a pass) would stop every pass at once
    bp.min_candidates = 1;
    let view = View::new(&cam, 32, 32);
    let mut dense = bp.clone();
    dense.max_passes = 16;
    let (mut cache, g, _) = create_ic(&ctx, view, &bp, None, &());
    let n0 = cache.records.len();
    let hits = |cache: &IrradianceCache| {
        g.pixels.iter().filter(|p| p.hit()).filter(|p| cache.lookup(p.p(), p.n()).hit(&cache.params)).count()
    };
    let before = hits(&cache);
    let st =
        densify_with(&ctx, view, &dense, &mut cache, Densify { kappa: 2.0, pass_base: 1000 }, &(), &CpuBackend(&ctx))
            .unwrap();
    eprintln!("densify passes: {:?}", st.passes.iter().map(|p| p.candidates).collect::<Vec<_>>());
    assert_eq!(cache.params.kappa, 2.0);
    assert!(st.records > 0 && cache.records.len() == n0 + st.records, "{n0} records, {} added", st.records);
    // the octree is the one of κ 2: a brute-force lookup at κ 2 over all records agrees with it
    let brute = |p: irrcache::reference::glam::Vec3, n: irrcache::reference::glam::Vec3| {
        cache
            .records
            .iter()
            .map(|r| irrcache::reference::ic::interpolate::weight(r, p, n, 2.0))
            .filter(|w| *w > 0.0)
            .sum::<f32>()
    };
    for px in g.pixels.iter().filter(|p| p.hit()).step_by(7) {
        let w = brute(px.p(), px.n());
        assert!(
            (cache.lookup(px.p(), px.n()).wsum - w).abs() <= 1e-4 * w.max(1.0),
            "octree lookup {} vs brute force {w}",
            cache.lookup(px.p(), px.n()).wsum
        );
    }
    // the passes refill what the narrower supports left: most pixels covered again
    let after = hits(&cache);
    eprintln!("{n0} records → {}; {before} → {after} pixels covered", cache.records.len());
    assert!(after * 100 >= before * 95, "{before} → {after} covered pixels");
}

#[test]
fn a_build_under_a_deadline_stops_its_passes() {
    let (s, c, l) = cornell();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let mut bp = small_build(8);
    bp.min_candidates = 1;
    let view = View::new(&cam, 32, 32);
    let (_, _, free) = create_ic(&ctx, view, &bp, None, &());
    assert!(free.passes.len() > 2 && !free.stopped_by_deadline, "{} passes", free.passes.len());
    // a deadline already past: the first pass and one more (the one that tells how long a pass takes), then stop
    let (cache, _, st) = create_ic(&ctx, view, &BuildParams { max_seconds: Some(0.0), ..bp }, None, &());
    assert!(st.stopped_by_deadline && st.passes.len() == 2, "{} passes", st.passes.len());
    assert!(!cache.records.is_empty());
}

/// The progressive render (`ic::progressive`): samples traced with a cache, then brought to the cache a
/// refinement made, equal samples traced with the refined cache from the start, wherever their cached light came
/// from the pixel's `ic/primary` interpolation (the pixels whose samples made no octree lookup: exactly, up to
/// float rounding); without the recomposition they keep the first cache's error.
#[test]
fn progressive_passes_equal_a_render_with_the_refined_cache() {
    use irrcache::reference::{
        ic::primary::{final_pass, primary_irradiance, FinalParams},
        ic::progressive::recompose,
        pt::{Sums, Window},
    };
    let (s, c, l) = cornell();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let (w, h) = (32, 32);
    let n = (w * h) as usize;
    let (mut cache, _, _) = create_ic(&ctx, View::new(&cam, w, h), &small_build(3), None, &());
    let fp = FinalParams::default();
    let before = primary_irradiance(&ctx, &cache, &cam, w, h);
    let mut prog = Sums::new(w, h, Window::full(w, h));
    final_pass(&ctx, &cache, fp, &cam, &before, &mut prog, (0, 8));
    let first = prog.acc.clone();
    refine_generation(&mut cache, &CpuBackend(&ctx), 1, 256).unwrap();
    let after = primary_irradiance(&ctx, &cache, &cam, w, h);
    let mut baked = before.clone();
    let moved = recompose(&mut prog.acc, &mut baked, &after).moved;
    let mut stale = first.clone();
    final_pass(&ctx, &cache, fp, &cam, &after, &mut prog, (8, 16));
    let mut rest = Sums::new(w, h, Window::full(w, h));
    final_pass(&ctx, &cache, fp, &cam, &after, &mut rest, (8, 16));
    for (a, r) in stale.iter_mut().zip(&rest.acc) {
        a.sum += r.sum;
    }
    let mut fresh = Sums::new(w, h, Window::full(w, h));
    final_pass(&ctx, &cache, fp, &cam, &after, &mut fresh, (0, 16));
    let (mut exact, mut err_prog, mut err_stale) = (0, 0.0f64, 0.0f64);
    for i in 0..n {
        let (p, f) = (&prog.acc[i], &fresh.acc[i]);
        assert_eq!((p.n, p.k, p.kd, p.lookups), (f.n, f.k, f.kd, f.lookups), "pixel {i}: the same paths");
        let scale = f.sum.max_element().max(1e-3);
        let d = (p.sum - f.sum).abs().max_element() / scale;
        if first[i].lookups == 0 {
            assert!(d < 1e-5, "pixel {i}: {:?} brought to the refined cache, {:?} traced with it", p.sum, f.sum);
            exact += 1;
        }
        err_prog += (p.sum - f.sum).abs().element_sum();
        err_stale += (stale[i].sum - f.sum).abs().element_sum();
    }
    eprintln!("progressive: {moved} pixels moved, {exact} of {n} without octree lookups, error {err_prog:.3e} recomposed vs {err_stale:.3e} stale");
    assert!(exact * 10 >= 7 * n && moved * 10 >= 7 * n, "{exact} exact, {moved} moved of {n}");
    assert!(err_prog * 10.0 < err_stale, "the recomposition removes most of the first cache's error");
}
