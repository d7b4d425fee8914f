//! `ic/octree` and `ic/interpolate`: lookups against brute force, the weight and its early outs, the gradients.
use super::*;

#[test]
fn octree_lookup_finds_exactly_the_records_whose_support_contains_the_point() {
    let recs = random_records(4000, 5);
    let kappa = 1.3;
    let oct = Octree::build(&recs, kappa);
    oct.validate(recs.len()).unwrap();
    // validate() checks what CPU ≡ GPU relies on: insertion order within each node
    let mut bad = oct.clone();
    let n = bad.nodes.iter().find(|n| n.rec_count >= 2).copied().expect("a node with two records");
    bad.refs.swap(n.rec_begin as usize, n.rec_begin as usize + 1);
    assert!(bad.validate(recs.len()).unwrap_err().contains("keys out of step"), "the keys follow the refs");
    bad.keys.swap(n.rec_begin as usize, n.rec_begin as usize + 1);
    assert!(bad.validate(recs.len()).unwrap_err().contains("out of order"));
    for q in 0..5000 {
        let mut r = Rng::new(6, q, 0);
        let p = Vec3::new(r.next_f32() * 1.2 - 0.1, r.next_f32() * 1.2 - 0.1, r.next_f32() * 1.2 - 0.1);
        let mut found = Vec::new();
        oct.walk(p, |i| {
            if (recs[i as usize].p() - p).length() <= recs[i as usize].support(kappa) {
                found.push(i)
            }
        });
        let n_found = found.len();
        found.sort();
        found.dedup();
        assert_eq!(found.len(), n_found, "query {q}: a record was visited twice");
        let brute: Vec<u32> = (0..recs.len() as u32)
            .filter(|&i| (recs[i as usize].p() - p).length() <= recs[i as usize].support(kappa))
            .collect();
        assert_eq!(found, brute, "query {q} at {p}");
    }
}

#[test]
fn constant_irradiance_interpolates_to_the_constant() {
    let mut recs = random_records(2000, 7);
    for r in &mut recs {
        r.normal = [0.0, 1.0, 0.0];
    }
    let params = IcParams { gradients: false, ..Default::default() };
    let oct = Octree::build(&recs, params.kappa);
    let mut hits = 0;
    for q in 0..2000 {
        let mut r = Rng::new(8, q, 0);
        let p = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
        let l = interpolate(&oct, &recs, p, Vec3::Y, &params);
        if l.hit(&params) {
            hits += 1;
            assert!((l.e - Vec3::new(1.0, 2.0, 3.0)).abs().max_element() < 1e-5, "{}", l.e);
        }
    }
    assert!(hits > 1000, "{hits} hits");
    // weight is 1 at the record and falls to 0 at R/κ; records facing away get none
    let r = &recs[0];
    assert!((weight(r, r.p(), r.n(), 1.0) - 1.0).abs() < 1e-6);
    assert_eq!(weight(r, r.p(), -r.n(), 1.0), 0.0);
}

