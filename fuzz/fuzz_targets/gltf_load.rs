//! glTF (JSON) and GLB bytes through the scene loader, as `irrcache render SCENE` loads them; relative URIs
//! resolve in a folder holding the fixtures' external buffer and images, so mutated seeds reach the buffer,
//! accessor and texture code and not only the JSON parser.
#![no_main]
use irrcache_reference::scene::{LoadLimits, Scene};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Files a fuzzed scene's URIs may name (copied once; fuzz/target is ignored by git).
const BASE_FILES: &[&str] = &["cornell-box/cornell-box.bin", "stability/checker.png", "bad/not-a-png.png"];

fn base() -> &'static PathBuf {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let d = root.join("target/gltf-base");
        std::fs::create_dir_all(&d).unwrap();
        for f in BASE_FILES {
            let src = root.join("../fixtures").join(f);
            std::fs::copy(&src, d.join(src.file_name().unwrap())).unwrap();
        }
        d
    })
}

/// Limits well under libFuzzer's -rss_limit_mb=2048: a load that plans within them and still exceeds the RSS
/// limit is a real bug in the loader's accounting.
fn limits() -> LoadLimits {
    LoadLimits { max_triangles: 1 << 20, max_bytes: 256 << 20, max_file_bytes: 16 << 20, max_depth: 256, max_instances: 1 << 20 }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(scene) = Scene::from_slice_with(data, Some(base()), "fuzz.gltf", "fuzz", &limits()) {
        // what `render` does next with a loaded scene, short of rendering
        let _ = scene.bounds();
        if let Ok(cam) = scene.camera(None) {
            let _ = cam.resolution(64, None);
            let _ = cam.direction(0.5, 0.5, 64, 64);
        }
    }
});
