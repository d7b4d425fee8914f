//! GPU stages against their CPU twins, on the same inputs (lavapipe in CI; a real GPU where there is one).
//! Rules, stage by stage:
//! - rng: bit-exact golden vectors;
//! - raycast: same hit/miss; same primitive unless the distances tie; t within 1e-4 relative; occlusion equal —
//!   on ≥ 99.9 % of the rays (GPU float rounding may flip a ray that grazes an edge);
//! - gbuffer: ids equal except at distance ties, positions and normals within 1e-4 (relative to the scene);
//! - pt: with the same random numbers, ≥ 99 % of pixels within 1e-3 relative at 1 spp; and a per-pixel Z-test
//!   against the CPU's mean and variance at 64 spp (≥ 99.7 % of pixel channels with |z| < 4);
//! - ic/discontinuity: pyramids and blends within 1e-5; ic/dither: masks equal but for ≤ 1 threshold flip;
//! - ic/interpolate: lookups within 1e-4 relative, coverage equal but for ≤ 1 pixel at the minimum weight;
//! - ic/evaluate: ≥ 95 % of records with E, HMD and radius within 1e-3 relative and equal sample counts; active
//!   records per round within 2 (f32 vs f64 sums at the threshold); a device that cuts invocations short is caught;
//! - the chain end to end: GPU IC ≥ 50 dB from the CPU IC, ≥ 30 dB from the Mitsuba reference, every stage timed.
//!
//! On a failure a stage test writes cpu.json, gpu.json and diff.json under target/diff/<stage>/. GPU tests fail
//! when CI (env CI) has no adapter; elsewhere they print SKIP and return.
mod common;
use irrcache::reference::stage::Stage;
use irrcache::reference::{
    accel::{self, intersect_triangle, CasterKind, Ray},
    gbuffer::gbuffer,
    glam::Vec3,
    metrics,
    pt::{Budget, PtParams},
    rng::{hash_u32, Rng},
    sampling::uniform_sphere,
};
use irrcache_gpu::{stages, GpuScene};

use common::gpu;

#[test]
fn rng_golden_vectors_on_the_gpu() {
    let Some(ctx) = gpu() else { return };
    let keys: Vec<[u32; 4]> = (0..1000u32).map(|i| [i.wrapping_mul(2654435761), i, i / 7, i % 13]).chain([[0, 0, 0, 0], [0, 0, 1, 0], [u32::MAX; 4]]).collect();
    let got = stages::rng_probe(&ctx, &keys).unwrap();
    for (k, g) in keys.iter().zip(&got) {
        assert_eq!(*g, hash_u32(k[0], k[1], k[2], k[3]), "pcg4d{k:?}");
    }
    // the independent transcription's values (rng.rs GOLDEN; a 4-aligned dimension is lane 0)
    assert_eq!(got[1000], 0x0f02f829);
    assert_eq!(got[1001], 0x2eda6c9d);
}

fn random_rays(lo: Vec3, hi: Vec3, n: u32) -> Vec<Ray> {
    let ext = hi - lo;
    (0..n)
        .map(|i| {
            let mut r = Rng::new(11, i, 0);
            let u = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            let o = if i % 3 == 0 { lo - ext + u * ext * 3.0 } else { lo + u * ext };
            let mut d = uniform_sphere(r.next_2d());
            if i % 5 == 1 {
                d = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][(i / 5 % 6) as usize];
            }
            let mut ray = Ray::new(o, d);
            if i % 7 == 0 {
                ray.tmax = ext.length() * r.next_f32();
            }
            ray
        })
        .collect()
}

#[test]
fn raycast_matches_the_cpu_casters() {
    let Some(ctx) = gpu() else { return };
    for f in ["cornell-box/cornell-box.gltf", "teapot/cornell-box-teapot.gltf"] {
        let s = common::load(f);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let cpu = accel::build(&s, CasterKind::default_kind()).unwrap();
        let (lo, hi) = s.bounds();
        let rays = random_rays(lo, hi, 20_000);
        let (hits, _) = stages::raycast(&ctx, &gs, &rays).unwrap();
        let mut bad = 0;
        for (i, (r, g)) in rays.iter().zip(&hits).enumerate() {
            let c = cpu.closest(r);
            let ok = match c {
                None => g.prim == u32::MAX,
                Some(h) => {
                    g.prim != u32::MAX
                        && (g.t - h.t).abs() <= 1e-4 * h.t.abs().max(1e-3)
                        && (g.prim == h.prim || {
                            let all = Ray { tmin: f32::NEG_INFINITY, tmax: f32::INFINITY, ..*r };
                            intersect_triangle(&all, &s.tri_vertices(g.prim)).is_some_and(|x| (x.0 - h.t).abs() <= 1e-4 * h.t.abs().max(1e-3))
                        })
                }
            };
            let occ_ok = (g.occluded == 1) == cpu.occluded(r);
            if !(ok && occ_ok) {
                bad += 1;
                if bad < 5 {
                    eprintln!("{f} ray {i} {r:?}: cpu {c:?} gpu {g:?} occluded cpu {} gpu {}", cpu.occluded(r), g.occluded);
                }
            }
        }
        assert!(bad * 1000 <= rays.len(), "{f}: {bad} of {} rays disagree", rays.len());
    }
}

