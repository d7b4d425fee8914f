#![allow(dead_code)]
//! Shared helpers of the integration tests: fixture paths and a one-call render.
use irrcache::reference::{
    accel::{self, CasterKind},
    lights::Lights,
    pt::{self, Budget, PtContext, PtParams, RenderOutput},
    scene::Scene,
};
use std::path::PathBuf;

pub mod hand;

/// The GPU of the GPU tests (`IRRCACHE_ADAPTER` picks one). They fail when CI (env CI) has no adapter; elsewhere
/// they print SKIP and return.
pub fn gpu() -> Option<irrcache_gpu::GpuContext> {
    match irrcache_gpu::GpuContext::new(std::env::var("IRRCACHE_ADAPTER").ok().as_deref()) {
        Ok(c) => {
            eprintln!("GPU: {}", c.describe());
            Some(c)
        }
        Err(e) => {
            if std::env::var_os("CI").is_some() {
                panic!("CI has no usable GPU adapter ({e}); install mesa-vulkan-drivers (scripts/setup.sh does)");
            }
            eprintln!("SKIP: no GPU adapter ({e})");
            None
        }
    }
}

/// The checkout the tests read fixtures from: where they were built, or `IRRCACHE_ROOT` for a test binary carried
/// to another machine (`scripts/gpu-pack.sh`; the device runs it from its copy of the tree).
pub fn root() -> PathBuf {
    std::env::var_os("IRRCACHE_ROOT").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

pub fn fixture(rel: &str) -> PathBuf {
    root().join("fixtures").join(rel)
}

pub fn load(rel: &str) -> Scene {
    Scene::load(&fixture(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

pub fn render(scene: &Scene, w: u32, h: u32, budget: Budget, params: PtParams, kind: CasterKind) -> RenderOutput {
    let caster = accel::build(scene, kind).unwrap();
    let lights = Lights::new(scene);
    let cam = scene.camera(None).unwrap();
    let ctx = PtContext { scene, lights: &lights, caster: caster.as_ref(), params, cache: None };
    pt::render(&ctx, &cam, w, h, budget, &())
}

/// Where a failing image test leaves its images for a person to open.
pub fn artifact_dir(test: &str) -> PathBuf {
    let d = root().join("target/diff").join(test);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The dump name of one check of a stage: `target/diff/<stage dir>/<what>` (`stage::Stage::dir`).
pub fn at(stage: irrcache::reference::stage::Stage, what: &str) -> String {
    format!("{}/{what}", stage.dir())
}

/// A differential test's failure evidence: both outputs and their difference under `target/diff/<stage>/`
/// (JSON, one value per line of the arrays), so a person can see which elements differ. Returns the directory.
pub fn dump_diff<T: serde::Serialize>(stage: &str, cpu: &[T], gpu: &[T], diff: &[serde_json::Value]) -> PathBuf {
    let d = artifact_dir(stage);
    let w = |name: &str, v: &serde_json::Value| {
        std::fs::write(d.join(name), serde_json::to_string_pretty(v).unwrap()).unwrap()
    };
    w("cpu.json", &serde_json::to_value(cpu).unwrap());
    w("gpu.json", &serde_json::to_value(gpu).unwrap());
    w("diff.json", &serde_json::Value::Array(diff.to_vec()));
    d
}

/// Element-by-element comparison of two lists with a rule; on any difference, dump both and the differing
/// elements (index, cpu, gpu) and return how many differ.
pub fn compare<T: serde::Serialize + std::fmt::Debug>(
    stage: &str,
    cpu: &[T],
    gpu: &[T],
    same: impl Fn(&T, &T) -> bool,
) -> usize {
    compare_within(stage, cpu, gpu, 0, same)
}

/// `compare`, dumping only when more than `allowed` elements differ (rules that tolerate a few threshold flips).
pub fn compare_within<T: serde::Serialize + std::fmt::Debug>(
    stage: &str,
    cpu: &[T],
    gpu: &[T],
    allowed: usize,
    same: impl Fn(&T, &T) -> bool,
) -> usize {
    let mut diff = Vec::new();
    for i in 0..cpu.len().max(gpu.len()) {
        let (a, b) = (cpu.get(i), gpu.get(i));
        let ok = matches!((a, b), (Some(x), Some(y)) if same(x, y));
        if !ok {
            diff.push(serde_json::json!({ "index": i, "cpu": a.map(|x| format!("{x:?}")), "gpu": b.map(|x| format!("{x:?}")) }));
        }
    }
    if diff.len() > allowed {
        let d = dump_diff(stage, cpu, gpu, &diff);
        eprintln!(
            "{stage}: {} of {} elements differ; outputs in {}",
            diff.len(),
            cpu.len().max(gpu.len()),
            d.display()
        );
    }
    diff.len()
}

/// One differential check of a stage: `cpu` and `gpu` element by element under `rule`, at most `allowed` of them
/// differing (rules that tolerate a few threshold flips); past that, cpu.json, gpu.json and diff.json under
/// `target/diff/<stage>/<what>/` and a failure that names them. Returns how many differ.
pub fn check_stage<T: serde::Serialize + std::fmt::Debug>(
    stage: irrcache::reference::stage::Stage,
    what: &str,
    cpu: &[T],
    gpu: &[T],
    allowed: usize,
    rule: impl Fn(&T, &T) -> bool,
) -> usize {
    let at = at(stage, what);
    let bad = compare_within(&at, cpu, gpu, allowed, rule);
    assert!(bad <= allowed, "{} ({what}): {bad} of {} elements differ, {allowed} allowed; cpu.json, gpu.json and diff.json are in target/diff/{at}", stage.id(), cpu.len().max(gpu.len()));
    bad
}

/// Records on the Cornell box seen from the camera, `step` pixels apart on a w × w grid (radii 0.01 to 0.2).
pub fn cornell_records(
    s: &Scene,
    c: &dyn accel::RayCaster,
    w: u32,
    step: usize,
) -> Vec<irrcache::reference::ic::IcRecord> {
    let cam = s.camera(None).unwrap();
    let mut out = vec![];
    for i in (0..w * w).step_by(step) {
        let (x, y) = (i % w, i / w);
        let ray = accel::Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, w, w));
        if let Some(hit) = c.closest(&ray) {
            let sh = s.surface(&ray, &hit);
            let n = if sh.ng.dot(ray.dir) > 0.0 { -sh.ng } else { sh.ng };
            out.push(irrcache::reference::ic::IcRecord::new(sh.p, n, 0.01, 0.2));
        }
    }
    out
}
