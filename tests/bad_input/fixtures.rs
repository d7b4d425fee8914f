//! The loader on the broken, degenerate and incomplete scenes under fixtures/bad.
use super::*;

#[test]
fn missing_file_is_named() {
    let e = err("bad/no-such-scene.gltf");
    assert!(matches!(e, SceneError::NotFound(_)));
    assert!(e.to_string().contains("no-such-scene.gltf"), "{e}");
}

#[test]
fn another_format_is_named_as_such() {
    let t = tempfile::tempdir().unwrap();
    let obj = t.path().join("model.OBJ");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = Scene::load(&obj).unwrap_err().to_string();
    assert!(e.contains(".obj file") && e.contains("glTF 2.0") && !e.contains("JSON"), "{e}");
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
    let out = common::render(
        &s,
        8,
        8,
        irrcache::reference::pt::Budget::Spp(4),
        Default::default(),
        irrcache::reference::accel::CasterKind::default_kind(),
    );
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
    use irrcache::reference::{
        accel::{self, CasterKind, Ray},
        glam::Vec3,
    };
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
    let out = common::render(
        &s,
        8,
        8,
        irrcache::reference::pt::Budget::Spp(2),
        Default::default(),
        irrcache::reference::accel::CasterKind::default_kind(),
    );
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
