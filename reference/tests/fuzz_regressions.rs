//! Every input the fuzzers found that crashed (fuzz/regressions/<target>/), and the committed minimised corpus
//! (fuzz/corpus/<target>/), through the same entry points as the fuzz targets (fuzz/fuzz_targets/): none may
//! panic, and each regression input must be refused with an error. Needs nothing of the fuzz crate.
use irrcache_reference::ic::file::{from_bytes, MAGIC, VERSION};
use irrcache_reference::image::Image;
use irrcache_reference::scene::{LoadLimits, Scene};
use std::path::{Path, PathBuf};

fn fuzz_dir(kind: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz").join(kind).join(target)
}

/// (name, bytes) of every file in a fuzz folder, sorted (an absent folder is an empty list).
fn inputs(kind: &str, target: &str) -> Vec<(String, Vec<u8>)> {
    let Ok(rd) = std::fs::read_dir(fuzz_dir(kind, target)) else { return vec![] };
    let mut v: Vec<_> = rd
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    v
}

/// The folder the gltf_load target resolves URIs in: the same fixture files, in a temp dir of this test.
fn gltf_base() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let fx = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
    for f in ["cornell-box/cornell-box.bin", "stability/checker.png", "bad/not-a-png.png"] {
        let src = fx.join(f);
        std::fs::copy(&src, d.path().join(src.file_name().unwrap())).unwrap();
    }
    d
}

fn gltf_limits() -> LoadLimits {
    LoadLimits {
        max_triangles: 1 << 20,
        max_bytes: 256 << 20,
        max_file_bytes: 16 << 20,
        max_depth: 256,
        max_instances: 1 << 20,
    }
}

#[test]
fn gltf_regressions_are_refused() {
    let base = gltf_base();
    let cases = inputs("regressions", "gltf_load");
    assert!(!cases.is_empty(), "fuzz/regressions/gltf_load holds the crashes found so far");
    for (name, b) in &cases {
        match Scene::from_slice_with(b, Some(base.path()), name, "fuzz", &gltf_limits()) {
            Ok(_) => panic!("{name} loaded; it must be refused"),
            Err(e) => eprintln!("{name}: {e}"),
        }
    }
}

#[test]
fn gltf_corpus_never_panics() {
    let base = gltf_base();
    let corpus = inputs("corpus", "gltf_load");
    let loaded = corpus
        .iter()
        .filter(|(name, b)| Scene::from_slice_with(b, Some(base.path()), name, "fuzz", &gltf_limits()).is_ok())
        .count();
    // the corpus keeps the fixtures' seeds, valid scenes among them: the loader is reached, not only the parser
    assert!(loaded > 0, "none of the {} corpus scenes loaded", corpus.len());
}

/// As the cache_file target: the bytes as they are, and as a body given the right magic, version, hash and CRC.
fn load_cache(b: &[u8], hash: u64) -> [bool; 2] {
    let raw = from_bytes(b, "fuzz.icache", hash).is_ok();
    let mut fixed = false;
    if b.len() >= 20 {
        let mut x = b.to_vec();
        x[..8].copy_from_slice(MAGIC);
        x[8..12].copy_from_slice(&VERSION.to_le_bytes());
        x[12..20].copy_from_slice(&hash.to_le_bytes());
        let crc = crc32fast::hash(&x);
        x.extend_from_slice(&crc.to_le_bytes());
        fixed = from_bytes(&x, "fuzz.icache", hash).is_ok();
    }
    [raw, fixed]
}

#[test]
fn cache_corpus_and_regressions_never_panic() {
    let hash = Scene::cornell_box().hash;
    for (name, b) in inputs("regressions", "cache_file") {
        assert_eq!(load_cache(&b, hash), [false, false], "{name} loaded; it must be refused");
    }
    let corpus = inputs("corpus", "cache_file");
    let loaded = corpus.iter().filter(|(_, b)| load_cache(b, hash).contains(&true)).count();
    assert!(loaded > 0, "none of the {} corpus caches loaded", corpus.len());
}

#[test]
fn exr_corpus_and_regressions_never_panic() {
    irrcache_reference::files::set_memory_limit(16 << 20); // as the exr_read target
    for (name, b) in inputs("regressions", "exr_read") {
        assert!(Image::read_exr_bytes(&b, Path::new(&name)).is_err(), "{name} was read; it must be refused");
    }
    let corpus = inputs("corpus", "exr_read");
    let mut read = 0;
    for (name, b) in &corpus {
        if let Ok(img) = Image::read_exr_bytes(b, Path::new(name)) {
            assert_eq!(img.data.len(), img.width as usize * img.height as usize, "{name}");
            read += 1;
        }
    }
    assert!(read > 0, "none of the {} corpus EXRs was read", corpus.len());
}

#[test]
fn config_corpus_never_panics_and_printed_configs_read_back() {
    use irrcache_reference::config::Config;
    let corpus = inputs("corpus", "config_toml");
    let mut read = 0;
    for (name, b) in &corpus {
        let Ok(text) = std::str::from_utf8(b) else { continue };
        let mut c = Config::default();
        if c.overlay_toml(text, name).is_ok() {
            let mut back = Config::default();
            back.overlay_toml(&c.to_toml(), "printed").unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(back, c, "{name}");
            read += 1;
        } else {
            // an error names the file
            assert!(c.overlay_toml(text, name).unwrap_err().to_string().starts_with(name.as_str()), "{name}");
        }
    }
    assert!(read > 0 && read < corpus.len(), "{read} of {} corpus configs read: both kinds are kept", corpus.len());
}
