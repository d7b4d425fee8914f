//! Stage `pt` (gpu/src/pt.rs, shaders/pt.wgsl): with the same random numbers, ≥ 99 % of pixels within 1e-3 relative
//! at 1 spp; and a per-pixel Z-test against the CPU's mean and variance at 64 spp (≥ 99.7 % of channels |z| < 4).
use super::*;

#[test]
fn path_tracer_matches_the_cpu_sample_for_sample() {
    let Some(ctx) = gpu() else { return };
    for f in [
        "cornell-box/cornell-box.gltf",
        "teapot/utah-teapot.gltf",
        "analytic/sun-plane.gltf",
        "analytic/point-plane.gltf",
    ] {
        sample_for_sample(&ctx, f);
    }
}

/// The glTF features beyond the core (scripts/make_gltf_feature_fixtures.py), each a scene of its own so that
/// `cargo test --test diff -- <feature>` runs it: the same rule as the scenes above.
#[test]
fn spot_light_renders_as_on_the_cpu() {
    let Some(ctx) = gpu() else { return };
    sample_for_sample(&ctx, "analytic/spot-plane.gltf");
}

#[test]
fn texture_transform_and_texcoord_render_as_on_the_cpu() {
    let Some(ctx) = gpu() else { return };
    sample_for_sample(&ctx, "gltf-features/uv-transform.gltf");
    sample_for_sample(&ctx, "gltf-features/texcoord1.gltf");
}

#[test]
fn vertex_colours_render_as_on_the_cpu() {
    let Some(ctx) = gpu() else { return };
    sample_for_sample(&ctx, "gltf-features/vertex-colors.gltf");
}

/// One scene's 24×24 image at 1 spp on both sides with the same random numbers: ≥ 99 % of pixels within 1e-3
/// relative (images and their ×16 difference under target/diff/gpu_pt/ otherwise).
pub(crate) fn sample_for_sample(ctx: &irrcache_gpu::GpuContext, f: &str) {
    let s = common::load(f);
    let gs = GpuScene::upload(ctx, &s).unwrap();
    let cam = s.camera(None).unwrap();
    let (w, h) = (24, 24);
    let params = PtParams { seed: 3, ..Default::default() };
    let cpu = common::render(&s, w, h, Budget::Spp(1), params, CasterKind::default_kind());
    let gpu = stages::pt(ctx, &gs, View::new(&cam, w, h), &params, 1, None).unwrap();
    let close = cpu
        .image
        .data
        .iter()
        .zip(&gpu.image.data)
        .filter(|(a, b)| (**a - **b).abs().max_element() <= 1e-3 * a.max_element().max(1e-2))
        .count();
    eprintln!("{f}: {close} of {} pixels within 1e-3 at 1 spp", w * h);
    if close * 100 < 99 * (w * h) as usize {
        let d = common::artifact_dir("gpu_pt");
        cpu.image.write_exr(&d.join("cpu.exr")).unwrap();
        gpu.image.write_exr(&d.join("gpu.exr")).unwrap();
        metrics::difference(&cpu.image, &gpu.image, 16.0).unwrap().write_png(&d.join("diff16.png"), 0.0).unwrap();
    }
    assert!(close * 100 >= 99 * (w * h) as usize, "{f}: only {close} of {} pixels agree", w * h);
    assert_eq!(gpu.stats.spp, 1);
}

#[test]
fn path_tracer_passes_a_z_test_against_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("cornell-box/cornell-box.gltf");
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let cam = s.camera(None).unwrap();
    let (w, h) = (24, 24);
    // different seeds: independent estimates of the same image
    let cpu = common::render(
        &s,
        w,
        h,
        Budget::Spp(64),
        PtParams { seed: 1, ..Default::default() },
        CasterKind::default_kind(),
    );
    let gpu =
        stages::pt(&ctx, &gs, View::new(&cam, w, h), &PtParams { seed: 2, ..Default::default() }, 64, None).unwrap();
    let pass = metrics::z_test_pass_fraction(&cpu.image, &cpu.variance, &gpu.image, &gpu.variance, 4.0);
    eprintln!("z-test pass {pass:.4}, rays/s {:.3e}", gpu.stats.rays_per_second);
    assert!(pass >= 0.997, "z-test pass fraction {pass}");
    assert!(gpu.stats.rays_closest > (w * h * 64) as u64);
}
