//! Stages `ic/discontinuity` + `ic/dither` (gpu/src/ic/discontinuity.rs, shaders/ic/discontinuity.wgsl): pyramids
//! and blends within 1e-5; dither masks equal but for ≤ 1 threshold flip; the screen-space interpolation of a
//! pass as the build calls it (`GpuBackend::interpolate_image`).
use super::*;

#[test]
fn geometry_discontinuity_and_dithering_match_the_cpu() {
    use irrcache::reference::ic::{
        build::BuildParams,
        discontinuity::{blend, geometry_pyramid},
        dither::dither,
    };
    let Some(ctx) = gpu() else { return };
    for f in ["cornell-box/cornell-box.gltf", "teapot/cornell-box-teapot.gltf"] {
        let s = common::load(f);
        let c = accel::build(&s, CasterKind::default_kind()).unwrap();
        let cam = s.camera(None).unwrap();
        let g = gbuffer(&s, c.as_ref(), &cam, 53, 41); // odd sizes: partial blocks at every level
        let bp = BuildParams::default();
        let mut dp = bp.geometry_dither.clone();
        dp.density = 0.3;
        let pyr = geometry_pyramid(&g, &bp.disc);
        let b = blend(&pyr);
        let all = vec![true; g.pixels.len()];
        let sel = dither(&pyr, &b, &dp, &all, 9, 0);
        let (gp, gb, gmask) = stages::ic_geometry_dither(&ctx, &g, &bp.disc, &dp, 9, 0).unwrap();
        // maps: within 1e-5 (float rounding); masks: exact except where a value sits within 1e-5 of a threshold
        let close = |x: &f32, y: &f32| (x - y).abs() <= 1e-5;
        for (l, (a, b2)) in pyr.levels.iter().zip(&gp.levels).enumerate() {
            assert_eq!((a.width, a.height), (b2.width, b2.height));
            common::check_stage(Stage::Discontinuity, &format!("geometry/level{l}"), &a.data, &b2.data, 0, close);
        }
        common::check_stage(Stage::Discontinuity, "geometry/blend", &b.data, &gb.data, 0, close);
        let cpu_mask: Vec<bool> = (0..g.pixels.len()).map(|i| sel.binary_search(&(i as u32)).is_ok()).collect();
        common::check_stage(Stage::Dither, "geometry", &cpu_mask, &gmask, 1, |a, b| a == b);
        assert!(sel.len() > 20);
    }
}

#[test]
fn irradiance_discontinuity_and_dithering_match_the_cpu() {
    use irrcache::reference::{
        ic::{
            build::{create_ic, BuildParams},
            discontinuity::{blend, irradiance_pyramid},
            dither::dither,
        },
        lights::Lights,
        pt::PtContext,
        sampling::luminance,
    };
    let Some(ctx) = gpu() else { return };
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let (w, h) = (45, 37);
    let mut bp = BuildParams { max_passes: 0, ..Default::default() };
    bp.ic.initial_rays = 128;
    bp.ic.max_round_rays = 128;
    let (cache, g, _) = create_ic(&pctx, View::new(&cam, w, h), &bp, None, &());
    let visible: Vec<bool> = g.pixels.iter().map(|p| p.hit()).collect();
    let looks: Vec<(f32, bool)> = g
        .pixels
        .iter()
        .map(|p| {
            if p.hit() {
                let lk = cache.lookup(p.p(), p.n());
                (luminance(lk.e), lk.hit(&cache.params))
            } else {
                (0.0, false)
            }
        })
        .collect();
    let e: Vec<f32> = looks.iter().map(|x| x.0).collect();
    let covered: Vec<bool> = looks.iter().map(|x| x.1).collect();
    assert!(covered.iter().filter(|c| !**c).count() > 0, "the test wants some uncovered pixels");
    // stage ic/interpolate of the screen-space pass on the GPU (what the build calls): luminance within 1e-4
    // relative, coverage exact except where Σw sits at the minimum weight
    {
        use irrcache::reference::ic::backend::IcBackend;
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let backend = irrcache_gpu::ic::build::GpuBackend::new(&ctx, &pctx, &gs);
        let gl = backend.interpolate_image(&cache, &g, &visible).expect("the GPU interpolation");
        common::check_stage(Stage::Interpolate, "image", &looks, &gl, 1, |a, b| {
            (a.0 - b.0).abs() <= 1e-4 * a.0.abs().max(1e-3) && a.1 == b.1
        });
    }
    // the paper's relative discontinuity, then weighed by brightness (IcParams::brightness) against the mean
    let mean = e.iter().zip(&visible).filter(|(_, v)| **v).map(|(x, _)| *x as f64).sum::<f64>()
        / visible.iter().filter(|v| **v).count() as f64;
    let mut level0 = Vec::new();
    for (brightness, e_ref, tag) in [(0.0, 0.0, ""), (0.5, mean as f32, "-bright")] {
        let img = irrcache::reference::ic::IrradianceImage {
            width: w,
            height: h,
            e: &e,
            covered: &covered,
            visible: &visible,
            brightness,
            e_ref,
        };
        let pyr = irradiance_pyramid(&img, &bp.disc);
        level0.push(pyr.levels[0].data.clone());
        let b = blend(&pyr);
        let mut dp = bp.irradiance_dither.clone();
        dp.density = 0.3;
        let all = vec![true; g.pixels.len()];
        let sel = dither(&pyr, &b, &dp, &all, 5, 2);
        let (gp, gb, gmask) = stages::ic_irradiance_dither(
            &ctx,
            &img,
            &bp.disc,
            &dp,
            irrcache::reference::ic::PassKey { seed: 5, pass: 2 },
        )
        .unwrap();
        let close = |x: &f32, y: &f32| (x - y).abs() <= 1e-5;
        for (lv, (a, b2)) in pyr.levels.iter().zip(&gp.levels).enumerate() {
            common::check_stage(
                Stage::Discontinuity,
                &format!("irradiance{tag}/level{lv}"),
                &a.data,
                &b2.data,
                0,
                close,
            );
        }
        common::check_stage(Stage::Discontinuity, &format!("irradiance{tag}/blend"), &b.data, &gb.data, 0, close);
        let cpu_mask: Vec<bool> = (0..g.pixels.len()).map(|i| sel.binary_search(&(i as u32)).is_ok()).collect();
        common::check_stage(Stage::Dither, &format!("irradiance{tag}"), &cpu_mask, &gmask, 1, |a, b| a == b);
    }
    assert!(
        level0[0].iter().zip(&level0[1]).filter(|(a, b)| (*a - *b).abs() > 1e-3).count() > 20,
        "the brightness weighting changes the map"
    );
}
