//! Stage `ic/evaluate` (gpu/src/ic/evaluate.rs, shaders/ic/evaluate.wgsl): ≥ 95 % of records with E, HMD and radius
//! within 1e-3 relative and equal sample counts; active records per round within 2 (f32 vs f64 sums at the
//! threshold); a device that cuts invocations short is caught.
use super::*;

/// Records at every `step`-th hit pixel of a `px`² G-buffer of the Cornell box, evaluated on the CPU and on the GPU
/// (with a given work split, or the device's default).
fn evaluate_both(
    ctx: &irrcache_gpu::GpuContext,
    px: u32,
    step: usize,
    params: &irrcache::reference::ic::IcParams,
    tuning: Option<stages::EvalTuning>,
    floor: Option<f64>,
) -> (
    Vec<irrcache::reference::ic::IcRecord>,
    irrcache::reference::ic::evaluate::EvalStats,
    Vec<irrcache::reference::ic::IcRecord>,
    stages::GpuEvalStats,
) {
    evaluate_both_of(
        ctx,
        RecordsAt { file: "cornell-box/cornell-box.gltf", env: None, px, step },
        params,
        tuning,
        floor,
    )
}

/// Where a test's records lie: at every `step`-th hit pixel of a `px`² G-buffer of a fixture.
#[derive(Clone, Copy)]
pub(crate) struct RecordsAt<'a> {
    /// the fixture, under fixtures/
    pub file: &'a str,
    /// its constant environment, where given (`fixture_scene`)
    pub env: Option<[f32; 3]>,
    /// the G-buffer's side in pixels
    pub px: u32,
    /// one record per `step` hit pixels
    pub step: usize,
}

pub(crate) fn evaluate_both_of(
    ctx: &irrcache_gpu::GpuContext,
    at: RecordsAt,
    params: &irrcache::reference::ic::IcParams,
    tuning: Option<stages::EvalTuning>,
    floor: Option<f64>,
) -> (
    Vec<irrcache::reference::ic::IcRecord>,
    irrcache::reference::ic::evaluate::EvalStats,
    Vec<irrcache::reference::ic::IcRecord>,
    stages::GpuEvalStats,
) {
    use irrcache::reference::{
        ic::{
            evaluate::{evaluate, Content},
            IcRecord,
        },
        pt::PtContext,
    };
    let RecordsAt { file, env, px, step } = at;
    let (s, c, l, cam) = fixture_scene(file, env);
    let g = gbuffer(&s, c.as_ref(), &cam, px, px);
    let batch: Vec<IcRecord> =
        g.pixels.iter().filter(|p| p.hit()).step_by(step).map(|p| IcRecord::new(p.p(), p.n(), 0.01, 0.2)).collect();
    let pt_params = PtParams::default();
    let mut cpu = batch.clone();
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: pt_params, cache: None };
    let cst = evaluate(&mut cpu, 100, &pctx, params, Content::Indirect, floor);
    let gs = GpuScene::upload(ctx, &s).unwrap();
    let mut gpu = batch;
    let input = stages::EvalInput {
        first_id: 100,
        params,
        pt: &pt_params,
        scene_radius: l.scene_radius,
        content: Content::Indirect,
        floor,
    };
    let st = match tuning {
        Some(t) => stages::ic_evaluate_tuned(ctx, &gs, &mut gpu, &input, t),
        None => stages::ic_evaluate(ctx, &gs, &mut gpu, &input),
    };
    (cpu, cst, gpu, st.unwrap())
}

