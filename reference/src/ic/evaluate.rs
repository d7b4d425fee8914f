//! Stage `ic/evaluate` (§3.5): irradiance of a whole batch of records at once, by progressive hemisphere
//! sampling with an active list.
//!
//! Round r traces, for every still-active record, two complete scrambled Hammersley sets (shared by the batch) of
//! initial_rays·g^r / 2 rays each (g = `round_growth`; the paper's 1024, 4096, 16384, 65536 is g = 4, here
//! 256, 512, 1024, …) up to `max_round_rays`. The sums of set A ("even") and set B ("odd") over all rounds so far
//! give the error estimate r = |S_A − S_B| / max(S_A + S_B, floor · n) on luminance (≈ 0.8 × the relative standard
//! error where E is above the floor); a record whose r is below `accuracy` leaves the active list. The floor is
//! `error_floor` × the mean per-ray luminance of the build's first batch after its first round (`error_floor`),
//! so that dim records, whose absolute error is small, are not sampled to the relative accuracy of bright ones. Radiance along each ray is path traced with the PT's estimator and bounce
//! limits (the record's own scattering counts as the first diffuse bounce; the emission of the first hit is
//! direct light at the record and is not cached). The path's first vertex (the ray's hit) takes its light sample and
//! BSDF direction from the stratified streams (`rng::qmc`, index = record, sample = ray), as a camera path's first
//! vertex does: any aligned power-of-two block of a record's rays is then a net, so each round's sets stay
//! stratified (Sponza 512 px: 3 % fewer samples per record, +0.19 dB). The cosine-weighted estimate is E = π/N · Σ L.
//!
//! Radius: the harmonic mean of hit distances over rays more than 10° above the horizon, misses counting as ∞,
//! hits closer than 1e-6 × the scene radius ignored (self-hits, cracks); R = radius_scale × HMD, limited by the
//! translational gradient (R ≤ E/|∇E| per channel, Křivánek et al.). Gradients: rotational from every sample,
//! translational by Mitsuba 0.6's stratified formulation (Křivánek et al. 2005) on GRAD_M × GRAD_N cells.
use super::hemisphere::{hammersley_set, HemisphereSet, GRAD_M, GRAD_N};
use super::record::{IcParams, IcRecord};
use super::reuse::{reuse, ReuseSample, ReuseStats};
use crate::accel::Ray;
use crate::pt::{Counters, FirstHit, PathStart, PtContext};
use crate::rng::Rng;
use crate::sampling::{luminance, offset_ray_origin, Frame};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RoundStats {
    pub rays_per_record: u32,
    pub active_records: usize,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct EvalStats {
    pub records: usize,
    pub rounds: Vec<RoundStats>,
    pub rays_hemisphere: u64,
    pub rays_total: u64,
    pub seconds: f64,
    pub mean_samples_per_record: f64,
    /// the absolute floor of the error test: per-ray luminance (Σ L / n), 0 when off
    pub floor: f64,
    /// `ic/reuse` (with `IcParams::reuse_group` > 1)
    pub reuse: ReuseStats,
}

pub const NCELL: usize = GRAD_M * GRAD_N;
/// rays within 10° of the horizon do not count for the harmonic mean distance (cosθ > sin 10°)
pub const HMD_MIN_COS: f32 = 0.173_648_18;
/// hits closer than this do not count for the HMD (self-hits, cracks)
pub fn min_hit_distance(scene_radius: f32) -> f32 {
    1e-6 * scene_radius
}
/// the seed of the evaluation's random streams (distinct from the camera's)
pub fn stream_seed(seed: u32) -> u32 {
    seed ^ 0x1C1C_0000
}

/// A record's running sums over the rounds (the GPU stage fills the same fields).
#[derive(Clone)]
pub struct Acc {
    pub s: [DVec3; 2],
    /// Σ luminance(L)² over all rays (the standard error of `mean_rel_error`)
    pub s2: f64,
    pub n: u32,
    pub hmd_n: u32,
    pub hmd_inv: f64,
    pub rot: [DVec3; 3],
    pub cell_l: Vec<DVec3>,
    pub cell_n: Vec<u32>,
    pub cell_d: Vec<f32>,
    pub active: bool,
    pub error: f64,
    /// the first hits of the paths with non-zero radiance, kept for `ic/reuse` (with `IcParams::reuse_group`)
    pub reuse: Vec<ReuseSample>,
}

/// The absolute error floor of a build's evaluations: `fraction` × the mean, over a batch's records after their
/// first round, of their per-ray luminance Σ L / n (E/π). The CPU and the GPU evaluation both compute it here from
/// their sums, in record order.
pub fn error_floor(fraction: f32, sums: impl Iterator<Item = (Vec3, u32)>) -> f64 {
    let (mut total, mut k) = (0.0f64, 0usize);
    for (s, n) in sums {
        total += luminance(s) as f64 / n.max(1) as f64;
        k += 1;
    }
    if fraction > 0.0 && k > 0 {
        fraction as f64 * total / k as f64
    } else {
        0.0
    }
}

impl Default for Acc {
    fn default() -> Self {
        Self::new()
    }
}

impl Acc {
    /// The odd/even error estimate (luminance), relative to max(S_A + S_B, floor · n), and the convergence decision.
    pub fn update_error(&mut self, accuracy: f32, floor: f64) {
        let (la, lb) = (luminance(self.s[0].as_vec3()) as f64, luminance(self.s[1].as_vec3()) as f64);
        let denom = (la + lb).max(floor * self.n as f64);
        self.error = if denom > 0.0 { (la - lb).abs() / denom } else { 0.0 };
        // strictly below: accuracy 0 then traces every round (the closed-form tests), even where the half sums are
        // equal (a small light hit by as many rays of each set)
        if self.error < accuracy as f64 {
            self.active = false;
        }
    }

    pub fn new() -> Acc {
        Acc {
            s: [DVec3::ZERO; 2],
            s2: 0.0,
            n: 0,
            hmd_n: 0,
            hmd_inv: 0.0,
            rot: [DVec3::ZERO; 3],
            cell_l: vec![DVec3::ZERO; NCELL],
            cell_n: vec![0; NCELL],
            cell_d: vec![f32::INFINITY; NCELL],
            active: true,
            error: 1.0,
            reuse: Vec::new(),
        }
    }
}

/// What the hemisphere rays count at their first hit: indirect only (the cache of the IC renderer), or all
/// incoming light (for closed-form tests of the estimator).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Content {
    Indirect,
    Total,
}