#[test]
fn the_translational_gradient_extrapolates_only_when_asked() {
    // one record on the y = 0 plane with ∇ₜE = (1, 0, 0) in every channel and a rotational gradient that a lookup
    // with the record's own normal does not see
    let mut rec = IcRecord::new(Vec3::ZERO, Vec3::Y, 0.5, 0.5);
    rec.r_unclamped = 0.5;
    rec.radius = 0.5;
    rec.e = [1.0, 1.0, 1.0];
    rec.grad_t = [[1.0, 0.0, 0.0, 0.0]; 3];
    rec.grad_r = [[0.0, 0.0, 3.0, 0.0]; 3];
    let recs = vec![rec];
    let p = Vec3::new(0.2, 0.0, 0.0);
    // (the default extrapolates, with the gradient scaled by translational_scale)
    assert!(IcParams::default().translational_extrapolation);
    for (trans, scale, want) in [
        (false, 1.0f32, 1.0f32),
        (true, 1.0, 1.2),
        (true, 0.5, 1.1),
        (true, IcParams::default().translational_scale, 1.14),
    ] {
        let params = IcParams { translational_extrapolation: trans, translational_scale: scale, ..Default::default() };
        let oct = Octree::build(&recs, params.kappa);
        let l = interpolate(&oct, &recs, p, Vec3::Y, &params);
        assert!(l.hit(&params));
        assert!(
            (l.e - Vec3::splat(want)).abs().max_element() < 1e-5,
            "translational {trans} × {scale}: {} (want {want})",
            l.e
        );
        let (_, g) = irrcache::reference::ic::interpolate::interpolate_with_gradient(&oct, &recs, p, Vec3::Y, &params);
        assert_eq!(
            g[0].x,
            if trans { scale } else { 0.0 },
            "ic/primary reuses the translational gradient (scaled) only with its extrapolation"
        );
    }
    // the rotational gradient applies either way: a normal tilted towards +x, (nᵢ × n) along −z
    let params = IcParams::default();
    let oct = Octree::build(&recs, params.kappa);
    let n = Vec3::new(0.05, 1.0, 0.0).normalize();
    let l = interpolate(&oct, &recs, Vec3::ZERO, n, &params);
    let want = 1.0 + Vec3::Y.cross(n).dot(Vec3::new(0.0, 0.0, 3.0));
    assert!((l.e.x - want).abs() < 1e-5 && want < 0.9, "rotational: {} (want {want})", l.e.x);
}

/// The weight's early outs (no square root or division for a record whose w would be ≤ 0) change nothing: against
/// the formula written out without them, bit for bit, on records and points chosen so that many land near the
/// cut-offs (‖p−pᵢ‖ ≈ Rᵢ/κ, n·nᵢ ≈ 1 − (1−cos 10°)/κ²).
#[test]
fn the_weight_early_outs_change_no_weight() {
    use irrcache::reference::ic::interpolate::SQRT_1_MINUS_COS10;
    fn plain(r: &IcRecord, p: Vec3, n: Vec3, kappa: f32) -> f32 {
        let dn = n.dot(r.n());
        if dn <= 0.0 || (p - r.p()).dot(n + r.n()) * 0.5 < -0.05 * r.radius {
            return 0.0;
        }
        let ep = (p - r.p()).length() / r.radius;
        let en = (1.0 - dn.min(1.0)).max(0.0).sqrt() / SQRT_1_MINUS_COS10;
        (1.0 - kappa * ep.max(en)).max(0.0)
    }
    let recs = random_records(400, 11);
    let (mut near_cut, mut kept) = (0, 0);
    for kappa in [0.5f32, 1.0, 1.3, 2.0] {
        for (i, r) in recs.iter().enumerate() {
            for q in 0..64u32 {
                let mut g = Rng::new(12, i as u32, q);
                // a distance around the support's edge and a normal around the angular cut-off
                let d = r.radius / kappa * (0.98 + 0.04 * g.next_f32());
                let t = uniform_sphere(g.next_2d());
                let tangent = (t - r.n() * t.dot(r.n())).normalize_or_zero();
                let p = r.p() + tangent * d * g.next_f32().sqrt() + r.n() * (0.01 * d * (g.next_f32() - 0.5));
                let c =
                    1.0 - (SQRT_1_MINUS_COS10 * SQRT_1_MINUS_COS10) / (kappa * kappa) * (0.98 + 0.04 * g.next_f32());
                let n = (r.n() * c.max(-1.0) + tangent.cross(r.n()) * (1.0 - c * c).max(0.0).sqrt()).normalize();
                let (a, b) = (weight(r, p, n, kappa), plain(r, p, n, kappa));
                assert_eq!(a.to_bits(), b.to_bits(), "κ {kappa}, record {i}, query {q}: {a} vs {b}");
                near_cut += ((p - r.p()).length() * kappa / r.radius > 0.97) as u32;
                kept += (a > 0.0) as u32;
            }
        }
    }
    // both sides of the cut-offs were exercised
    assert!(near_cut > 4_000 && kept > 10_000 && kept < 4 * 400 * 64 - 10_000, "near the cut {near_cut}, kept {kept}");
}
