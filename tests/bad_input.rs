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

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

#[test]
fn cli_errors_are_one_clear_line_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for (scene, needle) in [
        ("bad/no-such-scene.gltf", "not found"),
        ("bad/broken.gltf", "broken.gltf"),
        ("bad/bad-texture.gltf", "not-a-png.png"),
        ("bad/only-degenerate.gltf", "no triangles"),
    ] {
        let out_exr = dir.join("out.exr");
        let o = irrcache()
            .args([
                "render",
                "--method",
                "pt",
                common::fixture(scene).to_str().unwrap(),
                "--width",
                "8",
                "--spp",
                "1",
                "-q",
                "-o",
            ])
            .arg(&out_exr)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{scene}: {stderr}");
        assert!(stderr.contains(needle), "{scene}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{scene}: not one line: {stderr}");
        assert!(!stderr.contains("panicked"), "{scene}: {stderr}");
        assert!(!out_exr.exists(), "{scene}: an output was written");
    }
    // an output directory that does not exist: named, nothing written
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-q", "-o", "/nonexistent-dir/x.exr"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent-dir"));
    // adaptive sampling is CPU-only: a clear error on the GPU, not a silent CPU run
    let o = irrcache()
        .args(["render", "--method", "pt", "--accuracy", "0.05", "--backend", "gpu", "--width", "8", "-q", "-o"])
        .arg(dir.join("g.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("GPU") && e.trim().lines().count() == 1, "{e}");
    assert!(!dir.join("g.exr").exists());
    // an adapter that does not exist is named
    let o = irrcache()
        .args([
            "render",
            "--method",
            "pt",
            "--backend",
            "gpu",
            "--adapter",
            "no-such-gpu-9000",
            "--width",
            "8",
            "--spp",
            "1",
            "-q",
            "-o",
        ])
        .arg(dir.join("g.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no-such-gpu-9000") || e.contains("no GPU adapter"), "{e}");
    assert!(!dir.join("g.exr").exists());
}

use common::hand::{self, json, with};

#[test]
fn hand_built_quad_loads() {
    let s = hand::load(&hand::doc()).unwrap();
    assert_eq!(s.triangles.len(), 2);
    assert_eq!(s.cameras[0].name, "cam");
    assert!(s.stats.warnings.is_empty(), "{:?}", s.stats.warnings);
}

#[test]
fn every_unmodelled_gltf_feature_is_one_named_warning() {
    // what the renderer does not model is named, once per feature, with what is rendered instead
    let d = with(|d| {
        let m = &mut d["materials"][0];
        m["normalTexture"] = json!({ "index": 0 });
        m["emissiveTexture"] = json!({ "index": 0 });
        m["pbrMetallicRoughness"] = json!({ "metallicRoughnessTexture": { "index": 0 } });
        m["alphaMode"] = json!("MASK");
        d["textures"] = json!([{ "source": 0, "sampler": 0 }]);
        d["images"] = json!([{ "uri": "never-read.png" }]);
        d["samplers"] = json!([{ "wrapS": 33071 }]);
        let prim = &mut d["meshes"][0]["primitives"][0];
        prim["attributes"]["COLOR_0"] = json!(2);
        prim["targets"] = json!([{ "POSITION": 2 }]);
        d["scenes"] = json!([{ "nodes": [0, 1] }, { "nodes": [] }]);
        d["extensionsUsed"] = json!(["KHR_texture_transform", "KHR_materials_transmission", "KHR_lights_punctual"]);
    });
    let s = hand::load(&d).unwrap();
    let w = &s.stats.warnings;
    for (what, instead) in [
        ("normal textures (1 material)", "vertex normals"),
        ("metallic-roughness textures (1 material)", "factors alone"),
        ("emissive textures (1 material)", "emissive factor alone"),
        ("alpha MASK and BLEND (1 material)", "opaque"),
        ("texture samplers that clamp or mirror (1 sampler)", "repeats"),
        ("vertex colours (1 primitive)", "base colour alone"),
        ("morph targets (1 primitive)", "base mesh"),
        ("2 scenes", "default one"),
        ("KHR_texture_transform", "untransformed UVs"),
        ("KHR_materials_transmission", "opaque"),
    ] {
        let hits: Vec<&String> = w.iter().filter(|l| l.contains(what)).collect();
        assert_eq!(hits.len(), 1, "{what}: {w:#?}");
        assert!(hits[0].contains(instead), "{what}: {}", hits[0]);
    }
    assert_eq!(w.len(), 10, "one line per feature, none for the modelled KHR_lights_punctual: {w:#?}");
}

#[test]
fn strict_refuses_a_scene_with_warnings_and_quiet_still_prints_them() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("normals.gltf");
    let d = with(|d| {
        d["materials"][0]["normalTexture"] = json!({ "index": 0 });
        d["textures"] = json!([{ "source": 0 }]);
        d["images"] = json!([{ "uri": "never-read.png" }]);
    });
    std::fs::write(&scene, d.to_string()).unwrap();
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args(["render", "--method", "pt"])
            .arg(&scene)
            .args(["--width", "8", "--spp", "1", "-q"])
            .args(extra)
            .arg("-o")
            .arg(tmp.path().join("out.exr"))
            .output()
            .unwrap()
    };
    let o = run(&["--strict"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("--strict") && e.contains("normal textures"), "{e}");
    assert!(!tmp.path().join("out.exr").exists(), "nothing written");
    let o = run(&[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("warning: normals: normal textures (1 material) are not modelled"), "{e}");
}

#[test]
fn node_cycles_are_refused_naming_the_node() {
    let e = hand::err(&with(|d| d["nodes"][0]["children"] = json!([0])));
    assert!(e.contains("node 0 (\"quad\")") && e.contains("cycle"), "{e}");
    // a two-node cycle below a root
    let e = hand::err(&with(|d| {
        d["nodes"]
            .as_array_mut()
            .unwrap()
            .extend([json!({ "children": [3], "name": "a" }), json!({ "children": [2], "name": "b" })]);
        d["scenes"][0]["nodes"] = json!([0, 1, 2]);
    }));
    assert!(e.contains("cycle") && e.contains("\"a\""), "{e}");
}

#[test]
fn instancing_that_multiplies_is_capped_before_it_allocates() {
    // 40 levels of two nodes that both hold both nodes of the next level: 2^41 instances of the quad
    let t = std::time::Instant::now();
    let e = hand::err(&with(|d| {
        let nodes = d["nodes"].as_array_mut().unwrap();
        for k in 0..=40 {
            let next = if k < 40 { json!({ "children": [4 + 2 * k, 5 + 2 * k] }) } else { json!({ "mesh": 0 }) };
            nodes.push(next.clone());
            nodes.push(next);
        }
        d["scenes"][0]["nodes"] = json!([1, 2]);
    }));
    assert!(e.contains("too large") && e.contains("limit"), "{e}");
    assert!(t.elapsed().as_secs() < 5, "took {:?}", t.elapsed());
    // caps from the limits: triangles and memory
    let l = irrcache::reference::scene::LoadLimits { max_triangles: 1, ..Default::default() };
    let e = hand::load_with(&hand::doc(), &l).unwrap_err().to_string();
    assert!(e.contains("2 triangles") && e.contains("limit of 1"), "{e}");
    let l = irrcache::reference::scene::LoadLimits { max_bytes: 100, ..Default::default() };
    let e = hand::load_with(&hand::doc(), &l).unwrap_err().to_string();
    assert!(e.contains("memory limit"), "{e}");
}

#[test]
fn deep_hierarchies_are_refused() {
    let e = hand::err(&with(|d| {
        let nodes = d["nodes"].as_array_mut().unwrap();
        for k in 0..300 {
            nodes.push(json!({ "children": [3 + k] }));
        }
        nodes.push(json!({ "mesh": 0 }));
        d["scenes"][0]["nodes"] = json!([1, 2]);
    }));
    assert!(e.contains("deeper than 256"), "{e}");
}

#[test]
fn accessors_are_validated_before_they_are_read() {
    for (what, f, needle) in [
        (
            "count 0",
            (|d: &mut hand::Value| d["accessors"][0]["count"] = json!(0)) as fn(&mut hand::Value),
            "count is 0",
        ),
        ("count 2^62", |d| d["accessors"][1]["count"] = json!(1u64 << 62), "over the limit"),
        ("stride below the element", |d| d["bufferViews"][0]["byteStride"] = json!(8), "byteStride 8"),
        (
            "NORMAL as VEC2",
            |d| d["accessors"][2]["type"] = json!("VEC2"),
            "NORMAL accessor 2: Vec2 of F32 is not allowed",
        ),
        ("TEXCOORD_0 as VEC3", |d| d["accessors"][3]["type"] = json!("VEC3"), "TEXCOORD_0 accessor 3: Vec3"),
        ("POSITION as u16", |d| d["accessors"][0]["componentType"] = json!(5123), "POSITION accessor 0"),
        ("float indices", |d| d["accessors"][1]["componentType"] = json!(5126), "indices accessor 1"),
        ("index accessor longer than its view", |d| d["accessors"][1]["count"] = json!(9), "run past buffer view 1"),
        ("view longer than its buffer", |d| d["bufferViews"][1]["byteLength"] = json!(200), "runs past its buffer"),
        ("offset past the view", |d| d["accessors"][0]["byteOffset"] = json!(4), "run past buffer view 0"),
        ("NORMAL shorter than POSITION", |d| d["accessors"][2]["count"] = json!(3), "NORMAL has 3 elements"),
        (
            "index out of range",
            |d| d["accessors"][1] = json!({ "bufferView": 5, "componentType": 5121, "count": 3, "type": "SCALAR" }),
            "index 128 out of range",
        ),
    ] {
        let e = hand::err(&with(f));
        assert!(e.contains(needle) && e.contains("mesh 0 primitive 0"), "{what}: {e}");
    }
}

#[test]
fn sparse_accessors_are_applied() {
    // vertex 2 of the quad moved to z = 0.5 by a sparse substitution
    let s = hand::load(&with(|d| {
        d["accessors"][0]["sparse"] =
            json!({ "count": 1, "indices": { "bufferView": 6, "componentType": 5121 }, "values": { "bufferView": 5 } })
    }))
    .unwrap();
    assert_eq!(s.triangles.len(), 2);
    let moved = s.positions.iter().filter(|p| p.z == 0.5).count();
    assert_eq!(moved, 2, "vertex 2 is in both triangles: {:?}", s.positions);
    // no base view: zeros, all four substituted from the positions' view -> the quad itself
    let s = hand::load(&with(|d| {
        let a = &mut d["accessors"][0];
        a.as_object_mut().unwrap().remove("bufferView");
        a["sparse"] =
            json!({ "count": 4, "indices": { "bufferView": 4, "componentType": 5121 }, "values": { "bufferView": 0 } });
    }))
    .unwrap();
    let plain = hand::load(&hand::doc()).unwrap();
    assert_eq!(s.positions, plain.positions);
    // indices out of order, or past the count, are refused
    let e = hand::err(&with(|d| {
        d["accessors"][0]["sparse"] =
            json!({ "count": 2, "indices": { "bufferView": 7, "componentType": 5121 }, "values": { "bufferView": 0 } })
    }));
    assert!(e.contains("not increasing"), "{e}");
    let e = hand::err(&with(|d| {
        d["accessors"][0]["sparse"] =
            json!({ "count": 5, "indices": { "bufferView": 4, "componentType": 5121 }, "values": { "bufferView": 0 } })
    }));
    assert!(e.contains("sparse count 5"), "{e}");
}

#[test]
fn camera_values_are_range_checked() {
    for (what, f, needle) in [
        (
            "aspectRatio 0",
            (|d: &mut hand::Value| d["cameras"][0]["perspective"]["aspectRatio"] = json!(0.0)) as fn(&mut hand::Value),
            "aspectRatio 0",
        ),
        ("aspectRatio 1e-9", |d| d["cameras"][0]["perspective"]["aspectRatio"] = json!(1e-9), "aspectRatio"),
        ("yfov 0", |d| d["cameras"][0]["perspective"]["yfov"] = json!(0.0), "yfov 0"),
        ("yfov pi", |d| d["cameras"][0]["perspective"]["yfov"] = json!(std::f64::consts::PI), "yfov"),
        ("yfov 1e39", |d| d["cameras"][0]["perspective"]["yfov"] = json!(1e39), "yfov"),
        ("zero matrix", |d| d["nodes"][1] = json!({ "camera": 0, "name": "cam", "matrix": vec![0.0; 16] }), "singular"),
    ] {
        let e = hand::err(&with(f));
        assert!(e.contains("node 1 (\"cam\")") && e.contains(needle), "{what}: {e}");
    }
}

#[test]
fn light_and_emission_values_are_range_checked() {
    let light = |intensity: f64| {
        with(move |d| {
            d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
            d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "type": "point", "intensity": intensity, "name": "bulb" }] } });
            d["nodes"].as_array_mut().unwrap().push(json!({ "name": "lamp", "translation": [0.0, 0.0, 1.0], "extensions": { "KHR_lights_punctual": { "light": 0 } } }));
            d["scenes"][0]["nodes"] = json!([0, 1, 2]);
        })
    };
    assert_eq!(hand::load(&light(10.0)).unwrap().points.len(), 1);
    for i in [1e39, -1.0] {
        let e = hand::err(&light(i));
        assert!(e.contains("node 2 (\"lamp\")") && e.contains("bulb") && e.contains("non-negative"), "{i}: {e}");
    }
    for (what, f) in [
        (
            "negative emission",
            (|d: &mut hand::Value| d["materials"][0]["emissiveFactor"] = json!([-1.0, 0.0, 0.0]))
                as fn(&mut hand::Value),
        ),
        ("infinite emission", |d| d["materials"][0]["emissiveFactor"] = json!([1e39, 0.0, 0.0])),
        ("infinite strength", |d| {
            d["extensionsUsed"] = json!(["KHR_materials_emissive_strength"]);
            d["materials"][0]["extensions"] =
                json!({ "KHR_materials_emissive_strength": { "emissiveStrength": 1e39 } });
        }),
        ("negative strength", |d| {
            d["extensionsUsed"] = json!(["KHR_materials_emissive_strength"]);
            d["materials"][0]["extensions"] =
                json!({ "KHR_materials_emissive_strength": { "emissiveStrength": -2.0 } });
        }),
        ("negative albedo", |d| {
            d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorFactor": [-0.5, 0.5, 0.5, 1.0] })
        }),
    ] {
        let e = hand::err(&with(f));
        assert!(e.contains("material 0 (\"glow\")"), "{what}: {e}");
    }
    // albedo above 1 loads, with a warning naming the material
    let s = hand::load(&with(|d| {
        d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorFactor": [2.0, 0.5, 0.5, 1.0] })
    }))
    .unwrap();
    assert!(s.stats.warnings.iter().any(|w| w.contains("\"glow\"") && w.contains("above 1")), "{:?}", s.stats.warnings);
}

