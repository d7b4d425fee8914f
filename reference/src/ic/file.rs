//! `--ic-save` / `--ic-load`: a versioned cache file. Layout: magic "IRRCACHE", u32 version, u64 scene hash,
//! u32 JSON length + the IC parameters as JSON, u32 record count + the records as their Pod bytes (the layout
//! the GPU uploads). A file for another scene, another version or truncated is refused with a named error.
use super::cache::IrradianceCache;
use super::record::{IcParams, IcRecord};
use crate::image::write_file_atomic;
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"IRRCACHE";
pub const VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum CacheFileError {
    #[error("cache file {0}: {1}")]
    Io(String, String),
    #[error("cache file {0} is not an irrcache cache (bad magic)")]
    Magic(String),
    #[error("cache file {path} has version {found}; this build reads version {VERSION}")]
    Version { path: String, found: u32 },
    #[error("cache file {path} was built for another scene (scene hash {found:016x}, this scene {expected:016x})")]
    Scene { path: String, found: u64, expected: u64 },
    #[error("cache file {0} is truncated or corrupt: {1}")]
    Corrupt(String, String),
}

pub fn save(path: &Path, cache: &IrradianceCache, scene_hash: u64) -> Result<(), CacheFileError> {
    let mut b = Vec::new();
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&scene_hash.to_le_bytes());
    let js = serde_json::to_vec(&cache.params).map_err(|e| CacheFileError::Io(path.display().to_string(), e.to_string()))?;
    b.extend_from_slice(&(js.len() as u32).to_le_bytes());
    b.extend_from_slice(&js);
    b.extend_from_slice(&(cache.records.len() as u32).to_le_bytes());
    b.extend_from_slice(bytemuck::cast_slice(&cache.records));
    write_file_atomic(path, &b).map_err(|e| CacheFileError::Io(path.display().to_string(), e.to_string()))
}

pub fn load(path: &Path, scene_hash: u64) -> Result<IrradianceCache, CacheFileError> {
    let p = path.display().to_string();
    let b = std::fs::read(path).map_err(|e| CacheFileError::Io(p.clone(), e.to_string()))?;
    let corrupt = |m: &str| CacheFileError::Corrupt(p.clone(), m.to_string());
    if b.len() < 8 || &b[..8] != MAGIC {
        return Err(CacheFileError::Magic(p));
    }
    let u32_at = |o: usize| -> Result<u32, CacheFileError> { Ok(u32::from_le_bytes(b.get(o..o + 4).ok_or_else(|| corrupt("header"))?.try_into().unwrap())) };
    let version = u32_at(8)?;
    if version != VERSION {
        return Err(CacheFileError::Version { path: p, found: version });
    }
    let hash = u64::from_le_bytes(b.get(12..20).ok_or_else(|| corrupt("header"))?.try_into().unwrap());
    if hash != scene_hash {
        return Err(CacheFileError::Scene { path: p, found: hash, expected: scene_hash });
    }
    let jl = u32_at(20)? as usize;
    let params: IcParams = serde_json::from_slice(b.get(24..24 + jl).ok_or_else(|| corrupt("parameters"))?).map_err(|e| corrupt(&e.to_string()))?;
    let n = u32_at(24 + jl)? as usize;
    let start = 28 + jl;
    let bytes = b.get(start..start + n * std::mem::size_of::<IcRecord>()).ok_or_else(|| corrupt("records"))?;
    let records: Vec<IcRecord> = bytes.chunks_exact(std::mem::size_of::<IcRecord>()).map(bytemuck::pod_read_unaligned).collect();
    if records.iter().any(|r| !(r.radius > 0.0) || !r.e.iter().all(|v| v.is_finite())) {
        return Err(corrupt("a record has a non-positive radius or a non-finite irradiance"));
    }
    let mut cache = IrradianceCache::new(params);
    cache.validity_bound = vec![f32::INFINITY; records.len()];
    cache.records = records;
    cache.octree = super::octree::Octree::build(&cache.records, params.kappa);
    Ok(cache)
}
