//! `--ic-load` bytes through the cache-file reader, for the built-in Cornell box's scene hash. Each input is
//! tried twice: as it is (magic, version, checksum and hash checks), and as a file body that is made to pass
//! those checks (magic, version and hash overwritten, a correct CRC-32 appended), so the fuzzer also reaches
//! the parameter JSON, record-count and record validation behind the checksum. A cache that loads is looked up
//! once, as the final render would.
#![no_main]
use irrcache_reference::ic::file::{from_bytes, MAGIC, VERSION};
use irrcache_reference::scene::Scene;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn scene_hash() -> u64 {
    static H: OnceLock<u64> = OnceLock::new();
    *H.get_or_init(|| Scene::cornell_box().hash)
}

fn exercise(b: &[u8]) {
    if let Ok(cache) = from_bytes(b, "fuzz.icache", scene_hash()) {
        if let Some(r) = cache.records.first() {
            let _ = cache.lookup_with_gradient(glam::Vec3::from(r.pos), r.n());
        }
    }
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    if data.len() >= 20 {
        let mut b = data.to_vec();
        b[..8].copy_from_slice(MAGIC);
        b[8..12].copy_from_slice(&VERSION.to_le_bytes());
        b[12..20].copy_from_slice(&scene_hash().to_le_bytes());
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        exercise(&b);
    }
});
