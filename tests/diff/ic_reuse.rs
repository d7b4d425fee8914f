//! Stage `ic/reuse` (gpu/src/ic/reuse.rs, shaders/ic/reuse.wgsl): on the CPU's own samples, ≥ 97 % of records
//! with E within 1e-4 relative and every record within 1 % (f32 vs f64 sums; a shadow ray that grazes an edge can
//! go either way between Embree and the GPU's BVH), shadow rays and counted samples within 0.5 %. Scenes that give
//! all three kinds of sample: Lambertian hits, the sky, a glossy floor's own ones. End to end, the GPU evaluation
//! with reuse (its first hits kept on the device) against the CPU's: ≥ 95 % of records within 1e-3, the same
//! decision from the batch's noise figure, and a device too small for a round's paths falls back to no reuse.
use super::ic_evaluate::{evaluate_both_of, RecordsAt};
use super::*;
use irrcache::reference::ic::{
    evaluate::{evaluate, evaluate_with_paths, min_hit_distance, Content},
    reuse::{reuse, ReuseSample},
    IcParams, IcRecord,
};
use irrcache::reference::pt::PtContext;

/// Records at every `step`-th hit pixel of a `px`² G-buffer.
fn records_of(
    s: &irrcache::reference::scene::Scene,
    c: &dyn accel::RayCaster,
    cam: &irrcache::reference::scene::Camera,
    px: u32,
    step: usize,
) -> Vec<IcRecord> {
    let g = gbuffer(s, c, cam, px, px);
    g.pixels.iter().filter(|p| p.hit()).step_by(step).map(|p| IcRecord::new(p.p(), p.n(), 0.01, 0.2)).collect()
}

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(1e-6)
}

#[test]
fn ic_reuse_matches_the_cpu_on_the_same_samples() {
    let Some(ctx) = gpu() else { return };
    let mut kinds = [0usize; 3];
    for (file, env) in [
        ("cornell-box/cornell-box.gltf", None),
        ("stability/skylight.gltf", SKY),
        ("stability/glossy-floor.gltf", None),
    ] {
        let (s, c, l, cam) = fixture_scene(file, env);
        let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
        let params =
            IcParams { initial_rays: 256, max_round_rays: 256, cache_environment: env.is_some(), ..Default::default() };
        let mut recs = records_of(&s, c.as_ref(), &cam, 16, 3);
        let (_, samples, n) = evaluate_with_paths(&mut recs, 0, &pctx, &params, Content::Indirect, None);
        // unequal ray counts, so that each member's own N in the balance heuristic matters
        let n: Vec<u32> = n.iter().enumerate().map(|(i, &x)| x * (1 + i as u32 % 3)).collect();
        for v in &samples {
            for x in v {
                kinds[match x {
                    ReuseSample::Point { .. } => 0,
                    ReuseSample::Sky { .. } => 1,
                    ReuseSample::Own { .. } => 2,
                }] += 1;
            }
        }
        let tmin = min_hit_distance(l.scene_radius) * 10.0;
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        for g in [16usize, 5] {
            let mut cpu = recs.clone();
            let cst = reuse(&mut cpu, &samples, &n, c.as_ref(), g, tmin);
            let mut gpu = recs.clone();
            let input = stages::ReuseSamples { samples: &samples, rays: &n, group: g, tmin };
            let gst = stages::ic_reuse(&ctx, &gs, &mut gpu, &input).unwrap();
            // any split of the work adds the same terms in the same order: bit for bit, and run to run
            let mut sliced = recs.clone();
            stages::ic_reuse_tuned(&ctx, &gs, &mut sliced, &input, Some(stages::ReuseTuning { members: 3, slots: 7 }))
                .unwrap();
            assert_eq!(sliced, gpu, "{file} G {g}: a finer split changed the sums");
            eprintln!("{file} G {g}: {} records, cpu {cst:?}\n  gpu {gst:?}", cpu.len());
            assert_eq!(cst.groups, gst.groups);
            assert!(
                cst.rays > 0 && (cst.rays as f64 - gst.rays as f64).abs() <= 5e-3 * cst.rays as f64,
                "shadow rays: cpu {} gpu {}",
                cst.rays,
                gst.rays
            );
            assert!(
                (cst.mean_samples_per_record - gst.mean_samples_per_record).abs() <= 5e-3 * cst.mean_samples_per_record,
                "samples counted per record"
            );
            let mut close = 0;
            for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
                let d = (0..3)
                    .map(|k| if (a.e[k] - b.e[k]).abs() < 1e-6 { 0.0 } else { rel(a.e[k], b.e[k]) })
                    .fold(0.0f32, f32::max);
                if d <= 1e-4 {
                    close += 1;
                } else {
                    eprintln!("  record {i}: cpu {:?} gpu {:?} ({d:.2e})", a.e, b.e);
                }
                assert!(d <= 1e-2, "{file}: record {i}: cpu {:?} gpu {:?}", a.e, b.e);
                // the gradients follow the CPU's rule (shortened where E fell below their bound)
                for k in 0..3 {
                    for x in 0..3 {
                        assert!(
                            (a.grad_t[k][x] - b.grad_t[k][x]).abs() <= 1e-2 * a.grad_t[k][x].abs().max(1e-3),
                            "{file}: record {i} gradient"
                        );
                    }
                }
            }
            if close * 100 < 97 * cpu.len() {
                let v = |r: &[IcRecord]| r.iter().map(|x| x.e).collect::<Vec<_>>();
                common::compare(&common::at(Stage::Reuse, file), &v(&cpu), &v(&gpu), |a, b| a == b);
            }
            assert!(close * 100 >= 97 * cpu.len(), "{file}: only {close} of {} records agree", cpu.len());
        }
    }
    assert!(kinds.iter().all(|&k| k > 0), "the scenes must give every kind of sample (point, sky, own): {kinds:?}");
}

