//! Stage `ic/refine`: the cache keeps learning after it is built. Every record traces more hemisphere rays, on a
//! stream of its own per generation, and the new estimate is merged into the record's, weighted by ray counts, so
//! a record's E and gradients converge as 1/√n with the time given to them.
//!
//! Why: a built cache's error is frozen. At 512 rays a record's E has ~19 % rms error (Sponza), and that noise is
//! what keeps IC's ꟻLIP flat while PT + OIDN's keeps falling: the same records re-evaluated at 8,192 rays take
//! Sponza's ꟻLIP from 0.053 to 0.037 (BENCHMARKS.md). Positions, normals and radii stay as insertion left them,
//! so the octree stays valid and only the values change.
//!
//! How: records are refined in Z-curve order, in chunks bounded by the paths they keep (`chunk_records`), each
//! chunk one call of the backend's `ic/evaluate` with one round of `rays` rays (accuracy 0: no record stops
//! early), the build's error floor, and path reuse within the chunk where its records are noisy (as a build
//! batch). The GPU twin is the GPU's evaluation on the same records and stream; the merge is this module's on
//! both backends, as `evaluate::finish` is.
use super::backend::{IcBackend, StageResult};
use super::cache::{cap_gradient, IrradianceCache};
use super::morton::{morton, morton_frame_of};
use super::record::{IcParams, IcRecord};
use crate::pt::Progress;
use std::time::Instant;

/// The CLI's share of the time after the build that refinement takes (`anytime.refine_share`), the rest going to
/// the final render (BENCHMARKS.md, "The anytime cache").
pub const REFINE_SHARE: f32 = 0.5;

