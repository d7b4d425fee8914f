//! The irradiance-cache core (reference/src/ic): k-NN, clamping invariants, the octree against brute force, the
//! interpolation, and record evaluation against closed forms.
mod common;
use irrcache::reference::{
    accel::{self, CasterKind, Ray},
    glam::Vec3,
    ic::{
        clamp::{directional_neighbours, neighbour_clamp, validity_radius_clamp},
        evaluate::{evaluate, Content},
        interpolate::{interpolate, weight},
        knn::PointSet,
        octree::Octree,
        IcParams, IcRecord, IrradianceCache,
    },
    lights::Lights,
    pt::{PtContext, PtParams},
    rng::Rng,
    sampling::uniform_sphere,
    scene::Scene,
};

/// Random records: a cloud, plus a "wall" of records sharing x = 0 exactly (k-d trees dislike that).
fn random_records(n: u32, seed: u32) -> Vec<IcRecord> {
    (0..n)
        .map(|i| {
            let mut r = Rng::new(seed, i, 0);
            let mut p = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            if i % 3 == 0 {
                p.x = 0.0;
            }
            let nrm = uniform_sphere(r.next_2d());
            let mut rec = IcRecord::new(p, nrm, 0.01, 0.3);
            rec.r_unclamped = 0.02 + 0.2 * r.next_f32();
            rec.radius = rec.r_unclamped.clamp(rec.r_min, rec.r_max);
            rec.e = [1.0, 2.0, 3.0];
            rec
        })
        .collect()
}

#[test]
fn knn_matches_brute_force() {
    let recs = random_records(3000, 1);
    let pts: Vec<Vec3> = recs.iter().map(|r| r.p()).collect();
    let knn = PointSet::new(pts.clone());
    for q in 0..300 {
        let mut r = Rng::new(2, q, 0);
        let p = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
        let mut brute: Vec<(u32, f32)> = pts.iter().enumerate().map(|(i, x)| (i as u32, (*x - p).length())).collect();
        brute.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let got = knn.nearest(p, 12);
        for (g, b) in got.iter().zip(&brute) {
            assert!((g.1 - b.1).abs() < 1e-6, "query {q}: {got:?} vs {:?}", &brute[..12]);
        }
        let rad = 0.1;
        let within: Vec<u32> = knn.within(p, rad).into_iter().map(|x| x.0).collect();
        let mut bw: Vec<u32> = brute.iter().filter(|x| x.1 <= rad).map(|x| x.0).collect();
        bw.sort();
        assert_eq!(within, bw, "query {q}: sphere query");
    }
}

#[test]
fn validity_clamping_keeps_directional_neighbours_and_never_grows() {
    let recs = random_records(2000, 3);
    let knn = PointSet::new(recs.iter().map(|r| r.p()).collect());
    let params = IcParams::default();
    let cos_max = params.clamp_angle_deg.to_radians().cos();
    let k = params.clamp_k as usize;
    let bounds = validity_radius_clamp(&recs, 0..recs.len(), &knn, &params);
    for i in (0..recs.len()).step_by(7) {
        let nb = directional_neighbours(&recs, &knn, i, k, cos_max);
        assert_eq!(nb.len(), k);
        // pairwise directions at least the angle apart
        let dirs: Vec<Vec3> = nb.iter().map(|&(j, _)| (recs[j as usize].p() - recs[i].p()).normalize()).collect();
        for a in 0..k {
            for b in 0..a {
                assert!(dirs[a].dot(dirs[b]) < cos_max + 1e-6, "record {i}: neighbours {a},{b} too close in direction");
            }
        }
        // greedy by distance: any record nearer than the farthest kept one was rejected for its direction
        let far = nb[k - 1].1;
        assert_eq!(bounds[i], far);
        for (j, r) in recs.iter().enumerate() {
            let d = (r.p() - recs[i].p()).length();
            if j != i && d < far && !nb.iter().any(|x| x.0 as usize == j) {
                let dir = (r.p() - recs[i].p()) / d;
                let blocked = nb
                    .iter()
                    .filter(|x| x.1 <= d)
                    .any(|x| dir.dot((recs[x.0 as usize].p() - recs[i].p()).normalize()) >= cos_max - 1e-6);
                assert!(blocked, "record {i}: neighbour {j} at {d} was skipped without a reason");
            }
        }
        // the clamped radius reaches all its directional neighbours
        let clamped = recs[i].r_unclamped.min(bounds[i]);
        assert!(clamped <= recs[i].r_unclamped);
        if bounds[i] < recs[i].r_unclamped {
            assert!(nb.iter().all(|x| x.1 <= clamped + 1e-6));
        }
    }
}

