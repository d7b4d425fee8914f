//! The final gather (`IcParams::gather`): the final render path traces one diffuse bounce and reads the cache at
//! the next diffuse vertex, whose records hold the bounces left. The image must sum the same bounces as the path
//! tracer: its mean matches PT's, and a cache whose records hold one bounce too many (built without the offset)
//! is measurably brighter, so the check can fail. Per pixel, its error falls with the samples (no cache floor).
mod common;
use irrcache::reference::{
    accel::{self, CasterKind},
    ic::{
        build::{create_ic, BuildParams},
        primary::{final_render, FinalParams},
        IrradianceCache, View,
    },
    image::Image,
    lights::Lights,
    metrics,
    pt::{self, Budget, PtContext, PtParams},
    sampling::luminance,
};

const W: u32 = 32;

fn mean_lum(img: &Image) -> f64 {
    luminance(img.mean()) as f64
}

fn build(ctx: &PtContext, view: View, gather: u32) -> IrradianceCache {
    let mut bp = BuildParams::default();
    bp.ic.initial_rays = 256;
    bp.max_passes = 2;
    bp.ic.gather = gather;
    create_ic(ctx, view, &bp, None, &()).0
}

#[test]
fn a_final_gather_sums_the_path_tracers_bounces_and_converges_with_the_samples() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (c, l) = (accel::build(&s, CasterKind::default_kind()).unwrap(), Lights::new(&s));
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let view = View::new(&cam, W, W);
    let reference = pt::render(
        &PtContext { params: PtParams { seed: 77, ..Default::default() }, ..ctx },
        &cam,
        W,
        W,
        Budget::Spp(2048),
        &(),
    )
    .image;
    let gathered = build(&ctx, view, 1);
    assert_eq!(gathered.params.gather, 1);
    let fp = FinalParams::default();
    let at = |cache: &IrradianceCache, spp: u32| final_render(&ctx, cache, fp, view, Budget::Spp(spp), &());
    let g64 = at(&gathered, 64);
    assert!(
        g64.stats.ic_lookups > 0 && g64.stats.ic_reused == 0,
        "a gather looks the cache up at secondary vertices only: {} lookups, {} reused",
        g64.stats.ic_lookups,
        g64.stats.ic_reused
    );
    let ratio = mean_lum(&g64.image) / mean_lum(&reference);
    // the records hold one bounce fewer: the same light as the path tracer's two diffuse bounces
    assert!((ratio - 1.0).abs() < 0.005, "gathered mean / PT mean = {ratio:.4}");
    // the same records holding one bounce too many (evaluated without the offset) are read after the gather:
    // a third bounce of light, which this check must see
    let mut extra = build(&ctx, view, 0);
    extra.params.gather = 1;
    let too_bright = mean_lum(&at(&extra, 64).image) / mean_lum(&reference);
    assert!(too_bright > ratio + 0.01, "a cache with one bounce too many reads {too_bright:.4} (gathered {ratio:.4})");
    // no cache floor: 4× the samples take the gathered image ≥ 3 dB closer to the reference (PT's own rate: 6 dB)
    let (p64, p256) =
        (metrics::psnr_linear(&g64.image, &reference), metrics::psnr_linear(&at(&gathered, 256).image, &reference));
    eprintln!("gathered/PT mean {ratio:.4}, one bounce too many {too_bright:.4}; PSNR {p64:.2} dB at 64 spp, {p256:.2} dB at 256 spp");
    assert!(p256 >= p64 + 3.0, "gathered PSNR {p64:.2} dB at 64 spp, {p256:.2} dB at 256 spp");
}
