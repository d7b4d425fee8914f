//! Hand-built glTF documents (common::hand): unmodelled features named, the node graph, accessors, camera,
//! light and emission values checked before they are used.
use super::*;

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
        // COLOR_0 and KHR_texture_transform are modelled (not warned); a second colour set is not
        prim["attributes"]["COLOR_0"] = json!(2);
        prim["attributes"]["COLOR_1"] = json!(2);
        prim["targets"] = json!([{ "POSITION": 2 }]);
        d["scenes"] = json!([{ "nodes": [0, 1] }, { "nodes": [] }]);
        d["extensionsUsed"] = json!([
            "KHR_texture_transform",
            "KHR_materials_unlit",
            "KHR_materials_transmission",
            "KHR_lights_punctual"
        ]);
    });
    let s = hand::load(&d).unwrap();
    let w = &s.stats.warnings;
    for (what, instead) in [
        ("normal textures (1 material)", "vertex normals"),
        ("metallic-roughness textures (1 material)", "factors alone"),
        ("emissive textures (1 material)", "emissive factor alone"),
        ("alpha MASK and BLEND (1 material)", "opaque"),
        ("texture samplers that clamp or mirror (1 sampler)", "repeats"),
        ("vertex colour sets other than COLOR_0 (1 primitive)", "COLOR_0 alone"),
        ("morph targets (1 primitive)", "base mesh"),
        ("2 scenes", "default one"),
        ("KHR_materials_unlit", "shaded as lit"),
        ("KHR_materials_transmission", "opaque"),
    ] {
        let hits: Vec<&String> = w.iter().filter(|l| l.contains(what)).collect();
        assert_eq!(hits.len(), 1, "{what}: {w:#?}");
        assert!(hits[0].contains(instead), "{what}: {}", hits[0]);
    }
    assert_eq!(
        w.len(),
        10,
        "one line per feature, none for the modelled KHR_lights_punctual, KHR_texture_transform, COLOR_0: {w:#?}"
    );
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

#[test]
fn spot_cones_are_range_checked() {
    // KHR_lights_punctual: 0 <= innerConeAngle <= outerConeAngle, 0 < outerConeAngle <= pi/2; a bad cone names the
    // node, the light and the value (never a panic, never a silent fallback)
    let spot = |inner: f64, outer: f64| {
        with(move |d| {
            d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
            d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "type": "spot", "intensity": 5.0, "name": "cone",
                "spot": { "innerConeAngle": inner, "outerConeAngle": outer } }] } });
            d["nodes"].as_array_mut().unwrap().push(json!({ "name": "lamp", "translation": [0.0, 0.0, 1.0], "extensions": { "KHR_lights_punctual": { "light": 0 } } }));
            d["scenes"][0]["nodes"] = json!([0, 1, 2]);
        })
    };
    let s = hand::load(&spot(0.2, 0.5)).unwrap();
    assert_eq!(s.points.len(), 1);
    let c = s.points[0].spot.unwrap();
    assert!((c.direction - irrcache::reference::glam::Vec3::NEG_Z).length() < 1e-6, "{c:?}");
    assert!(!s.stats.warnings.iter().any(|w| w.contains("spot")), "{:?}", s.stats.warnings);
    // inner = outer (Blender's spot without blend): a hard edge, loaded
    assert!(hand::load(&spot(0.5, 0.5)).unwrap().points[0].spot.is_some());
    for (inner, outer, needle) in [
        (0.6, 0.3, "innerConeAngle 0.6 is larger than its outerConeAngle 0.3"),
        (0.1, 2.0, "outerConeAngle 2 is not an angle in (0, π/2]"),
        (0.0, 0.0, "outerConeAngle 0 is not an angle"),
        (-0.1, 0.5, "innerConeAngle -0.1 is not an angle >= 0"),
        (0.1, 1e39, "outerConeAngle inf"),
    ] {
        let e = hand::err(&spot(inner, outer));
        assert!(
            e.contains("node 2 (\"lamp\")") && e.contains("\"cone\"") && e.contains(needle),
            "{inner} {outer}: {e}"
        );
    }
}