#[test]
fn neighbour_clamping_is_the_triangle_inequality_fixed_point() {
    let recs = random_records(1500, 4);
    let knn = PointSet::new(recs.iter().map(|r| r.p()).collect());
    let nc = neighbour_clamp(&recs, &knn);
    for i in 0..recs.len() {
        assert!(nc[i] <= recs[i].r_unclamped, "record {i} grew");
        for j in (0..recs.len()).step_by(13) {
            let d = (recs[i].p() - recs[j].p()).length();
            assert!(nc[i] <= nc[j] + d + 1e-5, "R_{i} = {} > R_{j} + d = {}", nc[i], nc[j] + d);
        }
        // and it is the tightest such radius: attained by some record (itself or a neighbour)
        let best = (0..recs.len())
            .map(|j| recs[j].r_unclamped + (recs[i].p() - recs[j].p()).length())
            .fold(f32::INFINITY, f32::min);
        assert!((nc[i] - best).abs() < 1e-5);
    }
}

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

fn ctx_parts(s: &Scene) -> (Box<dyn accel::RayCaster>, Lights) {
    (accel::build(s, CasterKind::default_kind()).unwrap(), Lights::new(s))
}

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
fn nee_alone_at_the_last_vertex_keeps_the_expectation_with_fewer_rays() {
    use irrcache::reference::{
        pt::{Counters, PathStart},
        sampling::{cosine_hemisphere, offset_ray_origin, Frame},
    };
    // the record evaluation's paths (a hemisphere ray from a camera-visible point, one diffuse bounce already
    // counted) with MIS at the last vertex and with NEE alone there (PathStart::nee_only_last): the same mean,
    // fewer closest hits — except in the furnace, whose every vertex is near an emitter (Lights::nee_alone_ok),
    // where NEE alone would be heavy-tailed and MIS is kept
    for (file, saves) in
        [("stability/skylight.gltf", true), ("cornell-box/cornell-box.gltf", true), ("analytic/furnace.gltf", false)]
    {
        let mut s = common::load(file);
        if file.contains("skylight") {
            s.environment = Vec3::new(0.3, 0.4, 0.6); // sun and sky
        }
        let (c, l) = ctx_parts(&s);
        let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
        let cam = s.camera(None).unwrap();
        let cray = Ray::new(cam.position, cam.direction(0.5, 0.8, 1, 1));
        let hit = c.closest(&cray).expect("the camera sees the scene");
        let sh = s.surface(&cray, &hit);
        let n = if sh.ng.dot(cray.dir) > 0.0 { -sh.ng } else { sh.ng };
        let (frame, o) = (Frame::new(n), offset_ray_origin(sh.p, n));
        let run = |nee_only_last: bool| {
            let start = PathStart {
                diffuse_bounces: 1,
                count_first_emission: false,
                count_first_environment: false,
                pixel: None,
                nee_only_last,
                stratified: false,
            };
            let mut cn = Counters::default();
            let (mut sum, mut sq) = (0.0f64, 0.0f64);
            let m = 40_000u32;
            for i in 0..m {
                let mut r = Rng::new(11, i, 0);
                let d = frame.to_world(cosine_hemisphere(r.next_2d()));
                let (li, _) = ctx.trace(Ray::new(o, d), Rng::new(12, i, 0), &mut cn, start);
                let y = li.x as f64 + li.y as f64 + li.z as f64;
                sum += y;
                sq += y * y;
            }
            let mean = sum / m as f64;
            (mean, (sq / m as f64 - mean * mean).max(0.0) / m as f64, cn.closest)
        };
        let ((ma, va, ca), (mb, vb, cb)) = (run(false), run(true));
        let z = (ma - mb) / (va + vb).sqrt().max(1e-30);
        eprintln!(
            "{file}: MIS {ma:.5} ± {:.5} ({ca} closest), NEE alone {mb:.5} ± {:.5} ({cb} closest), z {z:.2}",
            va.sqrt(),
            vb.sqrt()
        );
        assert!(ma > 0.0 && z.abs() < 4.0, "{file}: the means differ: {ma} vs {mb} (z {z:.1})");
        if saves {
            // (under the sky the BSDF ray's share is large; the Cornell box's small light leaves the MIS weights at 1
            // in f32 far from it, so there the image is the same, for fewer rays)
            assert!(ma != mb || file.contains("cornell"), "{file}: NEE alone changed nothing");
            assert!((cb as f64) < 0.95 * ca as f64, "{file}: no closest-hit ray saved: {cb} vs {ca}");
        } else {
            assert_eq!(
                (ma, ca),
                (mb, cb),
                "{file}: every vertex is near an emitter: MIS throughout, sample for sample"
            );
        }
    }
    // the rule itself: no area light, or more than NEE_ALONE_RADII bounding radii from the emitters
    let s = common::load("cornell-box/cornell-box.gltf");
    let l = Lights::new(&s);
    let (centre, r) = l.area_bound.expect("the Cornell box has an area light");
    assert!(
        !l.nee_alone_ok(centre)
            && l.nee_alone_ok(centre + Vec3::X * (3.01 * r))
            && !l.nee_alone_ok(centre + Vec3::X * (2.99 * r))
    );
    assert!(Lights::new(&common::load("stability/skylight.gltf")).area_bound.is_none());
}

