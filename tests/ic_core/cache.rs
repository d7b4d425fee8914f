//! `IrradianceCache`: insertion in batches (clamping, the error floor) and the translational gradient's fit.
use super::*;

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
