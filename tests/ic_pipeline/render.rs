//! The IC final render against the converged reference and the path tracer: the sky in the cache, cached
//! glossy mixtures, light samples at a cached vertex.
use super::*;

#[test]
fn cornell_ic_matches_the_converged_reference() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let (w, h) = (64, 64);
    let bp = BuildParams::default();
    let (cache, _g, st) = create_ic(&ctx, View::new(&cam, w, h), &bp, None, &());
    cache.octree.validate(cache.records.len()).unwrap();
    assert!(st.records <= (w * h / 10) as usize, "{} records for {} pixels", st.records, w * h);
    let cands: Vec<usize> = st.passes.iter().map(|p| p.candidates).collect();
    assert!(cands.windows(2).all(|p| p[1] < p[0]) || cands.len() == 1, "candidates per pass must fall: {cands:?}");
    assert!(st.passes.len() >= 2, "at least one refinement pass ran");
    let out = final_render(&ctx, &cache, FinalParams::default(), View::new(&cam, w, h), Budget::Spp(1024), &());
    let reference = Image::read_exr(&common::fixture("cornell-box/reference/mitsuba-64-mean.exr")).unwrap();
    let psnr = metrics::psnr_linear(&out.image, &reference);
    // cached vertices: octree lookups (misses among them) and ic/primary reuses (hits by construction)
    let miss_rate = out.stats.ic_misses as f64 / (out.stats.ic_lookups + out.stats.ic_reused).max(1) as f64;
    eprintln!("IC: {} records, passes {cands:?}, PSNR {psnr:.2} dB vs Mitsuba, miss rate {miss_rate:.4}", st.records);
    if psnr < 40.0 {
        let d = common::artifact_dir("ic_cornell");
        out.image.write_exr(&d.join("ic.exr")).unwrap();
        metrics::difference(&out.image, &reference, 16.0).unwrap().write_png(&d.join("diff16.png"), 0.0).unwrap();
    }
    assert!(psnr >= 40.0, "IC vs converged reference: {psnr:.2} dB");
    assert!(out.stats.ic_lookups > 0 && miss_rate < 0.02, "miss rate {miss_rate}");
    assert!(
        out.stats.ic_reused > 10 * out.stats.ic_lookups,
        "ic/primary serves most cached vertices: {} reused, {} lookups",
        out.stats.ic_reused,
        out.stats.ic_lookups
    );
}

#[test]
fn without_indirect_light_ic_equals_pt() {
    for f in ["analytic/sky-plane.gltf", "analytic/sun-plane.gltf"] {
        let s = common::load(f);
        let c = accel::build(&s, CasterKind::default_kind()).unwrap();
        let l = Lights::new(&s);
        let cam = s.camera(None).unwrap();
        let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
        let pt_img = pt::render(&ctx, &cam, 16, 16, Budget::Spp(16), &());
        // (a cache that leaves the sky out: the sky-holding one is a_cache_holding_the_sky_renders_…)
        let ic = irrcache::reference::ic::IcParams { cache_environment: false, ..Default::default() };
        let (cache, _, _) = create_ic(
            &ctx,
            View::new(&cam, 16, 16),
            &BuildParams { max_passes: 2, ic, ..Default::default() },
            None,
            &(),
        );
        assert!(cache.records.iter().all(|r| r.e == [0.0; 3]), "{f}: a plane alone has no indirect light");
        // one light sample: with an all-zero cache the IC final render is the path tracer in expectation; under
        // the sun alone sample for sample (a delta light's NEE weight is 1 either way), while under the sky its
        // cached vertices take the sky from NEE alone (PtContext::final_nee_only_last) where the path tracer
        // weighs NEE against the BSDF ray
        let ic_img = final_render(
            &ctx,
            &cache,
            FinalParams { primary: true, light_samples: 1 },
            View::new(&cam, 16, 16),
            Budget::Spp(16),
            &(),
        );
        let pass = metrics::z_test_pass_fraction(&ic_img.image, &ic_img.variance, &pt_img.image, &pt_img.variance, 4.0);
        let md = ic_img
            .image
            .data
            .iter()
            .zip(&pt_img.image.data)
            .map(|(a, b)| ((*a - *b).abs() / b.max(irrcache::reference::glam::Vec3::splat(1e-6))).max_element())
            .fold(0.0f32, f32::max);
        let sample_for_sample = f.contains("sun");
        assert!(pass >= 0.997 && (md < 1e-3 || !sample_for_sample), "{f}: z-pass {pass}, max relative difference {md}");
        assert!(
            ic_img.stats.rays_closest < pt_img.stats.rays_closest || sample_for_sample,
            "{f}: NEE alone at cached vertices traces fewer rays"
        );
    }
}

