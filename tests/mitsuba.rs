//! Our path tracer against an independent renderer: Mitsuba 3.9 (`scalar_rgb`, path, max_depth 4, box filter),
//! rendering the same Cornell box fixture at matched settings (scripts/mitsuba_reference.py wrote the committed
//! mean and standard-error EXRs from 16 × 8192 spp). The test needs no Mitsuba.
//! Rules: a per-pixel-channel Z-test (|Δ| / sqrt(σ²_ours + σ²_mitsuba) < 4) passes on ≥ 99.7 % of channels;
//! the image means agree within 4 combined standard errors; PSNR (linear) ≥ 40 dB.
mod common;
use irrcache::reference::{
    accel::CasterKind,
    glam::Vec3,
    image::Image,
    metrics,
    pt::{Budget, PtParams},
};

#[test]
fn cornell_box_matches_mitsuba3() {
    let mean = Image::read_exr(&common::fixture("cornell-box/reference/mitsuba-64-mean.exr")).unwrap();
    let se = Image::read_exr(&common::fixture("cornell-box/reference/mitsuba-64-stderr.exr")).unwrap();
    let var_m = Image { data: se.data.iter().map(|s| *s * *s).collect(), ..se.clone() };
    let scene = common::load("cornell-box/cornell-box.gltf");
    let out = common::render(&scene, 64, 64, Budget::Spp(1024), PtParams::default(), CasterKind::default_kind());
    let pass = metrics::z_test_pass_fraction(&out.image, &out.variance, &mean, &var_m, 4.0);
    let psnr = metrics::psnr_linear(&out.image, &mean);
    let n = out.image.data.len() as f32;
    let se_ours = out.variance.data.iter().fold(Vec3::ZERO, |a, v| a + *v).powf(0.5) / n;
    let se_m = var_m.data.iter().fold(Vec3::ZERO, |a, v| a + *v).powf(0.5) / n;
    let (a, b) = (out.image.mean(), mean.mean());
    let report =
        format!("z-test pass {:.4}, PSNR {psnr:.2} dB, means ours {a} mitsuba {b} (se {se_ours} / {se_m})", pass);
    eprintln!("{report}");
    if pass < 0.997 || psnr < 40.0 {
        let d = common::artifact_dir("mitsuba");
        out.image.write_exr(&d.join("ours.exr")).unwrap();
        metrics::difference(&out.image, &mean, 16.0).unwrap().write_png(&d.join("diff16.png"), 0.0).unwrap();
    }
    assert!(pass >= 0.997, "{report}");
    assert!(psnr >= 40.0, "{report}");
    for k in 0..3 {
        let tol = 4.0 * (se_ours[k].powi(2) + se_m[k].powi(2)).sqrt();
        assert!((a[k] - b[k]).abs() <= tol, "channel {k}: {report}");
    }
}