#[test]
fn gbuffer_matches_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let cpu = accel::build(&s, CasterKind::default_kind()).unwrap();
    let cam = s.camera(None).unwrap();
    let (w, h) = (48, 48);
    let a = gbuffer(&s, cpu.as_ref(), &cam, w, h);
    let (b, _) = stages::gbuffer(&ctx, &gs, &cam, w, h).unwrap();
    let (lo, hi) = s.bounds();
    let scale = (hi - lo).length();
    let mut bad = 0;
    for (i, (x, y)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let ok = x.prim == y.prim && (x.p() - y.p()).length() <= 1e-4 * scale && (x.n() - y.n()).length() <= 1e-4 && x.material == y.material && ((x.footprint - y.footprint).abs() <= 1e-4 * x.footprint.abs().max(1e-6) || !x.hit())
            || x.hit() && y.hit() && (x.depth - y.depth).abs() <= 1e-4 * x.depth; // a tie: another triangle at the same distance
        if !ok {
            bad += 1;
            eprintln!("pixel {i}: cpu {x:?} gpu {y:?}");
        }
    }
    assert_eq!(bad, 0);
}

#[test]
fn path_tracer_matches_the_cpu_sample_for_sample() {
    let Some(ctx) = gpu() else { return };
    for f in ["cornell-box/cornell-box.gltf", "teapot/utah-teapot.gltf", "analytic/sun-plane.gltf", "analytic/point-plane.gltf"] {
        let s = common::load(f);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let cam = s.camera(None).unwrap();
        let (w, h) = (24, 24);
        let params = PtParams { seed: 3, ..Default::default() };
        let cpu = common::render(&s, w, h, Budget::Spp(1), params, CasterKind::default_kind());
        let gpu = stages::pt(&ctx, &gs, &cam, w, h, &params, 1, None).unwrap();
        let close = cpu.image.data.iter().zip(&gpu.image.data).filter(|(a, b)| (**a - **b).abs().max_element() <= 1e-3 * a.max_element().max(1e-2)).count();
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
}

#[test]
fn path_tracer_passes_a_z_test_against_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("cornell-box/cornell-box.gltf");
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let cam = s.camera(None).unwrap();
    let (w, h) = (24, 24);
    // different seeds: independent estimates of the same image
    let cpu = common::render(&s, w, h, Budget::Spp(64), PtParams { seed: 1, ..Default::default() }, CasterKind::default_kind());
    let gpu = stages::pt(&ctx, &gs, &cam, w, h, &PtParams { seed: 2, ..Default::default() }, 64, None).unwrap();
    let pass = metrics::z_test_pass_fraction(&cpu.image, &cpu.variance, &gpu.image, &gpu.variance, 4.0);
    eprintln!("z-test pass {pass:.4}, rays/s {:.3e}", gpu.stats.rays_per_second);
    assert!(pass >= 0.997, "z-test pass fraction {pass}");
    assert!(gpu.stats.rays_closest > (w * h * 64) as u64);
}

#[test]
fn every_fixture_scene_renders_on_the_gpu() {
    let Some(ctx) = gpu() else { return };
    for f in [
        "cornell-box/cornell-box.gltf",
        "teapot/cornell-box-teapot.gltf",
        "teapot/utah-teapot.gltf",
        "analytic/sky-plane.gltf",
        "analytic/sun-plane.gltf",
        "analytic/point-plane.gltf",
        "analytic/furnace.gltf",
        "analytic/quad-light.gltf",
    ] {
        let s = common::load(f);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let cam = s.camera(None).unwrap();
        let cpu = common::render(&s, 12, 12, Budget::Spp(32), PtParams { seed: 5, ..Default::default() }, CasterKind::default_kind());
        let gpu = stages::pt(&ctx, &gs, &cam, 12, 12, &PtParams { seed: 6, ..Default::default() }, 32, None).unwrap();
        let pass = metrics::z_test_pass_fraction(&cpu.image, &cpu.variance, &gpu.image, &gpu.variance, 4.0);
        assert!(gpu.image.data.iter().all(|v| v.is_finite()), "{f}: non-finite pixels");
        assert!(pass >= 0.99, "{f}: z-test pass {pass}");
    }
}

#[test]
fn cli_renders_on_the_gpu_and_auto_picks_it() {
    let Some(ctx) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    // auto takes a software adapter (the CI's lavapipe) only when it is named
    let named = irrcache_gpu::context::is_software(&ctx.info).then(|| ctx.info.name.clone());
    for b in ["gpu", "auto"] {
        let st = d.join(format!("{b}.json"));
        let adapter: Vec<String> = match (&named, b) {
            (Some(n), "auto") => vec!["--adapter".into(), n.clone()],
            _ => vec![],
        };
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args(["render", "--backend", b, "--width", "16", "--spp", "4", "-q"])
            .args(&adapter)
            .arg("-o")
            .arg(d.join(format!("{b}.exr")))
            .arg("--stats")
            .arg(&st)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
        assert_eq!(v["backend"], "Gpu");
        assert!(v["gpu"]["device"].is_string() && v["pt"]["rays_per_second"].as_f64().unwrap() > 0.0);
        assert!(v["gpu"]["stage_seconds"]["pt"].as_f64().unwrap() > 0.0, "per-stage GPU time: {}", v["gpu"]);
    }
}