#[test]
fn a_cache_holding_the_sky_renders_the_same_light_with_less_noise() {
    // the sky plane (a plane under a constant sky, nothing else): with IcParams::cache_environment every record
    // holds E = π·L_sky exactly (every hemisphere ray escapes), and the final render, whose NEE then has no light
    // left to sample, is ρ·L_sky without noise; without it the records are zero and the sky is sampled by NEE.
    // Both converge to the path tracer's image.
    let s = common::load("analytic/sky-plane.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 3, ..Default::default() },
        cache: None,
    };
    let (w, h) = (16, 16);
    let reference = pt::render(&ctx, &cam, w, h, Budget::Spp(2048), &()).image;
    let mean = |im: &Image| {
        im.data.iter().map(|v| irrcache::reference::sampling::luminance(*v) as f64).sum::<f64>() / im.data.len() as f64
    };
    let mut out = vec![];
    for cache_environment in [true, false] {
        let mut bp = BuildParams { max_passes: 2, ..Default::default() };
        bp.ic.cache_environment = cache_environment;
        let ictx = PtContext { params: PtParams { seed: 5, ..Default::default() }, ..ctx };
        let (cache, _, _) = create_ic(&ictx, View::new(&cam, w, h), &bp, None, &());
        let pi_l = std::f32::consts::PI * s.environment;
        for r in &cache.records {
            let want = if cache_environment { pi_l } else { irrcache::reference::glam::Vec3::ZERO };
            assert!(
                (r.irradiance() - want).abs().max_element() <= 1e-4 * pi_l.max_element(),
                "cache_environment {cache_environment}: E {:?}, want {want:?}",
                r.e
            );
        }
        let img = final_render(&ictx, &cache, FinalParams::default(), View::new(&cam, w, h), Budget::Spp(16), &());
        let (m, psnr) = (mean(&img.image), metrics::psnr_linear(&img.image, &reference));
        eprintln!(
            "cache_environment {cache_environment}: mean {m:.5} (reference {:.5}), PSNR {psnr:.2} dB, {} shadow rays",
            mean(&reference),
            img.stats.rays_shadow
        );
        assert!(
            (m - mean(&reference)).abs() < 0.01 * mean(&reference),
            "cache_environment {cache_environment}: mean {m} vs {}",
            mean(&reference)
        );
        if cache_environment {
            assert_eq!(img.stats.rays_shadow, 0, "NEE at a cached vertex leaves the sky, the only light, out");
        }
        out.push(psnr);
    }
    assert!(out[0] > out[1] + 6.0, "the cached sky must be far less noisy: {:.2} dB vs {:.2} dB", out[0], out[1]);
}

/// The mean of the IC image over the pixels whose primary hit has a specular lobe (roughness < 1, not emissive),
/// against the path tracer's, with the cache holding the sky's light or not: (IC mean, PT mean, pixels).
fn cached_mixture_means(file: &str, cache_environment: bool) -> (f32, f32, usize) {
    let s = common::load(file);
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 5, ..Default::default() },
        cache: None,
    };
    let (w, h) = (32, 32);
    let pixels: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let ray = irrcache::reference::accel::Ray::new(
                cam.position,
                cam.direction((i % w) as f32 + 0.5, (i / w) as f32 + 0.5, w, h),
            );
            c.closest(&ray).is_some_and(|hit| {
                let m = &s.materials[s.surface(&ray, &hit).material as usize];
                m.roughness < 1.0 && m.emission.max_element() == 0.0
            })
        })
        .map(|i| i as usize)
        .collect();
    assert!(pixels.len() > 100, "{file}: the camera sees the glossy surface: {} pixels", pixels.len());
    let mean = |img: &Image| {
        pixels.iter().map(|&i| img.data[i].x + img.data[i].y + img.data[i].z).sum::<f32>() / pixels.len() as f32
    };
    let reference = pt::render(&ctx, &cam, w, h, Budget::Spp(4096), &()).image;
    let mut bp = BuildParams {
        ic: irrcache::reference::ic::IcParams { accuracy: 0.1, ..Default::default() },
        ..Default::default()
    };
    bp.ic.cache_environment = cache_environment;
    let (cache, _, _) = create_ic(&ctx, View::new(&cam, w, h), &bp, None, &());
    let out = final_render(&ctx, &cache, FinalParams::default(), View::new(&cam, w, h), Budget::Spp(1024), &());
    let served = out.stats.ic_lookups + out.stats.ic_reused - out.stats.ic_misses;
    let (m_ic, m_pt) = (mean(&out.image), mean(&reference));
    eprintln!("{file} (cache_environment {cache_environment}): {} pixels, mean IC {m_ic:.5} vs PT {m_pt:.5} ({:+.2} %), cached vertices {served}, misses {}", pixels.len(), 100.0 * (m_ic / m_pt - 1.0), out.stats.ic_misses);
    // (most of the camera's samples on the surface, 1,024 per pixel, are served by the cache; at 32 px the
    // teapot's sparse records miss 40 %)
    assert!(served as usize >= pixels.len() * 1024 / 2, "{file}: the glossy vertices are cached: {served}");
    (m_ic, m_pt, pixels.len())
}