#[test]
fn ic_record_evaluation_matches_the_cpu() {
    use irrcache::reference::ic::{IcParams, IcRecord};
    let Some(ctx) = gpu() else { return };
    let params = IcParams { initial_rays: 256, max_round_rays: 4096, accuracy: 0.02, ..Default::default() };
    // the device's split, one cell per chunk (a real GPU's split for small batches), and a given error floor
    // (a later batch of the build: 4× the floor the first case derived)
    let mut derived = None;
    for (tuning, factor) in
        [(None, None), (Some(stages::EvalTuning { slice: 32, invocations: 1 << 18 }), None), (None, Some(4.0))]
    {
        let floor = factor.map(|f: f64| f * derived.expect("the first case derives the floor"));
        let (cpu, cst, gpu, st) = evaluate_both(&ctx, 12, 3, &params, tuning, floor);
        // the first round's sums set the same floor on both (f32 vs f64 sums)
        assert!(
            cst.floor > 0.0 && (cst.floor - st.floor).abs() <= 1e-5 * cst.floor,
            "error floor: cpu {} gpu {}",
            cst.floor,
            st.floor
        );
        if let Some(f) = floor {
            assert_eq!(cst.floor, f, "a given floor is used as given");
        }
        derived.get_or_insert(cst.floor);
        if tuning.is_some() {
            assert!(st.chunks_per_record.iter().all(|&c| c == 512), "{:?}", st.chunks_per_record);
        }
        assert!(st.rounds >= 2, "the test must exercise the active list ({} rounds)", st.rounds);
        // the active list compacted on the GPU: the same records stay active round by round (f32 vs f64 sums may flip
        // a record whose error sits at the threshold: at most 2 per round)
        let cpu_active: Vec<u32> = cst.rounds.iter().map(|r| r.active_records as u32).collect();
        eprintln!("active per round: cpu {cpu_active:?} gpu {:?}", st.active_per_round);
        assert_eq!(cpu_active.len(), st.active_per_round.len(), "rounds");
        assert!(cpu_active.iter().zip(&st.active_per_round).all(|(a, b)| a.abs_diff(*b) <= 2), "active lists differ");
        assert!(
            st.active_per_round.windows(2).any(|w| w[1] < w[0]),
            "no record converged: the compaction is not exercised"
        );
        let mut close = 0;
        for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
            let rel = |x: f32, y: f32| (x - y).abs() / x.abs().max(1e-6);
            let e_ok = (0..3).all(|k| rel(a.e[k], b.e[k]) <= 1e-3 || (a.e[k] - b.e[k]).abs() < 1e-5);
            let ok = e_ok
                && a.samples == b.samples
                && rel(a.hmd, b.hmd) <= 1e-3
                && rel(a.r_unclamped, b.r_unclamped) <= 1e-3;
            if ok {
                close += 1;
            } else {
                eprintln!(
                    "record {i}: cpu e {:?} n {} hmd {} r {} | gpu e {:?} n {} hmd {} r {}",
                    a.e, a.samples, a.hmd, a.r_unclamped, b.e, b.samples, b.hmd, b.r_unclamped
                );
            }
        }
        eprintln!(
            "ic/evaluate: {close} of {} records agree, {} rounds, {} rays per invocation, chunks per record {:?}",
            cpu.len(),
            st.rounds,
            st.rays_per_invocation,
            st.chunks_per_record
        );
        if close * 100 < 95 * cpu.len() {
            let v = |r: &[IcRecord]| r.iter().map(|x| (x.e, x.samples, x.hmd, x.r_unclamped)).collect::<Vec<_>>();
            common::compare(&common::at(Stage::Evaluate, "records"), &v(&cpu), &v(&gpu), |a, b| a == b);
        }
        assert!(close * 100 >= 95 * cpu.len(), "only {close} of {} records agree", cpu.len());
    }
}

#[test]
fn ic_record_evaluation_with_a_cached_sky_matches_the_cpu() {
    // hemisphere rays that miss count the sky (IcParams::cache_environment); without it they count nothing
    use irrcache::reference::ic::IcParams;
    let Some(ctx) = gpu() else { return };
    let mut e_sum = [0.0f64; 2];
    for (k, cache_environment) in [true, false].into_iter().enumerate() {
        let params = IcParams {
            initial_rays: 256,
            max_round_rays: 1024,
            accuracy: 0.05,
            cache_environment,
            ..Default::default()
        };
        let (cpu, _, gpu_r, _) = evaluate_both_of(
            &ctx,
            RecordsAt { file: "stability/skylight.gltf", env: SKY, px: 12, step: 5 },
            &params,
            None,
            None,
        );
        common::check_stage(
            Stage::Evaluate,
            "sky",
            &cpu.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(),
            &gpu_r.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(),
            cpu.len() / 20,
            |a, b| a.1 == b.1 && (0..3).all(|c| (a.0[c] - b.0[c]).abs() <= 1e-3 * a.0[c].abs().max(1e-3)),
        );
        e_sum[k] = cpu.iter().map(|r| r.e[2] as f64).sum();
    }
    assert!(e_sum[0] > 1.2 * e_sum[1], "the sky adds light to the records: {} vs {}", e_sum[0], e_sum[1]);
}

#[test]
fn ic_record_evaluation_survives_invocations_cut_short() {
    // one chunk per record (all its cells in one invocation) at 1024 rays per dispatch: lavapipe cuts such
    // invocations short (it stops after a few hundred paths); the stage must notice (rays counted vs planned), redo
    // the batch with smaller slices and still equal the CPU (a hardware GPU must not cut them short: an error there)
    use irrcache::reference::ic::IcParams;
    let Some(ctx) = gpu() else { return };
    let params = IcParams { initial_rays: 2048, max_round_rays: 2048, accuracy: 0.02, ..Default::default() };
    let (cpu, _, gpu_r, st) =
        evaluate_both(&ctx, 6, 1, &params, Some(stages::EvalTuning { slice: 1024, invocations: 1 }), None);
    assert_eq!(st.chunks_per_record, vec![1], "the test wants one chunk per record");
    eprintln!("{} rays per invocation after retries", st.rays_per_invocation);
    common::check_stage(
        Stage::Evaluate,
        "cut_short",
        &cpu.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(),
        &gpu_r.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(),
        cpu.len() / 20,
        |a, b| a.1 == b.1 && (0..3).all(|k| (a.0[k] - b.0[k]).abs() <= 1e-3 * a.0[k].abs().max(1e-3)),
    );
}