/// A small Cornell cache for the final-render tests: (scene, caster, lights, camera, cache).
fn small_cornell_cache(seed: u32, w: u32, h: u32) -> (irrcache::reference::scene::Scene, Box<dyn accel::RayCaster>, irrcache::reference::lights::Lights, irrcache::reference::scene::Camera, irrcache::reference::ic::IrradianceCache) {
    small_cache("cornell-box/cornell-box.gltf", None, seed, w, h)
}

/// The skylight room (sun through a roof opening) under a sky: a cache that holds the environment's light.
const SKY: Option<[f32; 3]> = Some([0.4, 0.5, 0.7]);

/// A small cache of `file` (with `env` as its constant environment, where given).
fn small_cache(file: &str, env: Option<[f32; 3]>, seed: u32, w: u32, h: u32) -> (irrcache::reference::scene::Scene, Box<dyn accel::RayCaster>, irrcache::reference::lights::Lights, irrcache::reference::scene::Camera, irrcache::reference::ic::IrradianceCache) {
    use irrcache::reference::{ic::build::{create_ic, BuildParams}, lights::Lights, pt::PtContext};
    let mut s = common::load(file);
    if let Some(e) = env {
        s.environment = Vec3::from(e);
    }
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let params = PtParams { seed, ..Default::default() };
    let mut bp = BuildParams::default();
    bp.ic.initial_rays = 256;
    bp.ic.max_round_rays = 1024;
    bp.max_passes = 2;
    // with a sky: a cache that holds its light (IcParams::cache_environment)
    bp.ic.cache_environment = env.is_some();
    let (cache, _, _) = create_ic(&PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None }, &cam, w, h, &bp, None, &());
    (s, c, l, cam, cache)
}

#[test]
fn ic_primary_matches_the_cpu_pixel_for_pixel() {
    use irrcache::reference::{ic::primary::{primary_irradiance, PrimaryIrradiance}, pt::PtContext};
    let Some(ctx) = gpu() else { return };
    let (w, h) = (32, 32);
    let (s, c, l, cam, cache0) = small_cornell_cache(4, w, h);
    // both ways of extrapolating: the default (rotational gradient only, no translational gradient to reuse) and
    // with the translational extrapolation (CacheInfo.gradients bit 1)
    for trans in [false, true] {
        let mut cache = cache0.clone();
        cache.params.translational_extrapolation = trans;
        let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
        let cpu = primary_irradiance(&pctx, &cache, &cam, w, h);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
        let gb = stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap();
        let gpu: Vec<PrimaryIrradiance> = ctx.read(&gb, (w * h) as usize).unwrap();
        let rel = |a: &[f32], b: &[f32], scale: f32| a.iter().zip(b).map(|(x, y)| (x - y).abs() / scale).fold(0.0f32, f32::max);
        let bad = common::compare_within(&common::at(Stage::Primary, &format!("translational-{trans}")), &cpu, &gpu, 1, |a, b| {
            let emax = a.e.iter().cloned().fold(1e-3f32, f32::max);
            let gmax = a.grad.iter().flat_map(|g| g[..3].iter()).fold(1e-3f32, |m, v| m.max(v.abs()));
            a.valid == b.valid
                && (a.prim == b.prim || a.valid == 0)
                && rel(&a.pos, &b.pos, 1.0) < 1e-4
                && rel(&a.normal, &b.normal, 1.0) < 1e-4
                && (a.footprint - b.footprint).abs() <= 1e-4 * a.footprint.max(1e-6)
                && rel(&a.e, &b.e, emax) < 1e-4
                && rel(&a.grad.concat(), &b.grad.concat(), gmax) < 1e-3
        });
        let valid = cpu.iter().filter(|p| p.valid == 1).count();
        let with_grad = cpu.iter().filter(|p| p.grad.iter().any(|g| g[..3].iter().any(|v| *v != 0.0))).count();
        eprintln!("ic/primary (translational {trans}): {valid} of {} pixels valid, {with_grad} with a gradient, {bad} differ", w * h);
        // a pixel may differ only where a tie in the BVH or the minimum weight flips; the cache covers the box
        assert!(bad <= 1, "{bad} pixels differ (dump under target/diff/ic_primary)");
        assert!(valid * 10 >= 9 * (w * h) as usize, "only {valid} pixels valid");
        if trans {
            assert!(with_grad * 2 >= valid, "the translational gradient is carried: {with_grad} of {valid}");
        } else {
            assert_eq!(with_grad, 0, "no translational gradient without its extrapolation");
        }
    }
}

/// The IC final render on the GPU against the CPU at 1 spp with the same random numbers: plain (one lookup per
/// cached vertex, one light sample) and with ic/primary and 4 light samples.
fn final_render_both(primary: bool, light_samples: u32) {
    final_render_of("cornell-box/cornell-box.gltf", None, primary, light_samples);
}