#[test]
fn a_cached_glossy_floor_renders_the_path_traced_light() {
    // The glossy floor (GGX α 0.09 over a diffuse base) is a cached vertex: the cache serves its diffuse lobe
    // (E/π times the lobe's directional albedo) and the path goes on along its specular lobe. Over the floor's
    // pixels the IC image must carry the path tracer's light: the mean within 1 % (measured −0.64 %), where
    // leaving the specular lobe's indirect light out is −8 %. (Weighing E by the base colour instead of the
    // lobe's albedo is +0.4 %, under the cache's own bias here: bsdf::tests checks the lobe's albedo.)
    let (m_ic, m_pt, _) = cached_mixture_means("stability/glossy-floor.gltf", false);
    assert!((m_ic / m_pt - 1.0).abs() < 0.01, "floor mean IC {m_ic} vs PT {m_pt}");
}

#[test]
fn a_cached_glossy_teapot_under_a_cached_sky_renders_the_path_traced_light() {
    // the teapot (roughness 0.5) under a white sky, the cache holding the sky's light: the cache serves the
    // diffuse lobe's share of the sky, and the BSDF ray that leaves along the specular lobe must count the sky
    // with that lobe's weight (NEE left it out). Measured +0.09 %; without that term −3.1 %.
    let (m_ic, m_pt, _) = cached_mixture_means("teapot/utah-teapot.gltf", true);
    assert!((m_ic / m_pt - 1.0).abs() < 0.01, "teapot mean IC {m_ic} vs PT {m_pt}");
}

#[test]
fn a_lone_sun_takes_one_light_sample_at_a_cached_vertex() {
    // the skylight room under a sky: with the sky in the cache, NEE at a cached vertex can pick only the sun, so
    // the 4 asked light samples would be 4 identical shadow rays (Lights::cached_light_samples takes one); with
    // the sky left to NEE they differ, and all 4 are taken
    use irrcache::reference::glam::Vec3;
    let mut s = common::load("stability/skylight.gltf");
    s.environment = Vec3::new(0.4, 0.5, 0.7);
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    assert!(l.one_delta_light(true) && !l.one_delta_light(false));
    assert_eq!((l.cached_light_samples(4, true), l.cached_light_samples(4, false)), (1, 4));
    let cam = s.camera(None).unwrap();
    let ctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 2, ..Default::default() },
        cache: None,
    };
    let (w, h) = (16, 16);
    for cache_environment in [true, false] {
        let mut bp = BuildParams { max_passes: 2, ..Default::default() };
        bp.ic.cache_environment = cache_environment;
        bp.ic.initial_rays = 256;
        let (cache, _, _) = create_ic(&ctx, View::new(&cam, w, h), &bp, None, &());
        let one = final_render(
            &ctx,
            &cache,
            FinalParams { light_samples: 1, ..Default::default() },
            View::new(&cam, w, h),
            Budget::Spp(4),
            &(),
        );
        let four = final_render(
            &ctx,
            &cache,
            FinalParams { light_samples: 4, ..Default::default() },
            View::new(&cam, w, h),
            Budget::Spp(4),
            &(),
        );
        let cached = four.stats.ic_reused + four.stats.ic_lookups - four.stats.ic_misses;
        assert!(cached > (w * h) as u64, "most samples reach a cached vertex ({cached})");
        if cache_environment {
            assert_eq!(four.image.data, one.image.data, "a lone sun: the same image, sample for sample");
            assert_eq!(four.stats.rays_shadow, one.stats.rays_shadow, "a lone sun: one shadow ray per cached vertex");
        } else {
            // (fewer than 4×: a sample of the sun or the sky below the surface casts no ray)
            assert!(
                four.stats.rays_shadow > 2 * one.stats.rays_shadow,
                "sun and sky: every light sample is taken ({} vs {} shadow rays)",
                four.stats.rays_shadow,
                one.stats.rays_shadow
            );
        }
    }
}