/// A scene folder in a temp dir, a secret file beside it (outside the folder), and the quad's buffer as quad.bin.
fn scene_dir() -> (tempfile::TempDir, std::path::PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("scene");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(t.path().join("secret.bin"), "SECRET-CONTENT ".repeat(20)).unwrap();
    std::fs::write(dir.join("quad.bin"), hand::buffer()).unwrap();
    (t, dir)
}

/// Load the quad from `dir` with its buffer at `uri`, in a thread: a load that hangs fails the test.
fn load_with_uri(dir: &std::path::Path, uri: &str) -> Result<Scene, String> {
    let d = with(|d| d["buffers"][0]["uri"] = json!(uri));
    let p = dir.join("scene.gltf");
    std::fs::write(&p, d.to_string()).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(Scene::load(&p).map(Box::new).map_err(|e| e.to_string())));
    rx.recv_timeout(std::time::Duration::from_secs(20)).expect("the load hung").map(|s| *s)
}

#[test]
fn uris_stay_inside_the_scene_folder() {
    let (t, dir) = scene_dir();
    assert!(load_with_uri(&dir, "quad.bin").is_ok());
    assert!(load_with_uri(&dir, "./sub/../quad.bin").is_err(), "sub does not exist");
    std::fs::create_dir(dir.join("sub")).unwrap();
    assert!(load_with_uri(&dir, "sub/../quad.bin").is_ok(), "a .. that stays inside is fine");
    let secret = t.path().join("secret.bin");
    for (uri, needle) in [
        ("../secret.bin".to_string(), "leaves the scene's folder"),
        ("sub/../../secret.bin".into(), "leaves the scene's folder"),
        ("%2E%2E/secret.bin".into(), "leaves the scene's folder"),
        (secret.display().to_string(), "absolute path"),
        ("/dev/zero".into(), "absolute path"),
        (format!("file://{}", secret.display()), "only data: URIs"),
        ("file:quad.bin".into(), "only data: URIs"),
        ("sub".into(), "directory"),
    ] {
        let e = load_with_uri(&dir, &uri).unwrap_err();
        assert!(e.contains(needle), "{uri}: {e}");
        assert!(!e.contains("SECRET"), "{uri}: the message shows the file: {e}");
        assert_eq!(e.lines().count(), 1);
    }
    #[cfg(unix)]
    {
        // a symlink inside the folder that points out of it
        std::os::unix::fs::symlink(&secret, dir.join("link.bin")).unwrap();
        let e = load_with_uri(&dir, "link.bin").unwrap_err();
        assert!(e.contains("outside the scene's folder") && !e.contains("SECRET"), "{e}");
        // a FIFO is refused, not waited on
        assert!(Command::new("mkfifo").arg(dir.join("fifo.bin")).status().unwrap().success());
        let e = load_with_uri(&dir, "fifo.bin").unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        // and so is a FIFO or a device named as the scene itself
        let (tx, rx) = std::sync::mpsc::channel();
        let fifo = dir.join("fifo.gltf");
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        std::thread::spawn(move || tx.send(Scene::load(&fifo).map(Box::new).map_err(|e| e.to_string())));
        let e = rx.recv_timeout(std::time::Duration::from_secs(20)).expect("the load hung").unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        let e = Scene::load(std::path::Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("device"), "{e}");
    }
}