fn final_render_of(file: &str, env: Option<[f32; 3]>, primary: bool, light_samples: u32) {
    use irrcache::reference::{ic::primary::primary_irradiance, pt::{self, FinalCache, PtContext}};
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    let (s, c, l, cam, cache) = small_cache(file, env, 4, w, h);
    assert_eq!(cache.params.cache_environment, env.is_some());
    let params = PtParams { seed: 4, ..Default::default() };
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
    let pr = primary_irradiance(&pctx, &cache, &cam, w, h);
    let fc = FinalCache { cache: &cache, primary: primary.then_some(&pr[..]), light_samples, window: None };
    let cpu = pt::render(&PtContext { cache: Some(fc), ..pctx }, &cam, w, h, Budget::Spp(1), &());
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let gp = if primary { Some(stages::ic_primary(&ctx, &gs, &gc, &cam, w, h).unwrap()) } else { None };
    let fin = stages::GpuFinal { cache: &gc, primary: gp.as_ref(), light_samples };
    let gpu = stages::pt_with_cache(&ctx, &gs, Some(&fin), &cam, w, h, &params, 1, None).unwrap();
    let close = cpu.image.data.iter().zip(&gpu.image.data).filter(|(a, b)| (**a - **b).abs().max_element() <= 1e-3 * a.max_element().max(1e-2)).count();
    eprintln!(
        "IC final render (primary {primary}, {light_samples} light samples): {close} of {} pixels within 1e-3; lookups cpu {} gpu {}, reused cpu {} gpu {}, misses cpu {} gpu {}, shadow rays cpu {} gpu {}",
        w * h, cpu.stats.ic_lookups, gpu.stats.ic_lookups, cpu.stats.ic_reused, gpu.stats.ic_reused, cpu.stats.ic_misses, gpu.stats.ic_misses, cpu.stats.rays_shadow, gpu.stats.rays_shadow
    );
    assert!(close * 100 >= 99 * (w * h) as usize, "only {close} of {} pixels agree", w * h);
    // a sample on the border of the reuse test may flip between reuse and lookup under float rounding
    assert!((cpu.stats.ic_lookups as i64 - gpu.stats.ic_lookups as i64).abs() <= 2, "the same vertices look the cache up");
    assert!((cpu.stats.ic_reused as i64 - gpu.stats.ic_reused as i64).abs() <= 2, "the same vertices reuse the pixel's interpolation");
    assert!((cpu.stats.ic_misses as i64 - gpu.stats.ic_misses as i64).abs() <= 2, "misses differ");
    assert!((cpu.stats.rays_shadow as i64 - gpu.stats.rays_shadow as i64).abs() <= 2 * light_samples as i64, "shadow rays differ");
    if primary {
        assert!(cpu.stats.ic_reused > 4 * cpu.stats.ic_lookups, "ic/primary serves most cached vertices (24 px: many edge pixels): {} reused, {} lookups", cpu.stats.ic_reused, cpu.stats.ic_lookups);
    } else {
        assert_eq!(cpu.stats.ic_reused, 0);
    }
}

#[test]
fn ic_final_render_matches_the_cpu_sample_for_sample() {
    final_render_both(false, 1);
}

#[test]
fn ic_final_render_with_primary_and_light_samples_matches_the_cpu() {
    final_render_both(true, 4);
}

#[test]
fn ic_final_render_with_a_cached_glossy_floor_matches_the_cpu() {
    // the floor (GGX α 0.09 over a diffuse base) is cached: its diffuse lobe reads the cache, its BSDF ray counts
    // emission with the whole BSDF and continues with the specular lobe's weight (pt.rs specular_beta)
    // (plain lookups: see the cached-sky case below)
    final_render_of("stability/glossy-floor.gltf", None, false, 1);
    // the teapot (roughness 0.5) under a cached white sky: the specular lobe's ray counts the sky
    final_render_of("teapot/utah-teapot.gltf", Some([1.0, 1.0, 1.0]), false, 1);
}

#[test]
fn the_final_render_fronts_take_one_light_sample_for_a_lone_sun_on_both_backends() {
    // Lights::cached_light_samples on the CPU front, GpuScene::cached_light_samples on the GPU's: with the sky
    // cached, 4 asked light samples at the skylight room's cached vertices are one shadow ray to the sun
    use irrcache::reference::ic::primary::{final_render, FinalParams};
    use irrcache::reference::pt::PtContext;
    let Some(ctx) = gpu() else { return };
    let (w, h) = (24, 24);
    for env in [SKY, None] {
        let (s, c, l, cam, cache) = small_cache("stability/skylight.gltf", env, 4, w, h);
        let params = PtParams { seed: 4, ..Default::default() };
        let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None };
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let mut rays = vec![];
        for light_samples in [1, 4] {
            let fp = FinalParams { light_samples, primary: false };
            let cpu = final_render(&pctx, &cache, fp, &cam, w, h, Budget::Spp(1), &());
            let gpu = stages::ic_final_render(&ctx, &gs, &cache, &fp, &cam, w, h, &params, 1, None).unwrap();
            let cached = cpu.stats.ic_reused + cpu.stats.ic_lookups - cpu.stats.ic_misses;
            eprintln!("env {env:?}, {light_samples} asked: {cached} cached vertices, shadow rays cpu {} gpu {}", cpu.stats.rays_shadow, gpu.stats.rays_shadow);
            assert!(cached > (w * h / 2) as u64, "few cached vertices ({cached})");
            assert!((cpu.stats.rays_shadow as i64 - gpu.stats.rays_shadow as i64).abs() <= 2, "shadow rays differ");
            rays.push((cpu.stats.rays_shadow, gpu.stats.rays_shadow));
        }
        // with the sky cached (or absent) the sun is the only light NEE can pick: 4 asked are 1 taken, on both
        assert_eq!(rays[0], rays[1], "env {env:?}: 4 light samples of a lone sun cast more shadow rays than 1");
        assert!(rays[0].0 > 0, "the sun reaches some cached vertices");
    }
}

