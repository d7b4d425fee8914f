//! Stage `ic/reuse` (path reuse between a batch's records): the expectation is kept (closed forms, and a high-ray
//! evaluation of the same records), the noise falls, and the result does not depend on threads.
mod common;
use irrcache::reference::{
    accel::{self, CasterKind},
    glam::Vec3,
    ic::{
        evaluate::{evaluate, Content},
        reuse::groups,
        IcParams, IcRecord,
    },
    lights::Lights,
    pt::{PtContext, PtParams},
    sampling::luminance,
    scene::Scene,
};

fn ctx_parts(s: &Scene) -> (Box<dyn accel::RayCaster>, Lights) {
    (accel::build(s, CasterKind::default_kind()).unwrap(), Lights::new(s))
}

/// `rays` per record, every record the same (one round, no early stop), reuse on every batch.
fn fixed(rays: u32, reuse_group: u32) -> IcParams {
    IcParams { initial_rays: rays, max_round_rays: rays, reuse_group, reuse_min_error: 0.0, ..Default::default() }
}

#[test]
fn groups_cover_every_record_once_along_the_z_curve() {
    let recs: Vec<IcRecord> = (0..37)
        .map(|i| IcRecord::new(Vec3::new((i * 7 % 37) as f32, 0.0, (i % 5) as f32), Vec3::Y, 0.1, 1.0))
        .collect();
    let g = groups(&recs, 8);
    assert_eq!(g.iter().map(|x| x.len()).collect::<Vec<_>>(), vec![8, 8, 8, 8, 5]);
    let mut all: Vec<usize> = g.concat();
    all.sort();
    assert_eq!(all, (0..37).collect::<Vec<_>>());
    assert!(groups(&recs, 0).is_empty() && groups(&[], 8).is_empty());
}

