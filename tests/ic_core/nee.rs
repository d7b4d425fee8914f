//! The last vertex of a record's paths: NEE alone where it keeps the expectation, the BSDF ray where it must stay.
use super::*;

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