/// The CLI's refinement share for a cache read after `gather` path-traced bounces: none for a final gather, whose
/// image averages the records' noise over a hemisphere (Sponza 256 px, --time 8 and 32, gather 1 + OIDN: refine
/// 0.2 lost 0.2–0.3 dB and FLIP 0.0002–0.0010 against 0; BENCHMARKS.md, "The final gather")
pub fn refine_share_for(gather: u32) -> f32 {
    if gather > 0 {
        0.0
    } else {
        REFINE_SHARE
    }
}
/// The share of the records each refinement generation takes, those with the largest `noise_score` (1: all). All:
/// half (the noisiest by absolute error) took Sponza's FLIP at --time 16 from 0.0429 to 0.0444–0.0448 and left
/// Sibenik within its noise (two interleaved pairs at 256 px; BENCHMARKS.md, "The anytime cache")
pub const REFINE_FOCUS: f32 = 1.0;
/// The CLI's share of that time a time budget's densification may take (`anytime.densify_share`)
pub const DENSIFY_SHARE: f32 = 0.5;

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GenerationStats {
    pub generation: u32,
    pub rays_per_record: u32,
    pub records: usize,
    pub chunks: usize,
    /// chunks whose records reused each other's paths
    pub reuse_chunks: usize,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RefineStats {
    pub generations: Vec<GenerationStats>,
    pub rays_hemisphere: u64,
    pub seconds: f64,
    /// the records' mean hemisphere rays after refinement
    pub mean_samples_per_record: f64,
}

/// The seed of generation `g`'s streams: distinct from the build's (`g` starts at 1) and from every other
/// generation's, on both backends (the evaluation derives its streams from `IcParams::seed`).
pub fn generation_seed(seed: u32, g: u32) -> u32 {
    // a bijective mix (odd multiplier, xor-shift): different g give different seeds for one build seed
    let mut x = seed ^ g.wrapping_mul(0x9E37_79B9);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^ (x >> 15)
}

/// Records per evaluation chunk for `rays` rays each: at most 2^23 paths per chunk (the paths kept for reuse take
/// ~48 bytes each on the CPU), at least 64 records, at most 16,384.
pub fn chunk_records(rays: u32) -> usize {
    ((1usize << 23) / rays.max(1) as usize).clamp(64, 16_384)
}

/// The parameters of one refinement round: `rays` rays (one round, a power of two ≥ 2·group_rays), no early out,
/// generation `g`'s stream.
pub fn generation_params(p: &IcParams, g: u32, rays: u32) -> IcParams {
    let rays = rays.max(2 * p.group_rays).next_power_of_two();
    IcParams { seed: generation_seed(p.seed, g), initial_rays: rays, max_round_rays: rays, accuracy: 0.0, ..*p }
}

/// Merge `b`, an independent estimate of the same record, into `a`: E and both gradients averaged with weights
/// n_a : n_b (each unbiased, so the mixture is), the odd/even error combined as independent errors, the rays
/// summed. Position, normal and radii are `a`'s; the translational gradient is bounded again as insertion bounds
/// it (`|∇ₜE|·R ≤ E` over the unclamped and the final radius).
pub fn merge(a: &mut IcRecord, b: &IcRecord) {
    let (na, nb) = (a.samples as f64, b.samples as f64);
    if nb <= 0.0 {
        return;
    }
    let (wa, wb) = ((na / (na + nb)) as f32, (nb / (na + nb)) as f32);
    for c in 0..3 {
        a.e[c] = wa * a.e[c] + wb * b.e[c];
        for k in 0..3 {
            a.grad_t[c][k] = wa * a.grad_t[c][k] + wb * b.grad_t[c][k];
            a.grad_r[c][k] = wa * a.grad_r[c][k] + wb * b.grad_r[c][k];
        }
    }
    a.error = (((na * a.error as f64).powi(2) + (nb * b.error as f64).powi(2)).sqrt() / (na + nb)) as f32;
    a.samples = a.samples.saturating_add(b.samples);
    for c in 0..3 {
        let g = a.grad_t[c];
        let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if len > 0.0 && len * a.r_unclamped > a.e[c] {
            let k = a.e[c] / (len * a.r_unclamped);
            a.grad_t[c] = [g[0] * k, g[1] * k, g[2] * k, 0.0];
        }
    }
    cap_gradient(a);
}

/// The records' refinement order: along the Z-curve, ties in index order, so that a chunk (and the reuse groups
/// within it) holds neighbours.
pub fn order(records: &[IcRecord]) -> Vec<u32> {
    let (lo, inv) = morton_frame_of(records.iter().map(|r| r.p()));
    let mut o: Vec<(u32, u32)> = records.iter().enumerate().map(|(i, r)| (morton(r.p(), lo, inv), i as u32)).collect();
    o.sort_unstable();
    o.into_iter().map(|(_, i)| i).collect()
}

/// One generation `g` (≥ 1): every record traces `rays` more hemisphere rays (rounded as `generation_params`
/// rounds them) on the generation's stream, evaluated by `backend` chunk by chunk and merged.
pub fn refine_generation(
    cache: &mut IrradianceCache,
    backend: &dyn IcBackend,
    g: u32,
    rays: u32,
) -> StageResult<GenerationStats> {
    refine_generation_focused(cache, backend, g, rays, 1.0)
}

/// A record's noise in the image per ray it would add: (odd/even error × luminance of E)² / rays, the variance of
/// its absolute error over its rays (what one more ray removes most of where it is largest).
pub fn noise_score(r: &IcRecord) -> f64 {
    let a = r.error as f64 * crate::sampling::luminance(r.irradiance()) as f64;
    if a.is_finite() {
        a * a / r.samples.max(1) as f64
    } else {
        0.0
    }
}

/// The records a focused generation refines: the share `focus` (at least one) with the largest `noise_score`, ties
/// in index order; all of them at `focus` ≥ 1. In index order.
pub fn focus_set(records: &[IcRecord], focus: f32) -> Vec<u32> {
    let n = records.len();
    let k = focus_set_len(n, focus);
    let mut by: Vec<(f64, u32)> = records.iter().enumerate().map(|(i, r)| (noise_score(r), i as u32)).collect();
    by.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut ids: Vec<u32> = by.into_iter().take(k).map(|(_, i)| i).collect();
    ids.sort_unstable();
    ids
}

/// `refine_generation` on the `focus_set` of the records only.
pub fn refine_generation_focused(
    cache: &mut IrradianceCache,
    backend: &dyn IcBackend,
    g: u32,
    rays: u32,
    focus: f32,
) -> StageResult<GenerationStats> {
    let t = Instant::now();
    let params = generation_params(&cache.params, g, rays);
    let ids: Vec<u32> = if focus >= 1.0 {
        order(&cache.records)
    } else {
        let set = focus_set(&cache.records, focus);
        let sub: Vec<IcRecord> = set.iter().map(|&i| cache.records[i as usize]).collect();
        order(&sub).into_iter().map(|j| set[j as usize]).collect()
    };
    let chunk = chunk_records(params.initial_rays);
    // with accuracy 0 no record stops early, so the floor only names the error; a loaded cache has none
    let floor = Some(cache.eval_floor.unwrap_or(0.0));
    let mut st = GenerationStats {
        generation: g,
        rays_per_record: params.initial_rays,
        records: ids.len(),
        ..Default::default()
    };
    for (k, part) in ids.chunks(chunk).enumerate() {
        let mut batch: Vec<IcRecord> = part.iter().map(|&i| cache.records[i as usize]).collect();
        let ev = backend.evaluate(&mut batch, (k * chunk) as u32, &params, floor)?;
        st.reuse_chunks += (ev.reuse.groups > 0) as usize;
        for (&i, b) in part.iter().zip(&batch) {
            merge(&mut cache.records[i as usize], b);
        }
        st.chunks += 1;
    }
    st.seconds = t.elapsed().as_secs_f64();
    Ok(st)
}

/// Refine for about `seconds`: generations of doubling rays (each as many as the records hold, at least 64),
/// each sized so that its cost — predicted from the one before it, or from `seconds_per_ray` (the build's
/// evaluation rate) before the first — fits in the time left. Stops when not even 64 rays per record fit.
pub fn refine_for(
    cache: &mut IrradianceCache,
    backend: &dyn IcBackend,
    seconds: f64,
    seconds_per_ray: Option<f64>,
    focus: f32,
    progress: &dyn Progress,
) -> StageResult<RefineStats> {
    let t0 = Instant::now();
    let n = focus_set_len(cache.records.len(), focus) as f64;
    let mut per_ray = seconds_per_ray.filter(|s| *s > 0.0 && s.is_finite());
    refine_while(cache, backend, focus, progress, |doubling, min, last| {
        if let Some(g) = last {
            per_ray = Some(g.seconds / (g.rays_per_record as f64 * g.records as f64).max(1.0));
        }
        let left = seconds - t0.elapsed().as_secs_f64();
        // no rate known yet: a probe of the smallest generation first
        let Some(c) = per_ray else { return (left > 0.0).then_some(min) };
        let mut rays = doubling;
        while rays > min && c * rays as f64 * n > left {
            rays /= 2;
        }
        (c * rays as f64 * n <= left).then_some(rays)
    })
}

/// Refine by `rays` more hemisphere rays per record (deterministic: an spp budget's refinement): generations of
/// doubling rays, the last one the largest power of two that is left, down to 64.
pub fn refine_rays(
    cache: &mut IrradianceCache,
    backend: &dyn IcBackend,
    rays: u64,
    focus: f32,
    progress: &dyn Progress,
) -> StageResult<RefineStats> {
    // the budget is per record of the whole cache: a focused generation spends its rays × its share
    let share = focus_set_len(cache.records.len(), focus) as f64 / cache.records.len().max(1) as f64;
    let mut left = rays as f64;
    refine_while(cache, backend, focus, progress, |doubling, min, last| {
        left -= last.map_or(0.0, |g| g.rays_per_record as f64 * share);
        let left = left.max(0.0) as u64;
        let mut r = doubling as u64;
        while r > min as u64 && r > left {
            r /= 2;
        }
        (r <= left).then_some(r as u32)
    })
}

/// Generations while `next(doubling, min, last generation)` gives the rays of the next one (powers of two):
/// `doubling` is as many rays as the records hold on average (a power of two, at least `min`, 64 or two sector
/// groups).
fn refine_while(
    cache: &mut IrradianceCache,
    backend: &dyn IcBackend,
    focus: f32,
    progress: &dyn Progress,
    mut next: impl FnMut(u32, u32, Option<&GenerationStats>) -> Option<u32>,
) -> StageResult<RefineStats> {
    let t0 = Instant::now();
    let mut st = RefineStats::default();
    let n = cache.records.len();
    let min = (2 * cache.params.group_rays).max(64).next_power_of_two();
    if n > 0 {
        for g in 1.. {
            let doubling = (mean_samples(cache) as u32).max(min).next_power_of_two();
            let Some(rays) = next(doubling, min, st.generations.last()) else { break };
            progress.start(1, &format!("ic: refine {g} (+{rays} rays)"));
            let gs = refine_generation_focused(cache, backend, g, rays, focus)?;
            progress.advance(1);
            progress.finish();
            st.rays_hemisphere += gs.rays_per_record as u64 * gs.records as u64;
            st.generations.push(gs);
        }
    }
    st.seconds = t0.elapsed().as_secs_f64();
    st.mean_samples_per_record = mean_samples(cache);
    Ok(st)
}

/// `refine_rays`' budget for an spp budget: refinement gets `share` of the time after the build if a record's
/// hemisphere ray costs what a camera sample does, i.e. share / (1 − share) × spp × pixels / records rays per record.
pub fn rays_for_spp(share: f32, spp: u32, pixels: u64, records: usize) -> u64 {
    if !(share > 0.0) || records == 0 {
        return 0;
    }
    let s = share.min(0.95) as f64;
    (s / (1.0 - s) * spp as f64 * pixels as f64 / records as f64) as u64
}

/// Rays per record that keep an image's record noise when κ grows from `kappa0` (where records held `n0`) to
/// `kappa`: a lookup's support has (κ₀/κ)² the area, so it averages that share of the records, and each record's
/// variance must fall by as much: n0 · (κ/κ₀)².
pub fn rays_to_hold_noise(n0: f64, kappa0: f32, kappa: f32) -> f64 {
    n0 * (kappa as f64 / kappa0.max(1e-6) as f64).powi(2)
}

fn focus_set_len(n: usize, focus: f32) -> usize {
    // (less a hair: 0.4 as an f32 times 5 is 2.00000003, whose ceiling would be 3)
    if focus >= 1.0 {
        n
    } else {
        ((n as f64 * focus.max(0.0) as f64 - 1e-6).ceil() as usize).clamp(1.min(n), n)
    }
}

/// The records' mean hemisphere rays.
pub fn mean_samples(cache: &IrradianceCache) -> f64 {
    cache.records.iter().map(|r| r.samples as f64).sum::<f64>() / cache.records.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn generation_seeds_differ_from_each_other() {
        let mut s: Vec<u32> = (1..1000).map(|g| generation_seed(7, g)).collect();
        s.sort_unstable();
        s.dedup();
        assert_eq!(s.len(), 999);
        assert_ne!(generation_seed(7, 1), generation_seed(8, 1));
        let p = generation_params(&IcParams { group_rays: 32, ..Default::default() }, 3, 100);
        assert_eq!((p.initial_rays, p.max_round_rays, p.accuracy), (128, 128, 0.0));
        assert_eq!(chunk_records(512), 16_384);
        assert_eq!(chunk_records(1 << 16), 128);
    }

    #[test]
    fn merge_weighs_by_rays_and_keeps_the_gradient_bound() {
        let mut a = IcRecord::new(Vec3::ZERO, Vec3::Z, 0.01, 10.0);
        a.e = [1.0, 2.0, 3.0];
        a.samples = 512;
        a.error = 0.2;
        a.radius = 1.0;
        a.r_unclamped = 1.0;
        a.grad_t = [[0.5, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]];
        let mut b = a;
        b.e = [2.0, 2.0, 0.0];
        b.samples = 1536;
        b.error = 0.1;
        b.grad_t = [[0.5, 0.0, 0.0, 0.0], [4.0, 0.0, 0.0, 0.0], [0.0; 4]];
        b.radius = 5.0; // the new estimate's own radius is not taken
        merge(&mut a, &b);
        assert_eq!(a.samples, 2048);
        assert!((a.e[0] - 1.75).abs() < 1e-6 && (a.e[1] - 2.0).abs() < 1e-6 && (a.e[2] - 0.75).abs() < 1e-6);
        assert_eq!(a.radius, 1.0);
        // error: sqrt((512·0.2)² + (1536·0.1)²) / 2048
        assert!((a.error as f64 - ((512.0f64 * 0.2).powi(2) + (1536.0f64 * 0.1).powi(2)).sqrt() / 2048.0).abs() < 1e-6);
        assert!((a.grad_t[0][0] - 0.5).abs() < 1e-6);
        // channel 1: the mean gradient 3 over radius 1 would change E = 2 by 3: capped to |∇E|·R = E
        assert!((a.grad_t[1][0] - 2.0).abs() < 1e-5, "{:?}", a.grad_t[1]);
        // nothing to merge: unchanged
        let before = a;
        merge(&mut a, &IcRecord { samples: 0, ..b });
        assert_eq!(a, before);
    }

    #[test]
    fn a_focused_generation_takes_the_noisiest_records() {
        let rec = |e: f32, err: f32, n: u32| IcRecord {
            e: [e; 3],
            error: err,
            samples: n,
            ..IcRecord::new(Vec3::ZERO, Vec3::Z, 0.01, 1.0)
        };
        // scores: (err·E)²/n = 0.01, 1.0, 0.25, 0.25 (ties by index), 0
        let r = vec![rec(1.0, 0.1, 1), rec(10.0, 0.1, 1), rec(10.0, 0.1, 4), rec(5.0, 0.1, 1), rec(0.0, 0.5, 1)];
        assert!((noise_score(&r[1]) - 1.0).abs() < 1e-6 && (noise_score(&r[2]) - 0.25).abs() < 1e-6);
        assert_eq!(focus_set(&r, 0.4), vec![1, 2]);
        assert_eq!(focus_set(&r, 0.6), vec![1, 2, 3]);
        assert_eq!(focus_set(&r, 1.0), vec![0, 1, 2, 3, 4]);
        assert_eq!(focus_set(&r, 0.0), vec![1], "at least one");
        assert!(focus_set(&[], 0.5).is_empty());
    }

    #[test]
    fn the_order_follows_the_z_curve() {
        let rec = |x: f32| IcRecord::new(Vec3::new(x, 0.0, 0.0), Vec3::Z, 0.01, 1.0);
        let r = vec![rec(3.0), rec(0.0), rec(2.0), rec(1.0)];
        assert_eq!(order(&r), vec![1, 3, 2, 0]);
    }
}
