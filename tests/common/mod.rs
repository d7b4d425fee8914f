#![allow(dead_code)]
//! Shared helpers of the integration tests: fixture paths and a one-call render.
use irrcache::reference::{
    accel::{self, CasterKind},
    lights::Lights,
    pt::{self, Budget, PtContext, PtParams, RenderOutput},
    scene::Scene,
};
use std::path::PathBuf;

pub fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel)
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
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/diff").join(test);
    std::fs::create_dir_all(&d).unwrap();
    d
}