#[test]
fn ic_final_render_with_a_cached_sky_matches_the_cpu() {
    // the cache holds the sky's light: NEE at a cached vertex samples the sun only, its BSDF ray counts no sky
    // (plain lookups: whether a border sample reuses its pixel's interpolation flips under float rounding, which
    // the Cornell case covers; here 4 such flips on 24 px would change 9 pixels)
    final_render_of("stability/skylight.gltf", SKY, false, 1);
    final_render_of("stability/skylight.gltf", SKY, false, 4);
}

#[test]
fn auto_falls_back_to_the_cpu_without_an_adapter() {
    // hide every Vulkan driver from the loader: no adapter at all
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let run = |backend: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .args(["render", "--backend", backend, "--width", "8", "--spp", "1", "-o"])
            .arg(d.join(format!("{backend}.exr")))
            .output()
            .unwrap()
    };
    let o = run("auto");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.starts_with("device: CPU") && e.contains("backend auto: no GPU adapter"), "{e}");
    assert!(d.join("auto.exr").exists());
    let o = run("gpu");
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("no GPU adapter"), "{e}");
    assert!(!d.join("gpu.exr").exists());
}

#[test]
fn a_scene_too_big_for_the_device_is_a_named_error() {
    let Some(mut ctx) = gpu() else { return };
    ctx.limits.max_storage_buffer_binding_size = 1024; // pretend a tiny device
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let e = GpuScene::upload(&ctx, &s).err().expect("must not fit");
    let msg = e.to_string();
    assert!(msg.contains("too big") && msg.contains("1024") && msg.contains("bytes"), "{msg}");
}

/// Records at every `step`-th hit pixel of a `px`² G-buffer of the Cornell box, evaluated on the CPU and on the GPU
/// (with a given work split, or the device's default).
fn evaluate_both(ctx: &irrcache_gpu::GpuContext, px: u32, step: usize, params: &irrcache::reference::ic::IcParams, tuning: Option<stages::EvalTuning>, floor: Option<f64>) -> (Vec<irrcache::reference::ic::IcRecord>, irrcache::reference::ic::evaluate::EvalStats, Vec<irrcache::reference::ic::IcRecord>, stages::GpuEvalStats) {
    evaluate_both_of("cornell-box/cornell-box.gltf", None, ctx, px, step, params, tuning, floor)
}

#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn evaluate_both_of(file: &str, env: Option<[f32; 3]>, ctx: &irrcache_gpu::GpuContext, px: u32, step: usize, params: &irrcache::reference::ic::IcParams, tuning: Option<stages::EvalTuning>, floor: Option<f64>) -> (Vec<irrcache::reference::ic::IcRecord>, irrcache::reference::ic::evaluate::EvalStats, Vec<irrcache::reference::ic::IcRecord>, stages::GpuEvalStats) {
    use irrcache::reference::{
        ic::{evaluate::{evaluate, Content}, IcRecord},
        lights::Lights,
        pt::PtContext,
    };
    let mut s = common::load(file);
    if let Some(e) = env {
        s.environment = Vec3::from(e);
    }
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let g = gbuffer(&s, c.as_ref(), &cam, px, px);
    let batch: Vec<IcRecord> = g.pixels.iter().filter(|p| p.hit()).step_by(step).map(|p| IcRecord::new(p.p(), p.n(), 0.01, 0.2)).collect();
    let pt_params = PtParams::default();
    let mut cpu = batch.clone();
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: pt_params, cache: None };
    let cst = evaluate(&mut cpu, 100, &pctx, params, Content::Indirect, floor);
    let gs = GpuScene::upload(ctx, &s).unwrap();
    let mut gpu = batch;
    let st = match tuning {
        Some(t) => stages::ic_evaluate_tuned(ctx, &gs, &mut gpu, 100, params, &pt_params, l.scene_radius, Content::Indirect, floor, t),
        None => stages::ic_evaluate(ctx, &gs, &mut gpu, 100, params, &pt_params, l.scene_radius, Content::Indirect, floor),
    };
    (cpu, cst, gpu, st.unwrap())
}

