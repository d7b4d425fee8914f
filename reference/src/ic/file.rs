//! `--ic-save` / `--ic-load`: a versioned cache file with integrity. Layout (little-endian): magic "IRRCACHE",
//! u32 version, u64 scene hash, u32 JSON length + the IC parameters as JSON, u32 record count + the records as
//! their Pod bytes (the layout the GPU uploads), then a CRC-32 of every byte before it. A file for another scene,
//! another version, truncated, with trailing bytes, a wrong checksum, out-of-range parameters or an invalid record
//! (non-finite position, irradiance or gradient, a normal that is not unit length, a radius that is not positive
//! and finite, a translational gradient above the bound the build enforces) is refused with a named error.
use super::cache::IrradianceCache;
use super::record::{IcParams, IcRecord, MAX_GATHER};
use crate::image::write_file_atomic;
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"IRRCACHE";
/// 2: CRC-32 trailer, records validated on load
pub const VERSION: u32 = 2;
const RECORD: usize = std::mem::size_of::<IcRecord>();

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

/// The file's bytes for `cache` (what [`save`] writes).
pub fn to_bytes(cache: &IrradianceCache, scene_hash: u64) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&scene_hash.to_le_bytes());
    let js = serde_json::to_vec(&cache.params).expect("IcParams serialise");
    b.extend_from_slice(&(js.len() as u32).to_le_bytes());
    b.extend_from_slice(&js);
    b.extend_from_slice(&(cache.records.len() as u32).to_le_bytes());
    b.extend_from_slice(bytemuck::cast_slice(&cache.records));
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// A checksum of the cache's contents as saved: the file's own CRC-32 trailer (tiles of one frame must share
/// their cache: `render --crop`). Not the CRC of the whole file: a CRC over a message and its own CRC is the
/// same constant for every message.
pub fn fingerprint(cache: &IrradianceCache, scene_hash: u64) -> u32 {
    let b = to_bytes(cache, scene_hash);
    u32::from_le_bytes(b[b.len() - 4..].try_into().expect("a 4-byte trailer"))
}

pub fn save(path: &Path, cache: &IrradianceCache, scene_hash: u64) -> Result<(), CacheFileError> {
    write_file_atomic(path, &to_bytes(cache, scene_hash))
        .map_err(|e| CacheFileError::Io(path.display().to_string(), e.to_string()))
}

/// A loaded record's memory: the record, its octree entries (a record sits in every node its support overlaps;
/// measured up to ~2 KB for the tiniest radii, so the bound is generous) and its validity bound.
const LOADED_BYTES_PER_RECORD: u64 = std::mem::size_of::<IcRecord>() as u64 + 512;

/// A loaded cache against the scene it is used with: no record's support may be far larger than the scene
/// (`scene_radius`, the radius of its bounding sphere; a record of radius 10³⁰ would cover everything). The bound
/// is 8 diameters: a grazing pixel's r_min can be larger than the scene, never that much.
pub fn check_against_scene(cache: &IrradianceCache, scene_radius: f32) -> Result<(), String> {
    let bound = 16.0 * scene_radius.max(1e-6);
    match cache.records.iter().position(|r| !(r.radius <= bound)) {
        Some(i) => Err(format!(
            "record {i}'s radius {} is far larger than the scene (radius {scene_radius})",
            cache.records[i].radius
        )),
        None => Ok(()),
    }
}

pub fn load(path: &Path, scene_hash: u64) -> Result<IrradianceCache, CacheFileError> {
    let p = path.display().to_string();
    let b =
        crate::files::read_regular(path, crate::files::memory_limit()).map_err(|e| CacheFileError::Io(p.clone(), e))?;
    from_bytes(&b, &p, scene_hash)
}