#[test]
fn a_texture_transform_is_range_checked_and_a_missing_uv_set_is_named() {
    // the hand quad with a base-colour texture (a 1×1 PNG); its KHR_texture_transform and texCoord vary
    let textured = |info: hand::Value| {
        with(move |d| {
            let png = irrcache::reference::image::Image::new(1, 1);
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("t.png");
            png.write_png(&path, 0.0).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            d["images"] = json!([{ "uri": format!("data:image/png;base64,{}", hand::b64(&bytes)) }]);
            d["textures"] = json!([{ "source": 0 }]);
            d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorTexture": info });
            d["extensionsUsed"] = json!(["KHR_texture_transform"]);
        })
    };
    let ok =
        hand::load(&textured(json!({ "index": 0, "extensions": { "KHR_texture_transform": { "rotation": 0.5 } } })))
            .unwrap();
    assert!(ok.stats.warnings.iter().all(|w| !w.contains("KHR_texture_transform")), "{:?}", ok.stats.warnings);
    for (what, tt) in [
        ("infinite rotation", json!({ "rotation": 1e39 })),
        ("infinite scale", json!({ "scale": [1.0, 1e39] })),
        ("infinite offset", json!({ "offset": [-1e39, 0.0] })),
    ] {
        let e = hand::err(&textured(json!({ "index": 0, "extensions": { "KHR_texture_transform": tt } })));
        assert!(e.contains("material 0 (\"glow\")") && e.contains("must be finite"), "{what}: {e}");
    }
    // a set the primitive lacks (the quad has TEXCOORD_0 only): loaded, the texture read at (0, 0), and said
    for info in [
        json!({ "index": 0, "texCoord": 1 }),
        json!({ "index": 0, "extensions": { "KHR_texture_transform": { "texCoord": 2 } } }),
    ] {
        let s = hand::load(&textured(info.clone())).unwrap();
        assert!(s.uvs.iter().all(|u| *u == irrcache::reference::glam::Vec2::ZERO), "{info}");
        assert!(
            s.stats
                .warnings
                .iter()
                .any(|w| w.contains("mesh 0 primitive 0") && w.contains("TEXCOORD_") && w.contains("lacks")),
            "{info}: {:?}",
            s.stats.warnings
        );
    }
}

#[test]
fn a_vertex_colour_accessor_of_the_wrong_count_or_type_is_named() {
    // the hand quad's normals (view 2: four VEC3 floats, (0, 0, 1)) as COLOR_0: loaded, blue
    let coloured = |acc: hand::Value| {
        with(move |d| {
            d["accessors"].as_array_mut().unwrap().push(acc);
            d["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(4);
        })
    };
    let s =
        hand::load(&coloured(json!({ "bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3" }))).unwrap();
    assert!(s.colors.iter().all(|c| *c == irrcache::reference::glam::Vec3::Z), "{:?}", s.colors);
    assert!(!s.stats.warnings.iter().any(|w| w.contains("colour")), "{:?}", s.stats.warnings);
    for (what, acc, needle) in [
        (
            "3 colours for 4 vertices",
            json!({ "bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3" }),
            "COLOR_0 has 3 elements, POSITION 4",
        ),
        (
            "VEC2",
            json!({ "bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2" }),
            "COLOR_0 accessor 4: Vec2 of F32 is not allowed",
        ),
        (
            "u8 not normalized",
            json!({ "bufferView": 2, "componentType": 5121, "count": 4, "type": "VEC4" }),
            "COLOR_0 accessor 4: Vec4 of U8 is not allowed",
        ),
    ] {
        let e = hand::err(&coloured(acc));
        assert!(e.contains("mesh 0 primitive 0") && e.contains(needle), "{what}: {e}");
    }
}