#[test]
fn ic_record_evaluation_matches_the_cpu() {
    use irrcache::reference::ic::{IcParams, IcRecord};
    let Some(ctx) = gpu() else { return };
    let params = IcParams { initial_rays: 256, max_round_rays: 4096, accuracy: 0.02, ..Default::default() };
    // the device's split, one cell per chunk (a real GPU's split for small batches), and a given error floor
    // (a later batch of the build: 4× the floor the first case derived)
    let mut derived = None;
    for (tuning, factor) in [(None, None), (Some(stages::EvalTuning { slice: 32, invocations: 1 << 18 }), None), (None, Some(4.0))] {
        let floor = factor.map(|f: f64| f * derived.expect("the first case derives the floor"));
        let (cpu, cst, gpu, st) = evaluate_both(&ctx, 12, 3, &params, tuning, floor);
        // the first round's sums set the same floor on both (f32 vs f64 sums)
        assert!(cst.floor > 0.0 && (cst.floor - st.floor).abs() <= 1e-5 * cst.floor, "error floor: cpu {} gpu {}", cst.floor, st.floor);
        if let Some(f) = floor {
            assert_eq!(cst.floor, f, "a given floor is used as given");
        }
        derived.get_or_insert(cst.floor);
        if tuning.is_some() {
            assert!(st.chunks_per_record.iter().all(|&c| c == 512), "{:?}", st.chunks_per_record);
        }
        assert!(st.rounds >= 2, "the test must exercise the active list ({} rounds)", st.rounds);
        // the active list compacted on the GPU: the same records stay active round by round (f32 vs f64 sums may flip
        // a record whose error sits at the threshold: at most 2 per round)
        let cpu_active: Vec<u32> = cst.rounds.iter().map(|r| r.active_records as u32).collect();
        eprintln!("active per round: cpu {cpu_active:?} gpu {:?}", st.active_per_round);
        assert_eq!(cpu_active.len(), st.active_per_round.len(), "rounds");
        assert!(cpu_active.iter().zip(&st.active_per_round).all(|(a, b)| a.abs_diff(*b) <= 2), "active lists differ");
        assert!(st.active_per_round.windows(2).any(|w| w[1] < w[0]), "no record converged: the compaction is not exercised");
        let mut close = 0;
        for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
            let rel = |x: f32, y: f32| (x - y).abs() / x.abs().max(1e-6);
            let e_ok = (0..3).all(|k| rel(a.e[k], b.e[k]) <= 1e-3 || (a.e[k] - b.e[k]).abs() < 1e-5);
            let ok = e_ok && a.samples == b.samples && rel(a.hmd, b.hmd) <= 1e-3 && rel(a.r_unclamped, b.r_unclamped) <= 1e-3;
            if ok {
                close += 1;
            } else {
                eprintln!("record {i}: cpu e {:?} n {} hmd {} r {} | gpu e {:?} n {} hmd {} r {}", a.e, a.samples, a.hmd, a.r_unclamped, b.e, b.samples, b.hmd, b.r_unclamped);
            }
        }
        eprintln!("ic/evaluate: {close} of {} records agree, {} rounds, {} rays per invocation, chunks per record {:?}", cpu.len(), st.rounds, st.rays_per_invocation, st.chunks_per_record);
        if close * 100 < 95 * cpu.len() {
            let v = |r: &[IcRecord]| r.iter().map(|x| (x.e, x.samples, x.hmd, x.r_unclamped)).collect::<Vec<_>>();
            common::compare(&common::at(Stage::Evaluate, "records"), &v(&cpu), &v(&gpu), |a, b| a == b);
        }
        assert!(close * 100 >= 95 * cpu.len(), "only {close} of {} records agree", cpu.len());
    }
}

#[test]
fn ic_end_to_end_on_the_gpu_matches_the_cpu_and_the_reference() {
    let Some(_ctx) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let run = |b: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args(["render", "--method", "ic", "--backend", b, "--width", "32", "--spp", "64", "-q", "--ic-rays", "512", "--ic-max-rays", "2048", "-o"])
            .arg(d.join(format!("{b}.exr")))
            .arg("--stats")
            .arg(d.join(format!("{b}.json")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        if b == "gpu" {
            // every stage of the chain ran on the GPU (timestamped), not on a CPU fallback
            let v: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("gpu.json")).unwrap()).unwrap();
            for stage in ["ic/discontinuity", "ic/dither", "ic/interpolate", "ic/world", "ic/evaluate", "pt"] {
                assert!(v["gpu"]["stage_seconds"][stage].as_f64().is_some_and(|s| s > 0.0), "{stage} did not run on the GPU: {}", v["gpu"]["stage_seconds"]);
            }
            assert!(v["ic"]["build"]["passes"].as_array().unwrap().iter().any(|p| p["world_records"].as_u64().unwrap() > 0), "the world-space stage added no records");
        }
        irrcache::reference::image::Image::read_exr(&d.join(format!("{b}.exr"))).unwrap()
    };
    let (g, c) = (run("gpu"), run("cpu"));
    let same = metrics::psnr_linear(&g, &c);
    // against the Mitsuba reference, downsampled 64 -> 32 by 2x2 means
    let m = irrcache::reference::image::Image::read_exr(&common::fixture("cornell-box/reference/mitsuba-64-mean.exr")).unwrap();
    let mut r = irrcache::reference::image::Image::new(32, 32);
    for y in 0..32 {
        for x in 0..32 {
            r.data[(y * 32 + x) as usize] = (m.get(2 * x, 2 * y) + m.get(2 * x + 1, 2 * y) + m.get(2 * x, 2 * y + 1) + m.get(2 * x + 1, 2 * y + 1)) * 0.25;
        }
    }
    let vs_ref = metrics::psnr_linear(&g, &r);
    eprintln!("GPU IC vs CPU IC {same:.1} dB, GPU IC vs Mitsuba {vs_ref:.1} dB");
    if same < 50.0 {
        let px = |im: &irrcache::reference::image::Image| im.data.iter().map(|v| v.to_array()).collect::<Vec<_>>();
        common::compare("ic_end_to_end/image", &px(&c), &px(&g), |a, b| (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-3 * a[k].abs().max(1e-2)));
    }
    assert!(same >= 50.0, "GPU and CPU IC differ: {same:.1} dB");
    // measured 33.0 dB (64 spp of direct-light noise at 32 px); the CPU IC reaches the same, see ic_pipeline.rs for 1024 spp
    assert!(vs_ref >= 30.0, "GPU IC vs reference {vs_ref:.1} dB");
}