/// Parse and validate a cache file's bytes (`p` names it in errors).
pub fn from_bytes(b: &[u8], p: &str, scene_hash: u64) -> Result<IrradianceCache, CacheFileError> {
    let corrupt = |m: String| CacheFileError::Corrupt(p.to_string(), m);
    if b.len() < 8 || &b[..8] != MAGIC {
        return Err(CacheFileError::Magic(p.to_string()));
    }
    let u32_at = |o: usize| -> Result<u32, CacheFileError> {
        let s = b.get(o..o + 4).ok_or_else(|| corrupt("the header is cut short".into()))?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    };
    let version = u32_at(8)?;
    if version != VERSION {
        return Err(CacheFileError::Version { path: p.to_string(), found: version });
    }
    // the checksum first: nothing of a damaged file is interpreted
    if b.len() < 32 {
        return Err(corrupt(format!("{} bytes is shorter than any cache", b.len())));
    }
    let (body, tail) = b.split_at(b.len() - 4);
    let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    let actual = crc32fast::hash(body);
    if stored != actual {
        return Err(corrupt(format!("checksum mismatch (stored {stored:08x}, computed {actual:08x})")));
    }
    let hash = u64::from_le_bytes(body[12..20].try_into().unwrap());
    if hash != scene_hash {
        return Err(CacheFileError::Scene { path: p.to_string(), found: hash, expected: scene_hash });
    }
    let jl = u32_at(20)? as usize;
    let js = body.get(24..24usize.saturating_add(jl)).ok_or_else(|| corrupt("the parameters are cut short".into()))?;
    let params: IcParams = serde_json::from_slice(js).map_err(|e| corrupt(format!("parameters: {e}")))?;
    check_params(&params).map_err(|m| corrupt(format!("parameters: {m}")))?;
    let n = u32_at(24 + jl)? as usize;
    let start = 28 + jl;
    let expected = (n as u64).checked_mul(RECORD as u64).and_then(|x| x.checked_add(start as u64));
    if expected != Some(body.len() as u64) {
        return Err(corrupt(format!(
            "{n} records need {} bytes after the header, the file has {}",
            n as u64 * RECORD as u64,
            body.len().saturating_sub(start)
        )));
    }
    // the records, their octree and the lookups' working sets, checked against the memory limit before any is built
    let need = n as u64 * LOADED_BYTES_PER_RECORD;
    let limit = crate::files::memory_limit();
    if need > limit {
        return Err(corrupt(format!(
            "{n} records would need about {} loaded, over the memory limit of {} (--max-memory)",
            crate::files::human_bytes(need),
            crate::files::human_bytes(limit)
        )));
    }
    let records: Vec<IcRecord> = body[start..].chunks_exact(RECORD).map(bytemuck::pod_read_unaligned).collect();
    for (i, r) in records.iter().enumerate() {
        check_record(r, &params).map_err(|m| corrupt(format!("record {i}: {m}")))?;
    }
    let mut cache = IrradianceCache::new(params);
    cache.validity_bound = vec![f32::INFINITY; records.len()];
    cache.records = records;
    cache.octree = super::octree::Octree::build(&cache.records, params.kappa);
    Ok(cache)
}

/// The parameters the lookups and the octree use must be usable numbers.
fn check_params(q: &IcParams) -> Result<(), String> {
    if !(q.translational_scale.is_finite() && (0.0..=1.0).contains(&q.translational_scale)) {
        return Err(format!("translational_scale {} is not in [0, 1]", q.translational_scale));
    }
    if !(q.kappa.is_finite() && q.kappa > 0.0) {
        return Err(format!("kappa {} is not positive and finite", q.kappa));
    }
    if !(q.brightness.is_finite() && (0.0..=2.0).contains(&q.brightness)) {
        return Err(format!("brightness {} is not within [0, 2]", q.brightness));
    }
    if q.gather > MAX_GATHER {
        return Err(format!("gather {} is more than {MAX_GATHER} bounces", q.gather));
    }
    if !(q.min_weight.is_finite() && q.min_weight >= 0.0) {
        return Err(format!("min_weight {} is not finite and non-negative", q.min_weight));
    }
    if !(q.accuracy.is_finite()
        && q.accuracy > 0.0
        && q.radius_scale.is_finite()
        && q.radius_scale > 0.0
        && q.clamp_angle_deg.is_finite())
    {
        return Err("accuracy, radius_scale or clamp_angle_deg out of range".into());
    }
    Ok(())
}