/// Evaluate `records` (global ids `first_id..`) in place: e, samples, error, hmd, r_unclamped, radius
/// (= r_unclamped clamped to [r_min, r_max]), gradients. `floor`: the build's error floor (`EvalStats::floor` of its
/// first batch), or None to derive it from this batch's first round.
pub fn evaluate(
    records: &mut [IcRecord],
    first_id: u32,
    ctx: &PtContext,
    params: &IcParams,
    content: Content,
    floor: Option<f64>,
) -> EvalStats {
    let keep_paths = params.reuse_group > 1;
    let (mut stats, paths, n) = evaluate_rounds(records, first_id, ctx, params, content, floor, keep_paths);
    if keep_paths {
        let err = stats.reuse.mean_rel_error;
        if reuses(params, err) {
            let eps_d = min_hit_distance(ctx.lights.scene_radius);
            stats.reuse = reuse(records, &paths, &n, ctx.caster, params.reuse_group as usize, eps_d * 10.0);
            stats.reuse.mean_rel_error = err;
            stats.rays_total += stats.reuse.rays;
            stats.seconds += stats.reuse.seconds;
        } else {
            stats.reuse.skipped = true;
        }
    }
    stats
}

/// A batch's mean relative standard error of E, from each record's (Σ luminance, Σ luminance², rays); each record's
/// capped at 1, so that one that saw no light counts as noisy, not infinitely so. The CPU and the GPU evaluation
/// both decide path reuse by it (`reuses`), in record order.
pub fn mean_rel_error(sums: impl Iterator<Item = (f64, f64, u32)>) -> f64 {
    let (mut total, mut k) = (0.0f64, 0usize);
    for (s, s2, n) in sums {
        let n = n.max(1) as f64;
        let m = s / n;
        let e = if m > 0.0 { ((s2 / n - m * m).max(0.0) / n).sqrt() / m } else { 1.0 };
        total += e.min(1.0);
        k += 1;
    }
    if k > 0 {
        total / k as f64
    } else {
        0.0
    }
}

