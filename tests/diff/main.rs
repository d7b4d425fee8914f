//! GPU stages against their CPU twins on the same inputs (lavapipe in CI; a real GPU where there is one), one
//! module per stage under the stage's name (`reference::stage::Stage`): `rng`, `raycast`, `gbuffer`, `pt`,
//! `ic_discontinuity` (with `ic/dither`), `ic_interpolate`, `ic_world`, `ic_evaluate`, `ic_refine`, `ic_reuse`, `ic_primary`, `sort`, and
//! `pipeline` for the chain end to end. Each module states its rules. One test binary, not one per stage: each
//! binary links wgpu and Embree, and CI builds them all.
//!
//! On a failure a stage check (`common::check_stage`) writes cpu.json, gpu.json and diff.json under
//! target/diff/<stage>/<what>/. GPU tests fail when CI (env CI) has no adapter; elsewhere they print SKIP and return.
#[path = "../common/mod.rs"]
mod common;
mod gbuffer;
mod ic_discontinuity;
mod ic_evaluate;
mod ic_interpolate;
mod ic_primary;
mod ic_refine;
mod ic_reuse;
mod ic_world;
mod pipeline;
mod pt;
mod raycast;
mod rng;
mod sort;

use irrcache::reference::ic::View;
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

/// A small Cornell cache for the final-render tests: (scene, caster, lights, camera, cache).
fn small_cornell_cache(
    seed: u32,
    w: u32,
    h: u32,
) -> (
    irrcache::reference::scene::Scene,
    Box<dyn accel::RayCaster>,
    irrcache::reference::lights::Lights,
    irrcache::reference::scene::Camera,
    irrcache::reference::ic::IrradianceCache,
) {
    small_cache("cornell-box/cornell-box.gltf", None, seed, w, h)
}

/// The skylight room (sun through a roof opening) under a sky: a cache that holds the environment's light.
const SKY: Option<[f32; 3]> = Some([0.4, 0.5, 0.7]);

/// A fixture (with `env` as its constant environment, where given), its CPU caster, lights and camera.
fn fixture_scene(
    file: &str,
    env: Option<[f32; 3]>,
) -> (
    irrcache::reference::scene::Scene,
    Box<dyn accel::RayCaster>,
    irrcache::reference::lights::Lights,
    irrcache::reference::scene::Camera,
) {
    let mut s = common::load(file);
    if let Some(e) = env {
        s.environment = Vec3::from(e);
    }
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = irrcache::reference::lights::Lights::new(&s);
    let cam = s.camera(None).unwrap();
    (s, c, l, cam)
}

/// A small cache of `file` (with `env` as its constant environment, where given).
fn small_cache(
    file: &str,
    env: Option<[f32; 3]>,
    seed: u32,
    w: u32,
    h: u32,
) -> (
    irrcache::reference::scene::Scene,
    Box<dyn accel::RayCaster>,
    irrcache::reference::lights::Lights,
    irrcache::reference::scene::Camera,
    irrcache::reference::ic::IrradianceCache,
) {
    use irrcache::reference::{
        ic::build::{create_ic, BuildParams},
        pt::PtContext,
    };
    let (s, c, l, cam) = fixture_scene(file, env);
    let params = PtParams { seed, ..Default::default() };
    let mut bp = BuildParams::default();
    bp.ic.initial_rays = 256;
    bp.ic.max_round_rays = 1024;
    bp.max_passes = 2;
    // with a sky: a cache that holds its light (IcParams::cache_environment)
    bp.ic.cache_environment = env.is_some();
    let (cache, _, _) = create_ic(
        &PtContext { scene: &s, lights: &l, caster: c.as_ref(), params, cache: None },
        View::new(&cam, w, h),
        &bp,
        None,
        &(),
    );
    (s, c, l, cam, cache)
}

#[test]
#[should_panic(expected = "1 of 3 elements differ")]
fn a_stage_check_fails_past_its_allowance_and_names_its_dump() {
    // the helper every stage module asserts through: one element over the allowance fails (and dumps)
    common::check_stage(Stage::Sort, "self-check", &[1u32, 2, 3], &[1, 2, 4], 0, |a, b| a == b);
}
