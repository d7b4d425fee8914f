//! Bad input gets a clear error naming the problem, or a documented warning — never a panic, never a
//! half-written output (the CLI cases run the binary).
mod common;
use irrcache::reference::scene::{Scene, SceneError};
use std::process::Command;

fn err(rel: &str) -> SceneError {
    match Scene::load(&common::fixture(rel)) {
        Ok(_) => panic!("{rel} loaded, but it must fail"),
        Err(e) => e,
    }
}

#[test]
fn missing_file_is_named() {
    let e = err("bad/no-such-scene.gltf");
    assert!(matches!(e, SceneError::NotFound(_)));
    assert!(e.to_string().contains("no-such-scene.gltf"), "{e}");
}

#[test]
fn broken_gltf_is_named() {
    let e = err("bad/broken.gltf");
    assert!(matches!(e, SceneError::Gltf { .. }), "{e:?}");
    assert!(e.to_string().contains("broken.gltf"), "{e}");
}

#[test]
fn undecodable_texture_is_named() {
    let e = err("bad/bad-texture.gltf");
    assert!(matches!(e, SceneError::Texture { .. }), "{e:?}");
    assert!(e.to_string().contains("not-a-png.png"), "{e}");
}

#[test]
fn missing_buffer_is_named() {
    let e = err("bad/missing-buffer.gltf");
    assert!(matches!(e, SceneError::Buffer { .. }), "{e:?}");
    assert!(e.to_string().contains("does-not-exist.bin"), "{e}");
}

#[test]
fn non_finite_vertices_are_dropped_and_counted() {
    let s = common::load("bad/nan-vertices.gltf");
    assert_eq!(s.stats.dropped_non_finite, 2);
    assert_eq!(s.triangles.len(), 2, "the plane's two triangles stay");
    assert!(s.stats.warnings.iter().any(|w| w.contains("NaN")));
    let out = common::render(&s, 8, 8, irrcache::reference::pt::Budget::Spp(4), Default::default(), irrcache::reference::accel::CasterKind::default_kind());
    assert!(out.image.data.iter().all(|v| v.is_finite()));
}

#[test]
fn degenerate_triangles_are_dropped_and_counted() {
    let s = common::load("bad/degenerate.gltf");
    assert_eq!(s.stats.dropped_degenerate, 3);
    assert_eq!(s.triangles.len(), 2);
    assert!(s.stats.warnings.iter().any(|w| w.contains("degenerate")));
    let e = err("bad/only-degenerate.gltf");
    assert!(matches!(e, SceneError::Empty { dropped: 1, .. }), "{e:?}");
}

#[test]
fn sliver_triangles_shade_without_nan() {
    use irrcache::reference::{accel::{self, CasterKind, Ray}, glam::Vec3};
    let s = common::load("bad/sliver.gltf");
    assert_eq!(s.triangles.len(), 3, "the sliver is kept");
    let c = accel::build(&s, CasterKind::Brute).unwrap();
    let ray = Ray::new(Vec3::new(0.5, 1.0, 1e-6), -Vec3::Y);
    let h = c.closest(&ray).expect("hits the sliver");
    assert_eq!(h.prim, 2);
    let sh = s.surface(&ray, &h);
    assert!(sh.p.is_finite() && sh.ns.is_finite() && sh.uv.is_finite(), "{sh:?}");
}

#[test]
fn no_lights_warns_and_renders_black() {
    let s = common::load("bad/no-lights.gltf");
    assert!(s.stats.warnings.iter().any(|w| w.contains("no lights")), "{:?}", s.stats.warnings);
    let out = common::render(&s, 8, 8, irrcache::reference::pt::Budget::Spp(2), Default::default(), irrcache::reference::accel::CasterKind::default_kind());
    assert!(out.image.data.iter().all(|v| *v == irrcache::reference::glam::Vec3::ZERO));
}

#[test]
fn no_camera_falls_back_to_a_framing_camera() {
    let s = common::load("bad/no-camera.gltf");
    assert!(s.cameras.is_empty());
    let c = s.camera(None).unwrap();
    assert_eq!(c.name, "framing");
    assert!(matches!(s.camera(Some("nope")), Err(SceneError::NoSuchCamera { .. })));
}

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

#[test]
fn cli_errors_are_one_clear_line_and_write_nothing() {
    let dir = tempdir("cli-errors");
    for (scene, needle) in [
        ("bad/no-such-scene.gltf", "not found"),
        ("bad/broken.gltf", "broken.gltf"),
        ("bad/bad-texture.gltf", "not-a-png.png"),
        ("bad/only-degenerate.gltf", "no triangles"),
    ] {
        let out_exr = dir.join("out.exr");
        let o = irrcache().args(["render", common::fixture(scene).to_str().unwrap(), "--width", "8", "--spp", "1", "-q", "-o"]).arg(&out_exr).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{scene}: {stderr}");
        assert!(stderr.contains(needle), "{scene}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{scene}: not one line: {stderr}");
        assert!(!stderr.contains("panicked"), "{scene}: {stderr}");
        assert!(!out_exr.exists(), "{scene}: an output was written");
    }
    // an output directory that does not exist: named, nothing written
    let o = irrcache().args(["render", "--width", "8", "--spp", "1", "-q", "-o", "/nonexistent-dir/x.exr"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent-dir"));
    // adaptive sampling is CPU-only: a clear error on the GPU, not a silent CPU run
    let o = irrcache().args(["render", "--accuracy", "0.05", "--backend", "gpu", "--width", "8", "-q", "-o"]).arg(dir.join("g.exr")).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("GPU") && e.trim().lines().count() == 1, "{e}");
    assert!(!dir.join("g.exr").exists());
    // an adapter that does not exist is named
    let o = irrcache().args(["render", "--backend", "gpu", "--adapter", "no-such-gpu-9000", "--width", "8", "--spp", "1", "-q", "-o"]).arg(dir.join("g.exr")).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no-such-gpu-9000") || e.contains("no GPU adapter"), "{e}");
    assert!(!dir.join("g.exr").exists());
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("irrcache-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