#[test]
fn ic_record_evaluation_with_a_cached_sky_matches_the_cpu() {
    // hemisphere rays that miss count the sky (IcParams::cache_environment); without it they count nothing
    use irrcache::reference::ic::IcParams;
    let Some(ctx) = gpu() else { return };
    let mut e_sum = [0.0f64; 2];
    for (k, cache_environment) in [true, false].into_iter().enumerate() {
        let params = IcParams { initial_rays: 256, max_round_rays: 1024, accuracy: 0.05, cache_environment, ..Default::default() };
        let (cpu, _, gpu_r, _) = evaluate_both_of("stability/skylight.gltf", SKY, &ctx, 12, 5, &params, None, None);
        let bad = common::compare_within(&common::at(Stage::Evaluate, "sky"), &cpu.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(), &gpu_r.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(), cpu.len() / 20, |a, b| a.1 == b.1 && (0..3).all(|c| (a.0[c] - b.0[c]).abs() <= 1e-3 * a.0[c].abs().max(1e-3)));
        assert!(bad <= cpu.len() / 20, "{bad} of {} records differ (cache_environment {cache_environment})", cpu.len());
        e_sum[k] = cpu.iter().map(|r| r.e[2] as f64).sum();
    }
    assert!(e_sum[0] > 1.2 * e_sum[1], "the sky adds light to the records: {} vs {}", e_sum[0], e_sum[1]);
}

#[test]
fn ic_record_evaluation_survives_invocations_cut_short() {
    // one chunk per record (all its cells in one invocation) at 1024 rays per dispatch: lavapipe cuts such
    // invocations short (it stops after a few hundred paths); the stage must notice (rays counted vs planned), redo
    // the batch with smaller slices and still equal the CPU
    use irrcache::reference::ic::IcParams;
    let Some(ctx) = gpu() else { return };
    let params = IcParams { initial_rays: 2048, max_round_rays: 2048, accuracy: 0.02, ..Default::default() };
    let (cpu, _, gpu_r, st) = evaluate_both(&ctx, 6, 1, &params, Some(stages::EvalTuning { slice: 1024, invocations: 1 }), None);
    assert_eq!(st.chunks_per_record, vec![1], "the test wants one chunk per record");
    eprintln!("{} rays per invocation after retries", st.rays_per_invocation);
    let bad = common::compare_within(&common::at(Stage::Evaluate, "cut_short"), &cpu.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(), &gpu_r.iter().map(|r| (r.e, r.samples)).collect::<Vec<_>>(), cpu.len() / 20, |a, b| a.1 == b.1 && (0..3).all(|k| (a.0[k] - b.0[k]).abs() <= 1e-3 * a.0[k].abs().max(1e-3)));
    assert!(bad <= cpu.len() / 20, "{bad} of {} records differ", cpu.len());
}

#[test]
fn ic_lookups_on_the_gpu_match_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("cornell-box/cornell-box.gltf");
    let cam = s.camera(None).unwrap();
    let b = irrcache::bench::lookups_on(&s, &cam, 48, 48, 2, 5000, 128, CasterKind::default_kind(), Some(&ctx)).unwrap();
    for r in &b.runs {
        let d = r.gpu_max_rel_diff.unwrap();
        assert!(d < 1e-4, "clamping {}: GPU lookups differ from the CPU's by {d}", r.validity_clamping);
        assert!(r.gpu_ns_per_lookup.unwrap() > 0.0);
    }
}

#[test]
fn geometry_discontinuity_and_dithering_match_the_cpu() {
    use irrcache::reference::ic::{build::BuildParams, discontinuity::{blend, geometry_pyramid}, dither::dither};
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
            let bad = common::compare(&common::at(Stage::Discontinuity, &format!("geometry/level{l}")), &a.data, &b2.data, close);
            assert_eq!(bad, 0, "{f}: level {l}: {bad} map values differ");
        }
        let bad = common::compare(&common::at(Stage::Discontinuity, "geometry/blend"), &b.data, &gb.data, close);
        assert_eq!(bad, 0, "{f}: blended map differs at {bad} pixels");
        let cpu_mask: Vec<bool> = (0..g.pixels.len()).map(|i| sel.binary_search(&(i as u32)).is_ok()).collect();
        let diff = common::compare_within(&common::at(Stage::Dither, "geometry"), &cpu_mask, &gmask, 1, |a, b| a == b);
        assert!(diff <= 1, "{f}: {diff} dither selections differ ({} selected on the CPU)", sel.len());
        assert!(sel.len() > 20);
    }
}