#[test]
fn a_sharp_glossy_last_vertex_keeps_its_bsdf_ray() {
    // camera paths that start at the bounce limit: their first hit is the last vertex. On the glossy floor (GGX α
    // 0.09 < NEE_ALONE_MIN_ALPHA) NEE alone is refused and the BSDF ray is traced as under MIS; on a Lambertian
    // surface far from the light it is not
    use irrcache::reference::pt::{Counters, PathStart};
    let s = common::load("stability/glossy-floor.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let (mut glossy, mut matte) = (None, None);
    for y in 0..32 {
        for x in 0..32 {
            let ray = Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, 32, 32));
            if let Some(hit) = c.closest(&ray) {
                let sh = s.surface(&ray, &hit);
                let m = &s.materials[sh.material as usize];
                if m.roughness < 0.5 && m.emission == Vec3::ZERO {
                    glossy.get_or_insert(ray);
                } else if m.roughness >= 1.0 && m.emission == Vec3::ZERO && l.nee_alone_ok(sh.p) {
                    matte.get_or_insert(ray);
                }
            }
        }
    }
    let closest = |ray: Ray, nee_only_last: bool| {
        let start = PathStart {
            diffuse_bounces: ctx.params.max_diffuse_bounces,
            count_first_emission: true,
            count_first_environment: true,
            pixel: None,
            nee_only_last,
            stratified: false,
        };
        let mut cn = Counters::default();
        for i in 0..256 {
            ctx.trace(ray, Rng::new(3, 0, i), &mut cn, start);
        }
        cn.closest
    };
    let (g, m) =
        (glossy.expect("the fixture has a glossy floor"), matte.expect("and a matte surface far from its light"));
    assert_eq!(closest(g, true), closest(g, false), "the sharp glossy vertex traces its BSDF ray");
    assert!(closest(m, true) < closest(m, false), "the Lambertian vertex far from the light does not");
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
fn batch_insertion_on_the_cornell_box() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = ctx_parts(&s);
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let cam = s.camera(None).unwrap();
    let (w, h) = (24u32, 24u32);
    let mut batch = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let ray = Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, w, h));
            if let Some(hit) = c.closest(&ray) {
                let sh = s.surface(&ray, &hit);
                let n = if sh.ng.dot(ray.dir) > 0.0 { -sh.ng } else { sh.ng };
                let fp = hit.t * 2.0 * (0.5 * cam.yfov).tan() / h as f32;
                batch.push(IcRecord::new(sh.p, n, 1.5 * fp, 10.0 * fp));
            }
        }
    }
    // (neighbour clamping on: the second batch's records may lower the first's radii)
    let params = IcParams { initial_rays: 256, max_round_rays: 256, neighbour_clamping: true, ..Default::default() };
    let mut cache = IrradianceCache::new(params);
    let half = batch.split_off(batch.len() / 2);
    let st1 = cache.insert(batch, &ctx);
    let before: Vec<f32> = cache.records.iter().map(|r| r.r_unclamped).collect();
    let st2 = cache.insert(half, &ctx);
    assert!(st1.records > 100 && st2.records > 100);
    cache.octree.validate(cache.records.len()).unwrap();
    for (i, r) in cache.records.iter().enumerate() {
        assert!(
            r.radius >= r.r_min && r.radius <= r.r_max,
            "record {i}: radius {} outside [{}, {}]",
            r.radius,
            r.r_min,
            r.r_max
        );
        assert!(r.e.iter().all(|v| v.is_finite() && *v >= 0.0));
        if i < before.len() {
            assert!(r.r_unclamped <= before[i], "the second batch may only lower old radii (neighbour clamping)");
        }
        let lk = cache.lookup(r.p(), r.n());
        assert!(lk.hit(&params), "record {i}: a lookup at the record itself misses");
    }
    assert!(st1.validity_clamped + st2.validity_clamped > 0, "a dense batch must clamp some radii");
    // the first batch sets the build's error floor, later batches use it
    assert!(
        st1.evaluate.floor > 0.0
            && cache.eval_floor == Some(st1.evaluate.floor)
            && st2.evaluate.floor == st1.evaluate.floor
    );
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

