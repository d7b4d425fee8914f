//! The multipass build: where the first pass puts records, a failing stage, the pixels a pass re-interpolates,
//! the build at a scaled resolution.
use super::*;

#[test]
fn first_pass_prefers_geometric_discontinuities() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let (w, h) = (96, 96);
    let bp = BuildParams { max_passes: 0, ..Default::default() };
    let (cache, g, _) = create_ic(&ctx, View::new(&cam, w, h), &bp, None, &());
    let b = blend(&geometry_pyramid(&gbuffer(&s, c.as_ref(), &cam, w, h), &bp.disc));
    // classify pixels by the blended geometry map; count first-pass records landing in each class
    let (mut edge_px, mut flat_px, mut edge_rec, mut flat_rec) = (0, 0, 0, 0);
    let pix_of: std::collections::HashSet<[u32; 3]> = cache.records.iter().map(|r| r.pos.map(f32::to_bits)).collect();
    for (i, px) in g.pixels.iter().enumerate() {
        if !px.hit() {
            continue;
        }
        let has = pix_of.contains(&px.pos.map(f32::to_bits));
        if b.data[i] >= 0.3 {
            edge_px += 1;
            edge_rec += has as u32;
        } else if b.data[i] < 0.02 {
            flat_px += 1;
            flat_rec += has as u32;
        }
    }
    let (de, df) = (edge_rec as f64 / edge_px as f64, flat_rec as f64 / flat_px as f64);
    eprintln!("records per pixel: edges {de:.4} ({edge_rec}/{edge_px}), flat {df:.4} ({flat_rec}/{flat_px})");
    assert!(edge_px > 100 && flat_px > 100);
    assert!(de > 3.0 * df, "edges {de} vs flat {df}");
}

/// A backend whose world-space stage fails at pass 2 (a GPU error, say): the build ends with that error, named by
/// stage, instead of going on with a fallback.
#[test]
fn a_failing_backend_stage_ends_the_build_with_its_error() {
    use irrcache::reference::ic::backend::{CpuBackend, IcBackend, Selection, StageError, StageResult};
    use irrcache::reference::ic::{
        cache::IrradianceCache,
        discontinuity::DiscParams,
        dither::DitherParams,
        evaluate::EvalStats,
        world::{WorldOutput, WorldParams},
        IcParams, IcRecord, IrradianceImage, PassKey, View,
    };
    use irrcache::reference::{gbuffer::GBuffer, scene::Camera};
    struct FailsAtPass2<'a, 'b>(CpuBackend<'a, 'b>, std::sync::atomic::AtomicU32);
    impl IcBackend for FailsAtPass2<'_, '_> {
        fn name(&self) -> &'static str {
            "test"
        }
        fn gbuffer(&self, cam: &Camera, w: u32, h: u32) -> StageResult<GBuffer> {
            self.0.gbuffer(cam, w, h)
        }
        fn geometry_dither(
            &self,
            g: &GBuffer,
            d: &DiscParams,
            dp: &DitherParams,
            e: &[bool],
            seed: u32,
        ) -> StageResult<Selection> {
            self.0.geometry_dither(g, d, dp, e, seed)
        }
        fn irradiance_dither(
            &self,
            img: &IrradianceImage,
            d: &DiscParams,
            dp: &DitherParams,
            el: &[bool],
            key: PassKey,
        ) -> StageResult<Selection> {
            self.0.irradiance_dither(img, d, dp, el, key)
        }
        fn interpolate_image(&self, cache: &IrradianceCache, g: &GBuffer, v: &[bool]) -> StageResult<Vec<(f32, bool)>> {
            self.0.interpolate_image(cache, g, v)
        }
        fn world(
            &self,
            cache: &IrradianceCache,
            view: View,
            wp: &WorldParams,
            key: PassKey,
        ) -> StageResult<WorldOutput> {
            self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if key.pass == 2 {
                return Err(StageError {
                    backend: "test",
                    stage: irrcache::reference::stage::Stage::World,
                    msg: "device lost".into(),
                });
            }
            self.0.world(cache, view, wp, key)
        }
        fn evaluate(&self, r: &mut [IcRecord], first: u32, p: &IcParams, floor: Option<f64>) -> StageResult<EvalStats> {
            self.0.evaluate(r, first, p, floor)
        }
    }
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let bp = BuildParams { min_candidates: 0, ..Default::default() };
    let b = FailsAtPass2(CpuBackend(&ctx), Default::default());
    let r = irrcache::reference::ic::build::create_ic_with(&ctx, View::new(&cam, 32, 32), &bp, None, &(), &b);
    let e = r.expect_err("the build must fail");
    assert_eq!((e.stage.id(), e.msg.as_str()), ("ic/world", "device lost"));
    assert_eq!(b.1.load(std::sync::atomic::Ordering::Relaxed), 2, "no pass ran after the failure");
    assert!(e.to_string().contains("ic/world"), "{e}");
}