#[test]
fn irradiance_discontinuity_and_dithering_match_the_cpu() {
    use irrcache::reference::{
        ic::{build::{create_ic, BuildParams}, discontinuity::{blend, irradiance_pyramid}, dither::dither},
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
    let (cache, g, _) = create_ic(&pctx, &cam, w, h, &bp, None, &());
    let visible: Vec<bool> = g.pixels.iter().map(|p| p.hit()).collect();
    let looks: Vec<(f32, bool)> = g.pixels.iter().map(|p| if p.hit() { let lk = cache.lookup(p.p(), p.n()); (luminance(lk.e), lk.hit(&cache.params)) } else { (0.0, false) }).collect();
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
        let bad = common::compare_within(&common::at(Stage::Interpolate, "image"), &looks, &gl, 1, |a, b| (a.0 - b.0).abs() <= 1e-4 * a.0.abs().max(1e-3) && a.1 == b.1);
        assert!(bad <= 1, "{bad} interpolated pixels differ");
    }
    let pyr = irradiance_pyramid(w, h, &e, &covered, &visible, &bp.disc);
    let b = blend(&pyr);
    let mut dp = bp.irradiance_dither.clone();
    dp.density = 0.3;
    let all = vec![true; g.pixels.len()];
    let sel = dither(&pyr, &b, &dp, &all, 5, 2);
    let (gp, gb, gmask) = stages::ic_irradiance_dither(&ctx, w, h, &e, &covered, &visible, &bp.disc, &dp, 5, 2).unwrap();
    let close = |x: &f32, y: &f32| (x - y).abs() <= 1e-5;
    for (lv, (a, b2)) in pyr.levels.iter().zip(&gp.levels).enumerate() {
        let bad = common::compare(&common::at(Stage::Discontinuity, &format!("irradiance/level{lv}")), &a.data, &b2.data, close);
        assert_eq!(bad, 0, "level {lv}: {bad} map values differ");
    }
    assert_eq!(common::compare(&common::at(Stage::Discontinuity, "irradiance/blend"), &b.data, &gb.data, close), 0, "blended maps differ");
    let cpu_mask: Vec<bool> = (0..g.pixels.len()).map(|i| sel.binary_search(&(i as u32)).is_ok()).collect();
    let diff = common::compare_within(&common::at(Stage::Dither, "irradiance"), &cpu_mask, &gmask, 1, |a, b| a == b);
    assert!(diff <= 1, "{diff} dither selections differ ({} selected)", sel.len());
}

#[test]
fn the_resident_cache_takes_insertion_deltas_and_equals_a_fresh_upload() {
    // stage ic/interpolate's input on the GPU (gpu/src/ic/cache.rs): a cache synced after an insertion holds the
    // same bytes as one uploaded whole, writes only the new records (and what the clamps and the octree changed),
    // writes nothing when nothing changed, and grows its buffers when they fill
    use irrcache::reference::ic::{octree::OctNode, IcRecord, IrradianceCache};
    let Some(ctx) = gpu() else { return };
    let (_, _, _, _, built) = small_cornell_cache(6, 24, 24);
    let all = built.records.clone();
    assert!(all.len() >= 40, "{} records", all.len());
    let (k1, k2) = (all.len() / 3, 2 * all.len() / 3);
    let mut cache = IrradianceCache::new(built.params.clone());
    cache.insert_evaluated(all[..k1].to_vec());
    let mut gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let size = std::mem::size_of::<IcRecord>() as u64;
    let device_equals = |gc: &stages::GpuCache, cache: &IrradianceCache| {
        let [r, n, f, _] = gc.buffers();
        let recs: Vec<IcRecord> = ctx.read(r, cache.records.len()).unwrap();
        let nodes: Vec<OctNode> = ctx.read(n, cache.octree.nodes.len()).unwrap();
        let refs: Vec<u32> = ctx.read(f, cache.octree.refs.len()).unwrap();
        bytemuck::cast_slice::<IcRecord, u8>(&recs) == bytemuck::cast_slice::<IcRecord, u8>(&cache.records) && bytemuck::cast_slice::<OctNode, u8>(&nodes) == bytemuck::cast_slice::<OctNode, u8>(&cache.octree.nodes) && refs == cache.octree.refs
    };
    assert!(device_equals(&gc, &cache));
    // the first insertion after the upload: at least the new records, less than the whole cache again
    cache.insert_evaluated(all[k1..k2].to_vec());
    let st = gc.sync(&ctx, &cache).unwrap();
    let whole = cache.records.len() as u64 * size + std::mem::size_of_val(cache.octree.nodes.as_slice()) as u64 + 4 * cache.octree.refs.len() as u64;
    eprintln!("sync of {} new records: {st:?}; a whole upload is {whole} bytes", k2 - k1);
    assert!(st.bytes >= (k2 - k1) as u64 * size && st.bytes < whole, "{st:?}");
    assert_eq!(gc.records(), k2);
    assert!(device_equals(&gc, &cache), "the synced cache differs from the host's");
    assert_eq!(gc.sync(&ctx, &cache).unwrap().bytes, 0, "nothing changed, nothing written");
    // the lookups through the synced cache are those through a fresh upload, bit for bit
    cache.insert_evaluated(all[k2..].to_vec());
    gc.sync(&ctx, &cache).unwrap();
    let fresh = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let q: Vec<(Vec3, Vec3)> = all.iter().step_by(3).map(|r| (r.p() + Vec3::splat(0.01), r.n())).collect();
    let (a, _) = stages::ic_lookups(&ctx, &gc, &q, 1).unwrap();
    let (b, _) = stages::ic_lookups(&ctx, &fresh, &q, 1).unwrap();
    assert!(a.iter().zip(&b).all(|(x, y)| bytemuck::bytes_of(x) == bytemuck::bytes_of(y)));
    // a cache past the buffer's capacity grows it (a new bind group) and still matches
    while cache.records.len() <= gc.record_capacity() {
        cache.insert_evaluated(all.clone());
    }
    let st = gc.sync(&ctx, &cache).unwrap();
    assert!(st.grown > 0, "{st:?}");
    assert!(device_equals(&gc, &cache));
    assert!(a.iter().filter(|v| v[3] > 0.0).count() * 2 > q.len(), "the lookups find records");
}
