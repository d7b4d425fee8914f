//! Hostile glTF, built by hand: a unit quad (two triangles) facing +Z, an emissive material, a camera at z = 3.
//! Buffer: positions 0..48, u16 indices 48..60, normals 60..108, UVs 108..140, bytes [0, 1, 2, 3] at 140..144
//! (sparse indices), one VEC3 (1, 1, 0.5) at 144..156 (a sparse value), bytes [3, 2] at 156..158.
use irrcache::reference::scene::{LoadLimits, Scene, SceneError};
pub use serde_json::{json, Value};

pub fn buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [[-1.0f32, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]] {
        p.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    for _ in 0..4 {
        [0.0f32, 0.0, 1.0].iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    for uv in [[0.0f32, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]] {
        uv.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    b.extend_from_slice(&[0, 1, 2, 3]);
    [1.0f32, 1.0, 0.5].iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    b.extend_from_slice(&[3, 2, 0, 0]);
    assert_eq!(b.len(), 160);
    b
}

pub fn b64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            s.push(if k <= c.len() { T[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' });
        }
    }
    s
}

pub fn doc() -> Value {
    json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": [{ "mesh": 0, "name": "quad" }, { "camera": 0, "translation": [0.0, 0.0, 3.0], "name": "cam" }],
        "cameras": [{ "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.01, "aspectRatio": 1.0 } }],
        "materials": [{ "name": "glow", "emissiveFactor": [1.0, 1.0, 1.0] }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0, "NORMAL": 2, "TEXCOORD_0": 3 }, "indices": 1, "material": 0 }] }],
        "buffers": [{ "byteLength": 160, "uri": format!("data:application/octet-stream;base64,{}", b64(&buffer())) }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 12 },
            { "buffer": 0, "byteOffset": 60, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 108, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 140, "byteLength": 4 },
            { "buffer": 0, "byteOffset": 144, "byteLength": 12 },
            { "buffer": 0, "byteOffset": 142, "byteLength": 1 },
            { "buffer": 0, "byteOffset": 156, "byteLength": 2 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.5] },
            { "bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR" },
            { "bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3" },
            { "bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2" }
        ]
    })
}

pub fn load(v: &Value) -> Result<Scene, SceneError> {
    Scene::from_slice(v.to_string().as_bytes(), None, "hand.gltf", "hand")
}

pub fn load_with(v: &Value, l: &LoadLimits) -> Result<Scene, SceneError> {
    Scene::from_slice_with(v.to_string().as_bytes(), None, "hand.gltf", "hand", l)
}

/// The error of a document that must not load, as its one-line message.
pub fn err(v: &Value) -> String {
    match load(v) {
        Ok(_) => panic!("loaded, but it must fail: {v}"),
        Err(e) => {
            let s = e.to_string();
            assert_eq!(s.lines().count(), 1, "not one line: {s}");
            s
        }
    }
}

pub fn with(f: impl FnOnce(&mut Value)) -> Value {
    let mut d = doc();
    f(&mut d);
    d
}