/// One record as the build leaves it: finite position, irradiance ≥ 0 and gradients; unit normal; radius
/// positive and finite, at most r_max; the translational gradient bounded as the build bounds it (the
/// first-order change over the unclamped radius at most E: |∇ₜE|·r ≤ E per channel).
pub fn check_record(r: &IcRecord, params: &IcParams) -> Result<(), String> {
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !finite(&r.pos) {
        return Err(format!("position {:?} is not finite", r.pos));
    }
    let nl = r.n().length();
    if !(finite(&r.normal) && (nl - 1.0).abs() < 1e-3) {
        return Err(format!("normal {:?} is not unit length", r.normal));
    }
    if !(r.e.iter().all(|x| x.is_finite() && *x >= 0.0)) {
        return Err(format!("irradiance {:?} is not finite and non-negative", r.e));
    }
    if !(r.radius.is_finite() && r.radius > 0.0) {
        return Err(format!("radius {} is not positive and finite", r.radius));
    }
    if !(r.r_max.is_finite() && r.r_max > 0.0) {
        return Err(format!("r_max {} is not positive and finite", r.r_max));
    }
    if !(r.radius <= r.r_max * (1.0 + 1e-5)) {
        return Err(format!("radius {} is above its bound r_max {}", r.radius, r.r_max));
    }
    if r.r_unclamped.is_nan() || r.r_unclamped <= 0.0 {
        return Err(format!("unclamped radius {} is not positive", r.r_unclamped));
    }
    for ch in 0..3 {
        if !(finite(&r.grad_t[ch]) && finite(&r.grad_r[ch])) {
            return Err(format!("gradient of channel {ch} is not finite"));
        }
        if !params.gradients && (r.grad_t[ch] != [0.0; 4] || r.grad_r[ch] != [0.0; 4]) {
            return Err("gradients in a cache built without them".into());
        }
        let g = glam::Vec3::new(r.grad_t[ch][0], r.grad_t[ch][1], r.grad_t[ch][2]).length();
        let bound = r.e[ch] * 1.001 + 1e-6 * r.e[ch].max(1e-30);
        if g > 0.0 && !(g * r.r_unclamped <= bound) {
            return Err(format!(
                "translational gradient {g} of channel {ch} exceeds its bound (E {} over radius {})",
                r.e[ch], r.r_unclamped
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cache() -> IrradianceCache {
        let mut c = IrradianceCache::new(IcParams::default());
        for i in 0..4 {
            let mut r = IcRecord::new(glam::Vec3::new(i as f32, 0.0, 0.0), glam::Vec3::Y, 0.1, 2.0);
            r.e = [1.0, 0.5, 0.25];
            r.radius = 0.5;
            r.r_unclamped = 0.5;
            r.grad_t = [[1.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0; 4]];
            r.grad_r = [[3.0, 0.0, 0.0, 0.0]; 3];
            r.samples = 1024;
            c.records.push(r);
        }
        c
    }

    /// Caches written before the translational fields were added read as they were built: no translational
    /// extrapolation, and s = 1 / no fit should it be turned on.
    #[test]
    fn parameters_from_before_the_translational_fields_read_the_old_defaults() {
        let mut v = serde_json::to_value(IcParams::default()).unwrap();
        let m = v.as_object_mut().unwrap();
        for k in ["translational_extrapolation", "translational_scale", "translational_fit"] {
            assert!(m.remove(k).is_some(), "{k} is a field");
        }
        let q: IcParams = serde_json::from_value(v).unwrap();
        assert_eq!((q.translational_extrapolation, q.translational_scale, q.translational_fit), (false, 1.0, false));
        assert!(check_params(&q).is_ok());
    }

    #[test]
    fn round_trips() {
        let b = to_bytes(&cache(), 42);
        let c = from_bytes(&b, "c", 42).unwrap();
        assert_eq!(c.records, cache().records);
    }

    #[test]
    fn every_flipped_byte_is_refused() {
        let b = to_bytes(&cache(), 42);
        for i in 0..b.len() {
            for bit in [0x01u8, 0x80] {
                let mut x = b.clone();
                x[i] ^= bit;
                assert!(from_bytes(&x, "c", 42).is_err(), "byte {i} bit {bit:#x} flipped and loaded");
            }
        }
        // truncated anywhere, or with a byte appended
        for n in 0..b.len() {
            assert!(from_bytes(&b[..n], "c", 42).is_err(), "truncated to {n} bytes and loaded");
        }
        let mut x = b.clone();
        x.push(0);
        assert!(from_bytes(&x, "c", 42).is_err());
    }

    /// A file with a valid checksum but invalid records (written by hand, or by another program) is refused too.
    #[test]
    fn invalid_records_are_refused_even_with_a_valid_checksum() {
        type Damage = (&'static str, fn(&mut IcRecord));
        let bad: [Damage; 8] = [
            ("position", |r| r.pos[1] = f32::NAN),
            ("normal", |r| r.normal = [0.0; 3]),
            ("normal", |r| r.normal = [0.0, 2.0, 0.0]),
            ("irradiance", |r| r.e[0] = f32::INFINITY),
            ("radius", |r| r.radius = 0.0),
            ("radius", |r| r.radius = f32::INFINITY),
            ("gradient", |r| r.grad_r[2][1] = f32::NAN),
            ("gradient", |r| r.grad_t[0][0] = 1e30),
        ];
        for (what, f) in bad {
            let mut c = cache();
            f(&mut c.records[2]);
            let e = from_bytes(&to_bytes(&c, 42), "c.icache", 42).unwrap_err().to_string();
            assert!(e.contains("record 2") && e.contains(what) && e.contains("c.icache"), "{e}");
        }
        let mut c = cache();
        c.params.kappa = 0.0;
        assert!(from_bytes(&to_bytes(&c, 42), "c", 42).unwrap_err().to_string().contains("kappa"));
        // a translational scale outside [0, 1] (NaN is written as JSON null, refused when read)
        for s in [1.5f32, -0.1, f32::NAN] {
            let mut c = cache();
            c.params.translational_scale = s;
            let e = from_bytes(&to_bytes(&c, 42), "c", 42).unwrap_err().to_string();
            assert!(e.contains("parameters"), "scale {s}: {e}");
        }
        // another scene, another version
        assert!(matches!(from_bytes(&to_bytes(&cache(), 42), "c", 43), Err(CacheFileError::Scene { .. })));
        let mut b = to_bytes(&cache(), 42);
        b[8] = 1;
        assert!(matches!(from_bytes(&b, "c", 42), Err(CacheFileError::Version { found: 1, .. })));
    }
}