/// Whether a batch whose records have mean relative standard error `err` reuses its paths (a bound of 0: every
/// batch, even a noiseless one).
pub fn reuses(params: &IcParams, err: f64) -> bool {
    params.reuse_group > 1 && err >= params.reuse_min_error as f64
}

/// `evaluate` without `ic/reuse`, returning what it would reuse: each record's paths with non-zero radiance (in
/// ray order) and its ray count (the input of `reuse::reuse`, and of its GPU twin's stage test).
pub fn evaluate_with_paths(
    records: &mut [IcRecord],
    first_id: u32,
    ctx: &PtContext,
    params: &IcParams,
    content: Content,
    floor: Option<f64>,
) -> (EvalStats, Vec<Vec<ReuseSample>>, Vec<u32>) {
    evaluate_rounds(records, first_id, ctx, params, content, floor, true)
}

fn evaluate_rounds(
    records: &mut [IcRecord],
    first_id: u32,
    ctx: &PtContext,
    params: &IcParams,
    content: Content,
    floor: Option<f64>,
    keep_paths: bool,
) -> (EvalStats, Vec<Vec<ReuseSample>>, Vec<u32>) {
    let mut floor = floor;
    let t0 = Instant::now();
    let mut accs: Vec<Acc> = (0..records.len()).map(|_| Acc::new()).collect();
    let eps_d = min_hit_distance(ctx.lights.scene_radius);
    let cos_10 = HMD_MIN_COS;
    // the last vertex of a hemisphere path is lit by NEE alone where no area light nearby makes that heavy-tailed
    // (Lights::nee_alone_ok): one closest-hit ray fewer per hemisphere ray (the GPU stage passes the same `true`)
    let start = match content {
        Content::Indirect => PathStart {
            diffuse_bounces: 1 + params.gather,
            count_first_emission: false,
            count_first_environment: params.cache_environment,
            pixel: None,
            nee_only_last: true,
            stratified: true,
        },
        Content::Total => PathStart {
            diffuse_bounces: 1,
            count_first_emission: true,
            count_first_environment: true,
            pixel: None,
            nee_only_last: true,
            stratified: true,
        },
    };
    let seed = stream_seed(params.seed);
    let mut stats = EvalStats { records: records.len(), ..Default::default() };
    let mut counters = Counters::default();
    let mut round_rays = params.initial_rays.max(2 * params.group_rays).next_power_of_two();
    let max_round = params.max_round_rays.max(round_rays);
    let mut ray_base = 0u32; // index of the first ray of this round within each record's stream
    let mut round = 0u32;
    loop {
        let tr = Instant::now();
        let half = round_rays / 2;
        let sets: [HemisphereSet; 2] = [
            hammersley_set(half, params.group_rays, seed, 2 * round),
            hammersley_set(half, params.group_rays, seed, 2 * round + 1),
        ];
        let active = accs.iter().filter(|a| a.active).count();
        let c: Counters = records
            .par_iter()
            .zip(accs.par_iter_mut())
            .enumerate()
            .filter(|(_, (_, a))| a.active)
            .map(|(i, (rec, a))| {
                let mut c = Counters::default();
                let n = rec.n();
                let frame = Frame::new(n);
                let origin = offset_ray_origin(rec.p(), n);
                let id = first_id + i as u32;
                for (si, set) in sets.iter().enumerate() {
                    for (k, d) in set.dirs.iter().enumerate() {
                        let ray_index = ray_base + (si as u32) * half + k as u32;
                        let rng = Rng::new(seed, id, ray_index);
                        // tmin > 0: a record exactly on an edge (a G-buffer hit on the seam of two faces) would
                        // otherwise hit the adjacent face at t ≈ 0 and shade its far side — a light leak found by
                        // tests/stability.rs (skylight: records on the wall/roof seam saw the sunlit roof top)
                        let ray = Ray { tmin: eps_d * 10.0, ..Ray::new(origin, frame.to_world(*d)) };
                        let (l, t, first) = ctx.trace_first(ray, rng, &mut c, start);
                        if keep_paths && l.max_element() > 0.0 {
                            a.reuse.push(match first {
                                Some(FirstHit { p: x, ng, ns, lambertian: true }) if t > eps_d => {
                                    ReuseSample::Point { x, ng, ns, l }
                                }
                                None if t == f32::INFINITY => ReuseSample::Sky { dir: ray.dir, l },
                                _ => ReuseSample::Own { l },
                            });
                        }
                        let ld = l.as_dvec3();
                        a.s[si] += ld;
                        a.s2 += (luminance(l) as f64).powi(2);
                        let cell = set.cell[k] as usize;
                        a.cell_l[cell] += ld;
                        a.cell_n[cell] += 1;
                        if t > eps_d {
                            a.cell_d[cell] = a.cell_d[cell].min(t);
                        }
                        if d.z > cos_10 {
                            a.hmd_n += 1;
                            if t.is_finite() && t > eps_d {
                                a.hmd_inv += 1.0 / t as f64;
                            }
                        }
                        // rotational gradient: ∫ L (n × ω) dω, estimated with pdf cosθ/π
                        let v = DVec3::new(-d.y as f64, d.x as f64, 0.0) / d.z as f64;
                        for ch in 0..3 {
                            a.rot[ch] += v * ld[ch];
                        }
                    }
                }
                a.n += round_rays;
                if let Some(f) = floor {
                    a.update_error(params.accuracy, f);
                }
                c
            })
            .reduce(Counters::default, |mut x, y| {
                x += y;
                x
            });
        counters += c;
        // the first round of the build's first batch sets the floor, then judges its records
        if floor.is_none() {
            let f = error_floor(params.error_floor, accs.iter().map(|a| ((a.s[0] + a.s[1]).as_vec3(), a.n)));
            floor = Some(f);
            accs.iter_mut().for_each(|a| a.update_error(params.accuracy, f));
        }
        stats.rounds.push(RoundStats {
            rays_per_record: round_rays,
            active_records: active,
            seconds: tr.elapsed().as_secs_f64(),
        });
        ray_base += round_rays;
        if round_rays >= max_round || !accs.iter().any(|a| a.active) {
            break;
        }
        // capped at the largest round (rounded up to a power of two, as every round is)
        round_rays = round_rays.saturating_mul(params.round_growth.max(2)).min(max_round.next_power_of_two());
        round += 1;
    }
    let mut total_samples = 0u64;
    for (rec, a) in records.iter_mut().zip(&accs) {
        finish(rec, a, params);
        total_samples += a.n as u64;
    }
    stats.reuse.mean_rel_error =
        mean_rel_error(accs.iter().map(|a| (luminance((a.s[0] + a.s[1]).as_vec3()) as f64, a.s2, a.n)));
    let paths: Vec<Vec<ReuseSample>> = accs.iter_mut().map(|a| std::mem::take(&mut a.reuse)).collect();
    let n: Vec<u32> = accs.iter().map(|a| a.n).collect();
    stats.rays_hemisphere = total_samples;
    stats.rays_total = counters.closest + counters.shadow;
    stats.seconds = t0.elapsed().as_secs_f64();
    stats.mean_samples_per_record = total_samples as f64 / records.len().max(1) as f64;
    stats.floor = floor.unwrap_or(0.0);
    (stats, paths, n)
}