#[test]
fn an_image_that_is_not_an_image_is_named_without_its_contents() {
    let (_t, dir) = scene_dir();
    std::fs::write(dir.join("tex.png"), "SECRET-CONTENT ".repeat(20)).unwrap();
    let d = with(|d| {
        d["buffers"][0]["uri"] = json!("quad.bin");
        d["images"] = json!([{ "uri": "tex.png" }]);
        d["textures"] = json!([{ "source": 0 }]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorTexture": { "index": 0 } });
    });
    std::fs::write(dir.join("scene.gltf"), d.to_string()).unwrap();
    let e = Scene::load(&dir.join("scene.gltf")).unwrap_err().to_string();
    assert!(e.contains("tex.png") && !e.contains("SECRET"), "{e}");
}

// ---------------------------------------------------------------------------------------------------------------
// The command line: numeric flags, image sizes, outputs, cache files, standard output.

/// Run the binary; expect exit 1 and one line on standard error containing every needle.
fn cli_refuses(args: &[&str], needles: &[&str]) -> String {
    let o = irrcache().args(args).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert_eq!(e.trim().lines().count(), 1, "{args:?}: not one line: {e}");
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: {e} lacks {n:?}");
    }
    e
}

#[test]
fn numeric_flags_are_range_checked() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("x.exr");
    let o = out.to_str().unwrap();
    for (flag, v) in [
        ("--set", "ic.initial_rays=4294967295"),
        ("--set", "ic.clamp_k=4294967295"),
        ("--set", "ic.max_round_rays=0"),
        ("--width", "0"),
        ("--width", "100000"),
        ("--height", "0"),
        ("--spp", "0"),
        ("--set", "pt.max_depth=0"),
        ("--exposure", "inf"),
        ("--set", "ic.kappa=nan"),
        ("--set", "build.world.paths_per_pixel=0"),
        ("--set", "build.resolution_scale=0"),
        ("--set", "build.resolution_scale=1.5"),
        ("--set", "build.resolution_scale=nan"),
        ("--set", "build.geometry_dither.density=1.5"),
        ("--set", "build.geometry_dither.density=nan"),
        ("--set", "build.geometry_dither.thresholds=2,-1,0"),
        ("--set", "build.geometry_dither.thresholds=0.5,inf"),
        ("--set", "ic.reuse_group=65"),
        ("--set", "ic.reuse_min_error=1.5"),
        ("--set", "ic.reuse_min_error=nan"),
        ("--set", "ic.brightness=2.5"),
        ("--set", "ic.brightness=nan"),
        ("--set", "anytime.refine_share=0.95"),
        // a gather as deep as the path tracer's bounces would add light the reference leaves out
        ("--set", "ic.gather=2"),
    ] {
        // (a parameter's error names its key)
        let needle = if flag == "--set" { v.split('=').next().unwrap() } else { flag };
        cli_refuses(&["render", "--method", "ic", flag, v, "-q", "-o", o], &[needle]);
    }
    cli_refuses(
        &["audit", "--set", "ic.brightness=inf", "--out", t.path().join("audit").to_str().unwrap()],
        &["ic.brightness=inf"],
    );
    cli_refuses(&["audit", "--ic", "t1:::2", "--out", t.path().join("audit").to_str().unwrap()], &["--ic gather"]);
    cli_refuses(&["--threads", "0", "render", "--method", "pt", "-q", "-o", o], &["--threads"]);
    cli_refuses(&["bench", "rays", "--width", "0"], &["--width 0"]);
    cli_refuses(&["bench", "rays", "--width", "100000", "--height", "100000"], &["--width 100000"]);
    cli_refuses(&["bench", "lookups", "--width", "100000", "--height", "100000"], &["--width 100000"]);
    cli_refuses(&["bench", "lookups", "--rays", "4294967295"], &["--rays"]);
    cli_refuses(&["--max-memory", "lots", "render", "--method", "pt", "-q", "-o", o], &["--max-memory"]);
    assert!(!out.exists());
}