#[test]
fn the_translational_scale_is_fitted_to_the_records() {
    // records on the y = 0 plane where E = 1 + 0.5·x exactly, their stored gradients k × the true one: the fit's
    // slope is 1/k (clamped to 1), in two batches as a build inserts them
    let grid = |k: f32| -> Vec<IcRecord> {
        (0..20 * 20)
            .map(|i| {
                let p = Vec3::new((i % 20) as f32 * 0.05, 0.0, (i / 20) as f32 * 0.05);
                let mut r = IcRecord::new(p, Vec3::Y, 0.01, 1.0);
                r.r_unclamped = 0.2;
                r.e = [1.0 + 0.5 * p.x; 3];
                r.grad_t = [[0.5 * k, 0.0, 0.0, 0.0]; 3];
                r
            })
            .collect()
    };
    for (k, want) in [(2.0f32, 0.5f32), (1.0, 1.0), (4.0, 0.25), (0.5, 1.0)] {
        let mut cache = IrradianceCache::new(IcParams::default());
        let recs = grid(k);
        cache.insert_evaluated(recs[..200].to_vec());
        cache.insert_evaluated(recs[200..].to_vec());
        assert!(cache.gradient_fit.pairs > 1000, "{} pairs", cache.gradient_fit.pairs);
        assert_eq!(
            cache.params.translational_scale,
            IcParams::default().translational_scale,
            "insertion only sums the fit"
        );
        cache.apply_gradient_fit();
        let s = cache.params.translational_scale;
        assert!((s - want).abs() < 1e-3, "gradients ×{k}: fitted {s}, want {want}");
        // the lookups use it: at a point between records the interpolation is the plane's E to first order
        let p = Vec3::new(0.512, 0.0, 0.487);
        let l = cache.lookup(p, Vec3::Y);
        if k == 2.0 {
            assert!((l.e.x - (1.0 + 0.5 * p.x)).abs() < 1e-4, "fitted lookup {} vs {}", l.e.x, 1.0 + 0.5 * p.x);
        }
    }
    // no gradient: nothing to fit, the scale stays the default; a fixed scale (no fit) is kept as given
    let mut flat = grid(0.0);
    flat.iter_mut().for_each(|r| r.e = [1.0; 3]);
    let mut cache = IrradianceCache::new(IcParams::default());
    cache.insert_evaluated(flat);
    cache.apply_gradient_fit();
    assert_eq!(cache.params.translational_scale, IcParams::default().translational_scale);
    let mut fixed =
        IrradianceCache::new(IcParams { translational_fit: false, translational_scale: 0.3, ..Default::default() });
    fixed.insert_evaluated(grid(2.0));
    fixed.apply_gradient_fit();
    assert_eq!((fixed.params.translational_scale, fixed.gradient_fit.pairs), (0.3, 0));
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