#[test]
fn reuse_under_a_constant_sky_is_exact() {
    // records on the plane facing the sky: every escaping path is every record's sample, E = π·L_env exactly
    let s = common::load("analytic/sky-plane.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let mut recs: Vec<IcRecord> =
        (0..6).map(|i| IcRecord::new(Vec3::new(0.1 * i as f32, 0.0, 0.05 * i as f32), Vec3::Y, 0.01, 1.0)).collect();
    let params = IcParams { cache_environment: true, ..fixed(256, 8) };
    let st = evaluate(&mut recs, 0, &ctx, &params, Content::Indirect, None);
    let want = s.environment * std::f32::consts::PI;
    for r in &recs {
        assert!(((r.irradiance() - want) / want).abs().max_element() < 1e-4, "{:?} vs {want}", r.e);
    }
    assert_eq!(st.reuse.groups, 1);
    assert_eq!(st.reuse.rays, 6 * 5 * 256, "each escaping path is tested from the 5 other records");
    assert!((st.reuse.mean_samples_per_record - 6.0 * 256.0).abs() < 1e-9, "{}", st.reuse.mean_samples_per_record);
}

#[test]
fn reuse_in_the_furnace_keeps_the_closed_form() {
    let s = common::load("analytic/furnace.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let rho = s.materials[0].base_color;
    let le = s.materials[0].emission;
    let want = le * (rho + rho * rho) * std::f32::consts::PI;
    let mut recs = vec![
        IcRecord::new(Vec3::new(0.2, -1.0, 0.1), Vec3::Y, 0.01, 1.0),
        IcRecord::new(Vec3::new(-0.5, 0.3, 1.0), -Vec3::Z, 0.01, 1.0),
        IcRecord::new(Vec3::new(0.0, 0.0, 0.0), Vec3::X, 0.01, 1.0),
        IcRecord::new(Vec3::new(0.3, 0.2, -0.4), Vec3::new(0.0, 0.6, 0.8), 0.01, 1.0),
    ];
    let st = evaluate(&mut recs, 0, &ctx, &fixed(1024, 4), Content::Indirect, None);
    assert!(st.reuse.rays > 0, "the records' paths were connected");
    for r in &recs {
        let rel = ((r.irradiance() - want) / want).abs().max_element();
        assert!(rel < 0.02, "{:?} vs {want}: {rel}", r.e);
    }
}

#[test]
fn reuse_keeps_the_expectation_and_lowers_the_noise_on_the_cornell_box() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let batch = common::cornell_records(&s, c.as_ref(), 24, 3);
    let run = |p: IcParams| {
        let mut b = batch.clone();
        let st = evaluate(&mut b, 0, &ctx, &IcParams { seed: 7, ..p }, Content::Indirect, None);
        (b, st)
    };
    let (truth, _) = run(fixed(16384, 0));
    let (plain, _) = run(fixed(128, 0));
    let (reused, st) = run(fixed(128, 8));
    // the batch's own noise figure, which decides whether it reuses (IcParams::reuse_min_error), and a batch
    // quieter than the bound keeps its plain estimates
    let (quiet, sq) = run(IcParams { reuse_min_error: (st.reuse.mean_rel_error * 1.01) as f32, ..fixed(128, 8) });
    assert!(sq.reuse.skipped && sq.reuse.rays == 0 && !st.reuse.skipped);
    assert_eq!(quiet, plain, "a skipped batch keeps the plain evaluation");
    let (_, sn) = run(IcParams { reuse_min_error: (st.reuse.mean_rel_error * 0.99) as f32, ..fixed(128, 8) });
    assert!(!sn.reuse.skipped && sn.reuse.rays == st.reuse.rays);
    let lum = |r: &IcRecord| luminance(r.irradiance()) as f64;
    let rms = |v: &[IcRecord]| {
        (v.iter().zip(&truth).map(|(a, t)| ((lum(a) - lum(t)) / lum(t)).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let mean_ratio = |v: &[IcRecord]| v.iter().map(lum).sum::<f64>() / truth.iter().map(lum).sum::<f64>();
    let (e0, e1) = (rms(&plain), rms(&reused));
    // the noise figure estimates the records' real error (mean s.e. against the rms error to 16k rays)
    assert!(
        (0.6..1.5).contains(&(st.reuse.mean_rel_error / e0)),
        "mean relative s.e. {} vs rms relative error {e0}",
        st.reuse.mean_rel_error
    );
    eprintln!(
        "{} records; rms relative error {e0:.4} plain, {e1:.4} reused ({} shadow rays); mean ratio {:.4} / {:.4}",
        batch.len(),
        st.reuse.rays,
        mean_ratio(&plain),
        mean_ratio(&reused)
    );
    assert!(batch.len() > 100 && truth.iter().all(|t| lum(t) > 0.0));
    assert!(e1 < 0.75 * e0, "path reuse must cut the records' error: {e0} -> {e1}");
    assert!((mean_ratio(&reused) - 1.0).abs() < 0.01, "path reuse must keep the mean: ratio {}", mean_ratio(&reused));
    // only E changes: the harmonic mean distance, the radius, the odd/even error and the rotational gradient are
    // the records' own, and the translational one too, but shortened where the new E is below the bound
    // |∇ₜE|·R_unclamped ≤ E that a cache file is checked for
    let (mut shortened, mut kept) = (0, 0);
    for (a, b) in plain.iter().zip(&reused) {
        assert_eq!(
            (a.hmd, a.error, a.samples, a.r_unclamped, a.radius, a.grad_r),
            (b.hmd, b.error, b.samples, b.r_unclamped, b.radius, b.grad_r)
        );
        for c in 0..3 {
            let len = |g: [f32; 4]| Vec3::new(g[0], g[1], g[2]).length();
            let (la, lb) = (len(a.grad_t[c]), len(b.grad_t[c]));
            assert!(
                lb * b.r_unclamped <= b.e[c] * 1.001 + 1e-6,
                "gradient bound: {lb} × {} > {}",
                b.r_unclamped,
                b.e[c]
            );
            if a.grad_t[c] == b.grad_t[c] {
                kept += 1;
            } else {
                shortened += 1;
                assert!(
                    lb < la && (la * b.r_unclamped - b.e[c]) > 0.0,
                    "channel {c}: changed a gradient within its bound"
                );
                let (u, v) = (
                    Vec3::new(a.grad_t[c][0], a.grad_t[c][1], a.grad_t[c][2]) / la,
                    Vec3::new(b.grad_t[c][0], b.grad_t[c][1], b.grad_t[c][2]) / lb,
                );
                assert!(u.dot(v) > 0.9999, "channel {c}: the direction changed");
            }
        }
    }
    // (here the bound rarely binds: the shortening itself is reuse.rs's unit test)
    assert!(kept > shortened, "{kept} gradients kept, {shortened} shortened");
}

#[test]
fn reuse_does_not_depend_on_threads() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let batch = common::cornell_records(&s, c.as_ref(), 16, 2);
    let run = |threads: usize| {
        let mut b = batch.clone();
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| evaluate(&mut b, 0, &ctx, &fixed(128, 8), Content::Indirect, None));
        b
    };
    assert_eq!(run(1), run(2));
}
