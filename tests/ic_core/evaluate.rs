//! `ic/evaluate`: records against closed forms, gradients against finite differences, the rounds, the error floor.
use super::*;

#[test]
fn a_record_under_a_constant_sky_sees_pi_times_the_radiance() {
    let s = common::load("analytic/sky-plane.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let mut recs = vec![IcRecord::new(Vec3::new(0.1, 0.0, 0.2), Vec3::Y, 0.01, 1.0)];
    // the paper's sequence 1024, 4096, … (the default first round is 256)
    let params = IcParams { initial_rays: 1024, cache_environment: false, ..Default::default() };
    evaluate(&mut recs, 0, &ctx, &params, Content::Total, None);
    let want = s.environment * std::f32::consts::PI;
    assert!(((recs[0].irradiance() - want) / want).abs().max_element() < 1e-4, "{:?} vs {want}", recs[0].e);
    assert_eq!(recs[0].samples, 1024, "a noiseless record stops after the first round");
    assert!(recs[0].hmd.is_infinite(), "no hits: infinite harmonic mean distance");
    assert_eq!(recs[0].radius, 1.0, "no hits: the radius is R_max");
    // the same record as an IC that leaves the sky out caches it: the sky is direct light, no indirect irradiance
    let mut recs = vec![IcRecord::new(Vec3::new(0.1, 0.0, 0.2), Vec3::Y, 0.01, 1.0)];
    evaluate(&mut recs, 0, &ctx, &params, Content::Indirect, None);
    assert_eq!(recs[0].irradiance(), Vec3::ZERO);
}

#[test]
fn furnace_record_has_the_indirect_series_and_stops_at_its_accuracy() {
    let s = common::load("analytic/furnace.gltf");
    let (c, l) = ctx_parts(&s);
    let rho = s.materials[0].base_color;
    let le = s.materials[0].emission;
    // indirect irradiance at a record with 2 diffuse bounces: π·Le·(ρ + ρ²)
    let want = le * (rho + rho * rho) * std::f32::consts::PI;
    // independent streams at the hemisphere paths' first vertex, then the stratified ones (the default)
    let mut samples = [[0u32; 3]; 2];
    for (si, stratified) in [false, true].into_iter().enumerate() {
        let ctx = PtContext {
            scene: &s,
            lights: &l,
            caster: c.as_ref(),
            params: PtParams { stratified, ..PtParams::default() },
            cache: None,
        };
        let mut prev_samples = 0;
        for (ai, acc) in [0.1f32, 0.01, 0.002].into_iter().enumerate() {
            let params = IcParams { accuracy: acc, initial_rays: 1024, max_round_rays: 16384, ..Default::default() };
            let mut recs = vec![
                IcRecord::new(Vec3::new(0.2, -1.0, 0.1), Vec3::Y, 0.01, 1.0),
                IcRecord::new(Vec3::new(-0.5, 0.3, 1.0), -Vec3::Z, 0.01, 1.0),
            ];
            let st = evaluate(&mut recs, 0, &ctx, &params, Content::Indirect, None);
            for r in &recs {
                let rel = ((r.irradiance() - want) / want).abs().max_element();
                // the odd/even estimate is ≈0.8 σ_rel; allow 5 of them (plus 1 % for the cut series' rounding)
                assert!(
                    rel < 5.0 * r.error.max(acc) + 0.01,
                    "stratified {stratified}, accuracy {acc}: {:?} vs {want} (err {})",
                    r.e,
                    r.error
                );
                assert!(r.error <= acc || r.samples == 1024 + 4096 + 16384, "stopped early without converging");
            }
            assert!(st.mean_samples_per_record as u32 >= prev_samples, "a tighter accuracy must not take fewer rays");
            prev_samples = st.mean_samples_per_record as u32;
            samples[si][ai] = prev_samples;
        }
    }
    assert!(samples[0][2] > 1024, "with independent streams the tightest accuracy needed more than one round");
    // in the furnace L is the same everywhere, so a record's only noise is its paths' light sampling: stratified,
    // it converges to 0.2 % in the first round
    for ai in 0..3 {
        assert!(samples[1][ai] <= samples[0][ai], "the stratified first vertex took more rays ({:?})", samples);
    }
    assert_eq!(samples[1][2], 1024, "stratified light samples: one round reaches 0.2 % in the furnace ({:?})", samples);
}

#[test]
fn harmonic_mean_distance_in_a_closed_box_matches_a_direct_computation() {
    let s = common::load("analytic/furnace.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let p = Vec3::new(0.3, -1.0, -0.2);
    let mut recs = vec![IcRecord::new(p, Vec3::Y, 0.01, 10.0)];
    evaluate(
        &mut recs,
        0,
        &ctx,
        &IcParams { accuracy: 0.0, initial_rays: 1024, max_round_rays: 4096, ..Default::default() },
        Content::Indirect,
        None,
    );
    // direct: E[1/d] over the cosine-weighted hemisphere restricted to θ < 80°, by midpoint quadrature on (sin²θ, φ)
    let caster = accel::build(&s, CasterKind::Brute).unwrap();
    let (nu, nv) = (200, 400);
    let (mut inv, mut cnt) = (0.0f64, 0.0f64);
    for i in 0..nu {
        for j in 0..nv {
            let u = (i as f32 + 0.5) / nu as f32;
            let v = (j as f32 + 0.5) / nv as f32;
            let (st, ct) = (u.sqrt(), (1.0 - u).sqrt());
            if ct <= 10f32.to_radians().sin() {
                continue;
            }
            let phi = 2.0 * std::f32::consts::PI * v;
            let d = Vec3::new(st * phi.cos(), ct, st * phi.sin());
            let h = caster.closest(&Ray::new(p + Vec3::Y * 1e-5, d)).unwrap();
            inv += 1.0 / h.t as f64;
            cnt += 1.0;
        }
    }
    let hmd = (cnt / inv) as f32;
    assert!((recs[0].hmd - hmd).abs() < 0.02 * hmd, "hmd {} vs direct {hmd}", recs[0].hmd);
    assert!(
        (recs[0].r_unclamped - IcParams::default().radius_scale * hmd).abs() < 0.03 * hmd || recs[0].r_unclamped < hmd,
        "radius follows the HMD (or a gradient limit)"
    );
}

#[test]
fn gradients_predict_finite_differences() {
    let s = common::load("analytic/quad-light.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let p = Vec3::new(0.0, 0.0, 0.0);
    let h = 0.05f32;
    let ang = 0.15f32;
    let nrot = Vec3::new(ang.sin(), ang.cos(), 0.0); // rotated towards +x, the light's side
    let nrot_m = Vec3::new(-ang.sin(), ang.cos(), 0.0);
    let at = [
        (p, Vec3::Y),
        (p + Vec3::X * h, Vec3::Y),
        (p - Vec3::X * h, Vec3::Y),
        (p + Vec3::Z * h, Vec3::Y),
        (p, nrot),
        (p, nrot_m),
    ];
    let mut recs: Vec<IcRecord> = at.iter().map(|&(q, n)| IcRecord::new(q, n, 0.01, 1.0)).collect();
    evaluate(
        &mut recs,
        0,
        &ctx,
        &IcParams { accuracy: 0.0, initial_rays: 1024, max_round_rays: 65536, ..Default::default() },
        Content::Total,
        None,
    );
    let es: Vec<f32> = recs.iter().map(|r| r.irradiance().y).collect();
    let (gt, gr) = (recs[0].grad_t[1], recs[0].grad_r[1]);
    let e = |i: usize| es[i];
    let fd_x = (e(1) - e(2)) / (2.0 * h);
    assert!(fd_x > 0.0, "the light is towards +x: {fd_x}");
    assert!(
        (gt[0] - fd_x).abs() < 0.25 * fd_x.abs(),
        "translational ∂E/∂x: gradient {} vs finite difference {fd_x}",
        gt[0]
    );
    // by symmetry of the light about z = 0 the z-derivative vanishes
    let fd_z = (e(3) - e(0)) / h;
    assert!(gt[2].abs() < 0.2 * fd_x.abs() && fd_z.abs() < 0.2 * fd_x.abs(), "∂E/∂z: {} / {fd_z}", gt[2]);
    // rotation by ±0.15 rad, central difference: the second-order term (20 % of the one-sided difference here:
    // E ∝ cos(θ_light − θ), θ_light ≈ 25°) cancels
    let fd_rot = (e(4) - e(5)) / 2.0;
    let pred = Vec3::Y.cross(nrot).dot(Vec3::new(gr[0], gr[1], gr[2]));
    eprintln!(
        "E {} dE/dx fd {fd_x} grad {}; dz fd {fd_z} grad {}; rotation fd {fd_rot} predicted {pred}",
        e(0),
        gt[0],
        gt[2]
    );
    assert!(fd_rot > 0.0 && (pred - fd_rot).abs() < 0.15 * fd_rot, "rotation: predicted {pred} vs {fd_rot}");
}

#[test]
fn the_error_floor_stops_dim_records_sooner() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let batch = common::cornell_records(&s, c.as_ref(), 20, 3);
    let base = IcParams { initial_rays: 128, max_round_rays: 8192, accuracy: 0.05, ..Default::default() };
    let run = |error_floor: f32| {
        let mut b = batch.clone();
        let st = evaluate(&mut b, 0, &ctx, &IcParams { error_floor, ..base }, Content::Indirect, None);
        (b, st)
    };
    let (plain, st0) = run(0.0);
    let (floored, st1) = run(1.0);
    assert_eq!(st0.floor, 0.0, "error_floor 0 is the paper's relative test");
    // the floor: the batch's mean per-ray luminance after its first round
    let lum = |r: &IcRecord| irrcache::reference::sampling::luminance(r.irradiance()) as f64 / std::f64::consts::PI;
    let mean = plain.iter().map(lum).sum::<f64>() / plain.len() as f64;
    assert!((st1.floor - mean).abs() < 0.2 * mean, "floor {} vs the batch's mean E/π {mean}", st1.floor);
    // each record converged by its own rule (or ran out of rounds)
    for (p, f) in plain.iter().zip(&floored) {
        assert!(p.error <= base.accuracy || p.samples >= 8192, "plain: error {} after {} rays", p.error, p.samples);
        assert!(f.error <= base.accuracy || f.samples >= 8192, "floored: error {} after {} rays", f.error, f.samples);
    }
    // dim records (below half the mean) get fewer rays with the floor; bright ones (above twice the mean) the same
    let (dim, bright): (Vec<usize>, Vec<usize>) = (
        (0..plain.len()).filter(|&i| lum(&plain[i]) < 0.5 * mean).collect(),
        (0..plain.len()).filter(|&i| lum(&plain[i]) > 2.0 * mean).collect(),
    );
    let rays = |v: &[IcRecord], ids: &[usize]| ids.iter().map(|&i| v[i].samples as u64).sum::<u64>();
    eprintln!(
        "{} dim records: {} rays plain, {} with the floor; {} bright: {} / {}",
        dim.len(),
        rays(&plain, &dim),
        rays(&floored, &dim),
        bright.len(),
        rays(&plain, &bright),
        rays(&floored, &bright)
    );
    assert!(
        dim.len() >= 5 && rays(&floored, &dim) * 10 < rays(&plain, &dim) * 7,
        "the floor must cut the dim records' rays by 30 %"
    );
    assert!(
        !bright.is_empty() && rays(&floored, &bright) == rays(&plain, &bright),
        "bright records keep the relative test"
    );
}

#[test]
fn rounds_grow_by_the_growth_factor_up_to_the_largest_round() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let batch = common::cornell_records(&s, c.as_ref(), 8, 7);
    for (growth, want) in
        [(2u32, vec![256u32, 512, 1024, 2048, 4096]), (4, vec![256, 1024, 4096]), (8, vec![256, 2048, 4096])]
    {
        let mut b = batch.clone();
        // accuracy 0: every record runs every round
        let st = evaluate(
            &mut b,
            0,
            &ctx,
            &IcParams {
                accuracy: 0.0,
                initial_rays: 256,
                max_round_rays: 4096,
                round_growth: growth,
                ..Default::default()
            },
            Content::Indirect,
            None,
        );
        let got: Vec<u32> = st.rounds.iter().map(|r| r.rays_per_record).collect();
        assert_eq!(got, want, "growth {growth}");
        assert!(b.iter().all(|r| r.samples == want.iter().sum::<u32>()));
    }
}