/// Irradiance, radius, gradients of a record from its sums (shared by the CPU and GPU evaluations).
pub fn finish(rec: &mut IcRecord, a: &Acc, params: &IcParams) {
    let n = a.n.max(1) as f64;
    let e = (a.s[0] + a.s[1]) * (PI / n);
    rec.e = e.as_vec3().to_array();
    rec.samples = a.n;
    rec.error = a.error as f32;
    let hmd = if a.hmd_inv > 0.0 { (a.hmd_n as f64 / a.hmd_inv) as f32 } else { f32::INFINITY };
    rec.hmd = hmd;
    let frame = Frame::new(rec.n());
    // rotational gradient (world)
    let mut grad_r = [[0.0f32; 4]; 3];
    for (g_out, rot) in grad_r.iter_mut().zip(&a.rot) {
        let g = frame.to_world((*rot * (PI / n)).as_vec3());
        *g_out = [g.x, g.y, g.z, 0.0];
    }
    // translational gradient on the cells (Křivánek et al. 2005 / Mitsuba 0.6 HemisphereSampler)
    let (m, nn) = (GRAD_M, GRAD_N);
    let l = |j: usize, k: usize| {
        let c = j * nn + k;
        a.cell_l[c] / a.cell_n[c].max(1) as f64
    };
    // a cell without samples (sets smaller than GRAD_M × GRAD_N) contributes no boundary terms
    let has = |j: usize, k: usize| a.cell_n[j * nn + k] > 0;
    let d = |j: usize, k: usize| a.cell_d[j * nn + k] as f64;
    let mut gt = [DVec3::ZERO; 3];
    for k in 0..nn {
        let phi_k = 2.0 * PI * (k as f64 + 0.5) / nn as f64;
        let u_k = DVec3::new(phi_k.cos(), phi_k.sin(), 0.0);
        let phi_m = 2.0 * PI * k as f64 / nn as f64 + 0.5 * PI;
        let v_km = DVec3::new(phi_m.cos(), phi_m.sin(), 0.0);
        for j in 0..m {
            let cos_tm = (1.0 - j as f64 / m as f64).sqrt();
            let sin_tm = (j as f64 / m as f64).sqrt();
            let cos_tp = (1.0 - (j + 1) as f64 / m as f64).max(0.0).sqrt();
            let sin_tc = ((j as f64 + 0.5) / m as f64).sqrt();
            let cos_tc = (1.0 - (j as f64 + 0.5) / m as f64).sqrt();
            if j > 0 && has(j, k) && has(j - 1, k) {
                let rmin = d(j, k).min(d(j - 1, k));
                if rmin.is_finite() {
                    let w = 2.0 * PI * cos_tm * cos_tm * sin_tm / (nn as f64 * rmin);
                    let dl = l(j, k) - l(j - 1, k);
                    for ch in 0..3 {
                        gt[ch] += u_k * (dl[ch] * w);
                    }
                }
            }
            let km = (k + nn - 1) % nn;
            let rmin = d(j, k).min(d(j, km));
            if rmin.is_finite() && has(j, k) && has(j, km) {
                let w = cos_tc * (cos_tm - cos_tp) / (rmin * sin_tc);
                let dl = l(j, k) - l(j, km);
                for ch in 0..3 {
                    gt[ch] += v_km * (dl[ch] * w);
                }
            }
        }
    }
    let mut grad_t = [[0.0f32; 4]; 3];
    let mut r = params.radius_scale * hmd;
    for ch in 0..3 {
        let g = frame.to_world(gt[ch].as_vec3());
        grad_t[ch] = [g.x, g.y, g.z, 0.0];
        // gradient limit: the first-order change over the radius must not exceed E itself
        let gl = g.length();
        if params.gradients && gl > 0.0 && rec.e[ch] > 0.0 {
            r = r.min(rec.e[ch] / gl);
        }
    }
    if params.gradients {
        rec.grad_t = grad_t;
        rec.grad_r = grad_r;
    } else {
        rec.grad_t = [[0.0; 4]; 3];
        rec.grad_r = [[0.0; 4]; 3];
    }
    rec.r_unclamped = r;
    rec.radius = r.max(rec.r_min).min(rec.r_max);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_batch_noise_figure_is_the_mean_relative_standard_error() {
        // constant radiance: no error; no light: counts as 1; L ∈ {0, 2} with equal odds over n = 4 rays:
        // mean 1, variance 1, s.e. 1/√4 = 0.5
        assert_eq!(mean_rel_error([(8.0, 16.0, 4)].into_iter()), 0.0);
        assert_eq!(mean_rel_error([(0.0, 0.0, 4)].into_iter()), 1.0);
        assert!((mean_rel_error([(4.0, 8.0, 4)].into_iter()) - 0.5).abs() < 1e-12);
        assert!((mean_rel_error([(4.0, 8.0, 4), (8.0, 16.0, 4)].into_iter()) - 0.25).abs() < 1e-12);
        assert_eq!(mean_rel_error(std::iter::empty()), 0.0);
        let p = IcParams { reuse_group: 16, reuse_min_error: 0.1, ..Default::default() };
        assert!(
            reuses(&p, 0.2)
                && !reuses(&p, 0.09)
                && reuses(&IcParams { reuse_min_error: 0.0, ..p }, 0.0)
                && !reuses(&IcParams { reuse_group: 1, ..p }, 0.2)
        );
    }
}