#[test]
fn a_camera_aspect_that_derives_a_huge_height_is_refused_before_allocating() {
    let t = tempfile::tempdir().unwrap();
    let scene = t.path().join("tall.gltf");
    std::fs::write(&scene, with(|d| d["cameras"][0]["perspective"]["aspectRatio"] = json!(1e-4)).to_string()).unwrap();
    let out = t.path().join("x.exr");
    cli_refuses(
        &["render", "--method", "pt", scene.to_str().unwrap(), "--width", "512", "-q", "-o", out.to_str().unwrap()],
        &["5120000", "aspect ratio", "--height"],
    );
    // the same scene with an explicit height renders
    let o = irrcache()
        .args([
            "render",
            "--method",
            "pt",
            scene.to_str().unwrap(),
            "--width",
            "8",
            "--height",
            "8",
            "--spp",
            "1",
            "-q",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a render over the memory limit is refused before it starts
    cli_refuses(
        &["--max-memory", "16M", "render", "--method", "pt", "--width", "4096", "-q", "-o", out.to_str().unwrap()],
        &["memory limit", "4096x4096"],
    );
    // so is a scene whose buffers and triangles would not fit
    cli_refuses(
        &[
            "--max-memory",
            "1M",
            "render",
            "--method",
            "pt",
            common::fixture("teapot/cornell-box-teapot.gltf").to_str().unwrap(),
            "--width",
            "8",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ],
        &["too large", "memory limit"],
    );
}

#[test]
fn outputs_that_are_not_regular_files_are_never_replaced() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let render = |out: &std::path::Path, extra: &[&str]| {
        let mut c = irrcache();
        c.args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-q"]).args(extra).arg("-o").arg(out);
        c.output().unwrap()
    };
    // a directory
    let sub = d.join("dir.exr");
    std::fs::create_dir(&sub).unwrap();
    let o = render(&sub, &["--png", d.join("a.png").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("directory"));
    assert!(sub.is_dir() && !d.join("a.png").exists());
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        // a FIFO
        let fifo = d.join("fifo.exr");
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let o = render(&fifo, &["--png", d.join("b.png").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("FIFO"));
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        // a symlink to a device: refused, the link and the device left alone
        let null = d.join("null.exr");
        std::os::unix::fs::symlink("/dev/null", &null).unwrap();
        let o = render(&null, &["--png", d.join("c.png").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("device"));
        assert!(std::fs::symlink_metadata(&null).unwrap().file_type().is_symlink());
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        // a symlink to a regular file: followed (the link stays, the file it names is written)
        let real = d.join("real.exr");
        std::fs::write(&real, "old").unwrap();
        let link = d.join("link.exr");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let o = render(&link, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert!(std::fs::metadata(&real).unwrap().len() > 100, "the target holds the EXR");
    }
    // -o x.png (an EXR under a PNG's name, where the default PNG would land too), -o x.jpg, -o without extension
    for name in ["x.png", "x.jpg", "x"] {
        let o = render(&d.join(name), &[]);
        assert_eq!(o.status.code(), Some(1));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("must end in .exr") && e.trim().lines().count() == 1, "{e}");
        assert!(!d.join(name).exists());
    }
    // --png x.webp; and two outputs that are one file
    let o = render(&d.join("y.exr"), &["--png", d.join("y.webp").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("must end in .png"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = render(&d.join("z.exr"), &["--stats", d.join("z.exr").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("same file"), "{e}");
    assert!(!d.join("y.exr").exists() && !d.join("z.exr").exists());
    // no temporary files left behind
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn output_paths_are_checked_before_rendering() {
    let t = tempfile::tempdir().unwrap();
    let exr = t.path().join("a.exr");
    let missing = t.path().join("missing");
    for extra in [
        vec!["--png".to_string(), missing.join("a.png").display().to_string()],
        vec!["--stats".to_string(), missing.join("a.json").display().to_string()],
        vec!["--method".into(), "ic".into(), "--ic-save".into(), missing.join("c.icache").display().to_string()],
    ] {
        let t0 = std::time::Instant::now();
        let o = irrcache()
            .args(["render", "--method", "pt", "--width", "64", "--spp", "64", "-q", "-o"])
            .arg(&exr)
            .args(&extra)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {e}");
        assert!(e.contains("missing") && e.contains("does not exist"), "{extra:?}: {e}");
        assert!(!exr.exists(), "{extra:?}: the EXR was written before the failure");
        assert!(t0.elapsed().as_secs_f64() < 5.0, "{extra:?}: not before rendering");
    }
    // an output that is the scene
    let scene = t.path().join("s.gltf");
    std::fs::copy(common::fixture("cornell-box/cornell-box.glb"), &scene).unwrap();
    cli_refuses(
        &[
            "render",
            "--method",
            "pt",
            scene.to_str().unwrap(),
            "-q",
            "-o",
            exr.to_str().unwrap(),
            "--stats",
            scene.to_str().unwrap(),
        ],
        &["overwrite the scene"],
    );
}

/// A tiny EXR whose header claims `w` × `h` pixels (data and display window patched).
fn exr_claiming(dir: &std::path::Path, w: i32, h: i32) -> std::path::PathBuf {
    let p = dir.join(format!("claims-{w}x{h}.exr"));
    irrcache::reference::image::Image::new(4, 4).write_exr(&p).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = b.windows(name.len()).position(|x| x == name).expect("window attribute") + name.len() + 4;
        b[at + 8..at + 12].copy_from_slice(&(w - 1).to_le_bytes());
        b[at + 12..at + 16].copy_from_slice(&(h - 1).to_le_bytes());
    }
    std::fs::write(&p, b).unwrap();
    p
}

#[test]
fn compare_reads_headers_before_allocating() {
    let t = tempfile::tempdir().unwrap();
    let small = t.path().join("small.exr");
    irrcache::reference::image::Image::new(4, 4).write_exr(&small).unwrap();
    let huge = exr_claiming(t.path(), 100_000, 100_000);
    cli_refuses(&["compare", huge.to_str().unwrap(), small.to_str().unwrap()], &["100000x100000", "16384"]);
    let big = exr_claiming(t.path(), 16384, 16384);
    cli_refuses(
        &["--max-memory", "2G", "compare", big.to_str().unwrap(), big.to_str().unwrap()],
        &["memory limit", "16384x16384"],
    );
    cli_refuses(&["compare", big.to_str().unwrap(), small.to_str().unwrap()], &["sizes differ"]);
    // a FIFO or a directory as an input
    cli_refuses(&["compare", t.path().to_str().unwrap(), small.to_str().unwrap()], &["not a regular file"]);
    // --diff or --flip onto an input (an EXR: refused by its name before it could be overwritten)
    cli_refuses(
        &["compare", small.to_str().unwrap(), small.to_str().unwrap(), "--diff", small.to_str().unwrap()],
        &["--diff", "must end in .png"],
    );
    cli_refuses(
        &["compare", small.to_str().unwrap(), small.to_str().unwrap(), "--flip", small.to_str().unwrap()],
        &["--flip", "must end in .png"],
    );
}

#[test]
fn a_closed_standard_output_ends_quietly() {
    let t = tempfile::tempdir().unwrap();
    let a = t.path().join("a.exr");
    irrcache::reference::image::Image::new(64, 64).write_exr(&a).unwrap();
    for json in [false, true] {
        let mut c = irrcache();
        c.arg("compare").arg(&a).arg(&a).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
        if json {
            c.arg("--json");
        }
        let mut child = c.spawn().unwrap();
        drop(child.stdout.take()); // `| true`: the reader is gone before anything is written
        let o = child.wait_with_output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!e.contains("panicked") && e.trim().is_empty(), "{e}");
        assert_eq!(o.status.code(), Some(0), "{e}");
    }
}

#[test]
fn corrupt_or_foreign_cache_files_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let cache = t.path().join("c.icache");
    let base = [
        "render",
        "--method",
        "ic",
        "--width",
        "16",
        "--spp",
        "1",
        "-q",
        "--set",
        "build.max_passes=1",
        "--set",
        "ic.initial_rays=64",
        "--set",
        "ic.max_round_rays=64",
    ];
    let o = irrcache().args(base).arg("--ic-save").arg(&cache).arg("-o").arg(t.path().join("a.exr")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let good = std::fs::read(&cache).unwrap();
    let load = |bytes: &[u8]| {
        let p = t.path().join("x.icache");
        std::fs::write(&p, bytes).unwrap();
        let out = t.path().join("b.exr");
        let e = cli_refuses(
            &[
                "render",
                "--method",
                "ic",
                "--width",
                "16",
                "--spp",
                "1",
                "-q",
                "--ic-load",
                p.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
            &["x.icache"],
        );
        assert!(!out.exists());
        e
    };
    // a flipped byte in the records, the header, the parameters
    for at in [good.len() - 100, good.len() / 2, 30, 12] {
        let mut b = good.clone();
        b[at] ^= 0x40;
        let e = load(&b);
        assert!(e.contains("checksum") || e.contains("another scene"), "byte {at}: {e}");
    }
    assert!(load(&good[..good.len() - 1]).contains("checksum"));
    assert!(load(b"IRRCACHE\x01\0\0\0").contains("version 1"));
    assert!(load(b"not a cache").contains("bad magic"));
}
