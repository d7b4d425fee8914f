//! Stage `ic/refine` (reference/src/ic/refine.rs; on the GPU through gpu/src/ic/evaluate.rs): a small Cornell box
//! cache refined by one generation on the CPU and on the GPU, from the same records on the same stream, with and
//! without path reuse. ≥ 95 % of records with E within 1e-3 relative and equal ray counts (the evaluation's rule:
//! f32 vs f64 sums), and both refinements changed the records (the stage is not a no-op).
use super::*;

#[test]
fn refinement_matches_the_cpu() {
    use irrcache::reference::{
        ic::{backend::CpuBackend, refine::refine_generation},
        pt::PtContext,
    };
    let Some(ctx) = gpu() else { return };
    let (s, c, l, _cam, base) = small_cache("cornell-box/cornell-box.gltf", None, 3, 16, 16);
    assert!(base.records.len() >= 8, "{} records", base.records.len());
    let pctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 3, ..Default::default() },
        cache: None,
    };
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    for reuse in [0u32, 4] {
        let mut start = base.clone();
        start.params.reuse_group = reuse;
        start.params.reuse_min_error = 0.0;
        let (mut cpu, mut gpu) = (start.clone(), start.clone());
        let cst = refine_generation(&mut cpu, &CpuBackend(&pctx), 1, 256).unwrap();
        let gst =
            refine_generation(&mut gpu, &irrcache_gpu::ic::build::GpuBackend::new(&ctx, &pctx, &gs), 1, 256).unwrap();
        assert_eq!((cst.records, cst.rays_per_record), (gst.records, gst.rays_per_record));
        assert_eq!(cst.reuse_chunks, (reuse > 1) as usize, "reuse ran where asked");
        assert_eq!(cst.reuse_chunks, gst.reuse_chunks);
        let changed = |r: &irrcache::reference::ic::IrradianceCache| {
            r.records.iter().zip(&start.records).filter(|(a, b)| a.e != b.e && a.samples == b.samples + 256).count()
        };
        assert!(
            changed(&cpu) * 10 >= cpu.records.len() * 9 && changed(&gpu) * 10 >= gpu.records.len() * 9,
            "refinement left the records as they were"
        );
        let rel = |x: f32, y: f32| (x - y).abs() / x.abs().max(1e-6);
        let v = |r: &irrcache::reference::ic::IrradianceCache| {
            r.records.iter().map(|x| (x.e, x.samples, x.radius)).collect::<Vec<_>>()
        };
        common::check_stage(
            Stage::Refine,
            &format!("reuse-{reuse}"),
            &v(&cpu),
            &v(&gpu),
            cpu.records.len() / 20,
            |a, b| {
                (0..3).all(|k| rel(a.0[k], b.0[k]) <= 1e-3 || (a.0[k] - b.0[k]).abs() < 1e-5)
                    && a.1 == b.1
                    && a.2 == b.2
            },
        );
    }
}

/// Densification (`build::densify_with`: κ × 2, the coverage pass, the passes again) on the GPU backend against
/// the CPU's, from the same small cache: the same record count within 5 % (a float comparison may tip a selection,
/// as in the build: `pipeline.rs`), and the two caches interpolate the G-buffer alike (≥ 95 % of the pixels within
/// 2 % or both missing).
#[test]
fn densification_matches_the_cpu() {
    use irrcache::reference::{
        gbuffer::gbuffer,
        ic::{
            backend::CpuBackend,
            build::{densify_with, BuildParams, Densify},
        },
        pt::PtContext,
    };
    let Some(ctx) = gpu() else { return };
    let (s, c, l, cam, base) = small_cache("cornell-box/cornell-box.gltf", None, 3, 16, 16);
    let pctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 3, ..Default::default() },
        cache: None,
    };
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let mut bp = BuildParams { ic: base.params, ..BuildParams::default() };
    bp.max_passes = 2;
    bp.min_candidates = 1;
    let view = View::new(&cam, 16, 16);
    let (mut cpu, mut gpu_cache) = (base.clone(), base.clone());
    let cs = densify_with(&pctx, view, &bp, &mut cpu, Densify { kappa: 2.0, pass_base: 1000 }, &(), &CpuBackend(&pctx))
        .unwrap();
    let gst = densify_with(
        &pctx,
        view,
        &bp,
        &mut gpu_cache,
        Densify { kappa: 2.0, pass_base: 1000 },
        &(),
        &irrcache_gpu::ic::build::GpuBackend::new(&ctx, &pctx, &gs),
    )
    .unwrap();
    eprintln!(
        "densify: {} records → cpu {} (+{}), gpu {} (+{})",
        base.records.len(),
        cpu.records.len(),
        cs.records,
        gpu_cache.records.len(),
        gst.records
    );
    assert!(cs.records > 0, "the densification added no records");
    assert!((cpu.records.len() as f64 - gpu_cache.records.len() as f64).abs() <= 0.05 * cpu.records.len() as f64);
    assert_eq!((cpu.params.kappa, gpu_cache.params.kappa), (2.0, 2.0));
    let g = gbuffer(&s, c.as_ref(), &cam, 32, 32);
    let look = |cache: &irrcache::reference::ic::IrradianceCache| {
        g.pixels
            .iter()
            .filter(|p| p.hit())
            .map(|p| {
                let l = cache.lookup(p.p(), p.n());
                (irrcache::reference::sampling::luminance(l.e), l.hit(&cache.params))
            })
            .collect::<Vec<_>>()
    };
    common::check_stage(Stage::Refine, "densify", &look(&cpu), &look(&gpu_cache), g.pixels.len() / 20, |a, b| {
        (!a.1 && !b.1) || (a.1 == b.1 && (a.0 - b.0).abs() <= 0.02 * a.0.abs().max(1e-3))
    });
}