#[test]
fn a_pass_relooks_every_pixel_whose_interpolation_changed() {
    // the build re-interpolates only the pixels inside the supports of new records and of old ones whose radius
    // the insertion lowered (with the old radius): every pixel whose lookup differs must be among them
    use irrcache::reference::ic::{
        build::{changed_records, pixels_in_supports},
        cache::interpolate_image,
        IcRecord, IrradianceCache,
    };
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let (w, h) = (48, 48);
    let g = gbuffer(&s, c.as_ref(), &cam, w, h);
    let visible: Vec<bool> = g.pixels.iter().map(|p| p.hit()).collect();
    let rec = |i: usize| {
        IcRecord::new(g.pixels[i].p(), g.pixels[i].n(), 1.5 * g.pixels[i].footprint, 20.0 * g.pixels[i].footprint)
    };
    let hits: Vec<usize> = (0..g.pixels.len()).filter(|&i| visible[i]).collect();
    // (neighbour clamping on, which lowers old radii: the case the dirty region must cover)
    let mut cache = IrradianceCache::new(irrcache::reference::ic::IcParams {
        neighbour_clamping: true,
        ..BuildParams::default().ic
    });
    cache.insert(hits.iter().step_by(97).map(|&i| rec(i)).collect(), &ctx);
    let before = interpolate_image(&cache, &g, &visible);
    let radii: Vec<f32> = cache.records.iter().map(|r| r.radius).collect();
    cache.insert(hits.iter().skip(40).step_by(151).map(|&i| rec(i)).collect(), &ctx);
    let after = interpolate_image(&cache, &g, &visible);
    let changed = changed_records(&cache.records, &radii);
    assert!(changed.len() > cache.records.len() - radii.len(), "the second batch must lower some old radii");
    let dirty = pixels_in_supports(&g, &visible, &changed, cache.params.kappa);
    let differ: Vec<usize> = (0..g.pixels.len()).filter(|&i| before[i] != after[i]).collect();
    let missed: Vec<&usize> = differ.iter().filter(|&&i| !dirty[i]).collect();
    eprintln!(
        "{} pixels differ, {} marked, {} missed",
        differ.len(),
        dirty.iter().filter(|&&d| d).count(),
        missed.len()
    );
    assert!(
        !differ.is_empty() && missed.is_empty(),
        "pixels whose interpolation changed outside every changed support: {missed:?}"
    );
    assert!(dirty.iter().filter(|&&d| d).count() < hits.len(), "not every pixel needs a new lookup");
}

#[test]
fn a_build_at_half_scale_is_the_build_of_the_half_size_image() {
    // BuildParams::resolution_scale: the whole build (G-buffer, passes, footprints) at the scaled size, so a 32²
    // image built at 0.5 has the very records of a 16² build with the pass rule scaled to a quarter of the pixels
    // (BuildParams::pass_rule: 4 × the passes, a quarter of the candidates); its final render at 32² still matches
    // the PT's light
    let s = common::load("cornell-box/cornell-box.gltf");
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext {
        scene: &s,
        lights: &l,
        caster: c.as_ref(),
        params: PtParams { seed: 1, ..Default::default() },
        cache: None,
    };
    let mut bp = BuildParams { max_passes: 3, ..Default::default() };
    bp.ic.initial_rays = 256;
    let half = BuildParams { resolution_scale: 0.5, ..bp.clone() };
    assert_eq!(half.pass_rule(32, 32), (12, 25));
    let (small, g16, _) = create_ic(
        &ctx,
        View::new(&cam, 16, 16),
        &BuildParams { max_passes: 12, min_candidates: 25, ..bp.clone() },
        None,
        &(),
    );
    assert_eq!(half.build_size(32, 32), (16, 16));
    assert_eq!(half.build_size(3, 1), (2, 1), "at least one pixel, rounded");
    let (scaled, g, st) = create_ic(&ctx, View::new(&cam, 32, 32), &half, None, &());
    assert_eq!((g.width, g.height, st.pixels), (16, 16, 256), "the build ran at 16²");
    assert_eq!((st.max_passes, st.min_candidates), (12, 25));
    assert_eq!(g.pixels.len(), g16.pixels.len());
    assert_eq!(scaled.records.len(), small.records.len());
    assert!(
        scaled.records.iter().zip(&small.records).all(|(a, b)| a.pos == b.pos && a.e == b.e && a.radius == b.radius),
        "the same records as the 16² build"
    );
    let (full, _, _) = create_ic(&ctx, View::new(&cam, 32, 32), &bp, None, &());
    assert!(
        scaled.records.len() < full.records.len(),
        "fewer records than the full-size build: {} vs {}",
        scaled.records.len(),
        full.records.len()
    );
    let reference = pt::render(&ctx, &cam, 32, 32, Budget::Spp(256), &()).image;
    let img = final_render(&ctx, &scaled, FinalParams::default(), View::new(&cam, 32, 32), Budget::Spp(64), &()).image;
    let mean = |im: &Image| {
        im.data.iter().map(|v| irrcache::reference::sampling::luminance(*v) as f64).sum::<f64>() / im.data.len() as f64
    };
    // (within 2 % with rotational gradients only; the translational extrapolation (× 0.7) over these records, which
    // at 16² span whole walls, measured 2.5 %)
    assert!(
        (mean(&img) - mean(&reference)).abs() < 0.03 * mean(&reference),
        "IC from the half-scale cache: mean {} vs PT {}",
        mean(&img),
        mean(&reference)
    );
}