#[test]
fn ic_evaluate_with_reuse_matches_the_cpu() {
    // the GPU keeps its rounds' first hits on the device and reuses them after the last round; two rounds, so
    // that records converge between them (rows of different rounds)
    let Some(ctx) = gpu() else { return };
    let base =
        IcParams { initial_rays: 256, max_round_rays: 256, reuse_group: 8, reuse_min_error: 0.0, ..Default::default() };
    // Cornell: two rounds and more; the sky and a glossy floor: the GPU's own classification of its paths
    let params = IcParams { max_round_rays: 1024, accuracy: 0.05, ..base };
    let cases = [
        ("cornell-box/cornell-box.gltf", None, params),
        ("stability/skylight.gltf", SKY, IcParams { cache_environment: true, ..base }),
        ("stability/glossy-floor.gltf", None, base),
    ];
    let mut cornell = None;
    for (file, env, p) in cases {
        let (cpu, cst, gpu, st) = evaluate_both_of(&ctx, RecordsAt { file, env, px: 12, step: 3 }, &p, None, None);
        eprintln!(
            "{file}: cpu {:?} rounds {:?}\n  gpu {:?} active {:?}",
            cst.reuse,
            cst.rounds.iter().map(|r| r.active_records).collect::<Vec<_>>(),
            st.reuse,
            st.active_per_round
        );
        assert_eq!(cst.reuse.groups, st.reuse.groups);
        assert!(
            cst.reuse.rays > 0 && (cst.reuse.rays as f64 - st.reuse.rays as f64).abs() <= 0.02 * cst.reuse.rays as f64,
            "{file}: shadow rays: cpu {} gpu {}",
            cst.reuse.rays,
            st.reuse.rays
        );
        let close = cpu
            .iter()
            .zip(&gpu)
            .filter(|(a, b)| {
                a.samples == b.samples && (0..3).all(|k| rel(a.e[k], b.e[k]) <= 1e-3 || (a.e[k] - b.e[k]).abs() < 1e-5)
            })
            .count();
        eprintln!("{file}: {close} of {} records agree", cpu.len());
        assert!(close * 100 >= 95 * cpu.len(), "{file}: only {close} of {} records agree", cpu.len());
        if file.starts_with("cornell") {
            assert!(
                st.active_per_round.len() >= 2 && st.active_per_round.windows(2).any(|w| w[1] < w[0]),
                "the test must reuse rows of several rounds: {:?}",
                st.active_per_round
            );
            // both measure the batch's noise alike (f32 vs f64 sums), and so decide alike
            assert!(
                (cst.reuse.mean_rel_error - st.reuse.mean_rel_error).abs() <= 1e-4 * cst.reuse.mean_rel_error,
                "noise figure: cpu {} gpu {}",
                cst.reuse.mean_rel_error,
                st.reuse.mean_rel_error
            );
            cornell = Some((cpu, cst, gpu));
        }
    }
    // the Cornell pair (the same G-buffer records, records_of(.., 12, 3)) for the checks below
    let (cpu, cst, gpu) = cornell.expect("the cases include the Cornell box");
    let (s, c, l, cam) = fixture_scene("cornell-box/cornell-box.gltf", None);
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    // the records at ids 100.., as evaluate_both_of evaluates them
    let input = stages::EvalInput {
        first_id: 100,
        params: &params,
        pt: &pctx.params,
        scene_radius: l.scene_radius,
        content: Content::Indirect,
        floor: None,
    };
    for bound in [0.5, 1.5] {
        let p = IcParams { reuse_min_error: (bound * cst.reuse.mean_rel_error) as f32, ..params };
        let mut g2 = records_of(&s, c.as_ref(), &cam, 12, 3);
        let s2 = stages::ic_evaluate(&ctx, &gs, &mut g2, &stages::EvalInput { params: &p, ..input }).unwrap();
        assert_eq!(s2.reuse.skipped, bound > 1.0, "the GPU's decision at {bound} × the noise figure");
        assert_eq!(s2.reuse.rays > 0, bound < 1.0);
    }
    // and reuse changed them: the test compares the reused values, not the plain estimates
    let mut plain = cpu.clone();
    evaluate(&mut plain, 100, &pctx, &IcParams { reuse_group: 0, ..params }, Content::Indirect, None);
    assert!(
        plain.iter().zip(&gpu).filter(|(a, b)| rel(a.e[1], b.e[1]) > 1e-2).count() * 2 > gpu.len(),
        "reuse changed too few records"
    );
    // the same run again: the same records
    let mut again = records_of(&s, c.as_ref(), &cam, 12, 3);
    stages::ic_evaluate(&ctx, &gs, &mut again, &input).unwrap();
    assert_eq!(again, gpu, "the GPU evaluation with reuse is deterministic");
    // a device whose buffers cannot hold the batch's paths evaluates it without reuse, as with reuse off, and says
    // so: at 600 kB already the first round's (48 records × 256 rays × 64 bytes); at 1 MB the second round's, after
    // the first was kept
    for limit in [600_000u64, 1_000_000] {
        let mut small = common::gpu().unwrap();
        small.limits.max_storage_buffer_binding_size = limit;
        let gs = GpuScene::upload(&small, &s).unwrap();
        let run = |p: &IcParams| {
            let mut r = records_of(&s, c.as_ref(), &cam, 12, 3);
            let st = stages::ic_evaluate(&small, &gs, &mut r, &stages::EvalInput { params: p, ..input }).unwrap();
            (r, st)
        };
        let (fallback, sf) = run(&params);
        let (off, _) = run(&IcParams { reuse_group: 0, ..params });
        assert!(sf.reuse.skipped && sf.reuse.rays == 0 && sf.active_per_round.len() >= 2, "{limit}: {:?}", sf.reuse);
        assert_eq!(fallback, off, "{limit}");
    }
}
