//! Stage `ic/reuse`: path reuse between the records of a batch (Bekaert, Sbert and Halton 2002, "Accelerating
//! path tracing by re-using paths", applied to record evaluation). The GPU twin is `gpu/src/ic/reuse.rs`.
//!
//! Why: at 512 rays a record's irradiance has ~19 % rms relative error (Sponza 256 px), the plain Monte Carlo rate,
//! and that frozen noise is all of IC's ꟻLIP deficit against PT + OIDN (BENCHMARKS.md, "Ablation"). Smoothing the
//! records' values does not help: neighbours' extrapolations differ from a record's E as much as its noise does.
//! Reusing their *paths* does, without that bias: a path's first hit x on a Lambertian surface leaves x with the
//! same radiance in every direction, so any record that sees x can count it, weighted by its own geometry.
//!
//! How: the batch's records are cut into groups of `g` along the Z-curve. Each hemisphere path of record k whose first
//! hit x is Lambertian (or which escapes to the sky, direction ω) is connected to every other record m of the group
//! by a shadow ray. The group's samples are combined by the balance heuristic over the records' own densities, the
//! cosine pdf in area measure p_m(x) = (n_m·ω_m / π)·(n_x·(−ω_m)) / d_m² (in solid angle, cos θ_m / π, for the sky):
//!   E_m = Σ_s π L_s p_m(s) / Σ_{m'} N_{m'} p_{m'}(s),
//! summed over the valid m' only: x visible from m', on the side of x's surface the path came from, in front of x's
//! shading normal (so x shades alike for every m'). With one record it is π/N Σ L, the record's own estimate.
//! Unbiased, because each record's own technique covers every point it can see. Points that only their own record
//! may use (a glossy surface, or a shading normal that flipped) keep weight 1 there. Only E changes, and the
//! gradients with it by the same factor (so ∇E/E stays the record's own); the harmonic mean distance, the radius and
//! the odd/even error stay the record's own.
use super::morton::{morton, morton_frame_of};
use super::record::IcRecord;
use crate::accel::{Ray, RayCaster};
use crate::sampling::offset_ray_origin;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::f64::consts::PI;

/// One hemisphere path's first hit, as the other records of its group may reuse it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReuseSample {
    /// radiance that only the record that traced it can use (a non-Lambertian hit, a flipped shading normal)
    Own { l: Vec3 },
    /// a Lambertian first hit x: `ng` the geometric normal on the side the path came from, `ns` its shading normal
    Point { x: Vec3, ng: Vec3, ns: Vec3, l: Vec3 },
    /// a path that escaped, in world direction `dir` (the sky the cache holds)
    Sky { dir: Vec3, l: Vec3 },
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReuseStats {
    pub groups: usize,
    /// shadow rays traced between records and other records' samples
    pub rays: u64,
    /// samples counted per record, on average (own ones included; each valid connection counts one)
    pub mean_samples_per_record: f64,
    pub seconds: f64,
    /// the batch's mean relative standard error of E before reuse (`evaluate::mean_rel_error`)
    pub mean_rel_error: f64,
    /// the batch's records were quieter than `IcParams::reuse_min_error`: no reuse
    pub skipped: bool,
}

/// The records' groups: indices in Z-curve order (ties in index order), cut into runs of `g`.
pub fn groups(records: &[IcRecord], g: usize) -> Vec<Vec<usize>> {
    if records.is_empty() || g == 0 {
        return vec![];
    }
    let (lo, inv) = morton_frame_of(records.iter().map(|r| r.p()));
    let mut order: Vec<(u32, usize)> = records.iter().enumerate().map(|(i, r)| (morton(r.p(), lo, inv), i)).collect();
    order.sort_unstable();
    order.chunks(g).map(|c| c.iter().map(|x| x.1).collect()).collect()
}

/// Replace each record's irradiance by its group's estimate. `samples[i]` are record i's paths with non-zero
/// radiance and `n[i]` the number of paths it traced (zero-radiance paths add nothing to any record). `tmin`: the
/// shadow rays' start, as the hemisphere rays'. Deterministic: groups are independent and summed in sample order.
pub fn reuse(
    records: &mut [IcRecord],
    samples: &[Vec<ReuseSample>],
    n: &[u32],
    caster: &dyn RayCaster,
    g: usize,
    tmin: f32,
) -> ReuseStats {
    let t0 = std::time::Instant::now();
    let groups = groups(records, g);
    let recs: &[IcRecord] = records;
    let out: Vec<(Vec<Vec3>, u64, u64)> =
        groups.par_iter().map(|grp| reuse_group(recs, grp, samples, n, caster, tmin)).collect();
    let (mut rays, mut counted) = (0u64, 0u64);
    for (grp, (e, r, c)) in groups.iter().zip(out) {
        rays += r;
        counted += c;
        for (&i, e) in grp.iter().zip(e) {
            set_irradiance(&mut records[i], e);
        }
    }
    ReuseStats {
        groups: groups.len(),
        rays,
        mean_samples_per_record: counted as f64 / records.len().max(1) as f64,
        seconds: t0.elapsed().as_secs_f64(),
        ..Default::default()
    }
}

/// A record's E from its group. Its gradients stay its own, except that the translational one is shortened where
/// the new E is below the bound |∇ₜE|·R_unclamped ≤ E that `evaluate::finish` set (and a cache file is checked for).
pub fn set_irradiance(r: &mut IcRecord, e: Vec3) {
    for c in 0..3 {
        r.e[c] = e[c];
        let g = &mut r.grad_t[c];
        let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if len * r.r_unclamped > e[c] && len > 0.0 {
            let k = e[c] / (len * r.r_unclamped);
            for v in g.iter_mut().take(3) {
                *v *= k;
            }
        }
    }
}

fn reuse_group(
    recs: &[IcRecord],
    grp: &[usize],
    samples: &[Vec<ReuseSample>],
    n: &[u32],
    caster: &dyn RayCaster,
    tmin: f32,
) -> (Vec<Vec3>, u64, u64) {
    let p: Vec<Vec3> = grp.iter().map(|&i| recs[i].p()).collect();
    let nrm: Vec<Vec3> = grp.iter().map(|&i| recs[i].n()).collect();
    let origin: Vec<Vec3> = grp.iter().map(|&i| offset_ray_origin(recs[i].p(), recs[i].n())).collect();
    let count: Vec<f64> = grp.iter().map(|&i| n[i].max(1) as f64).collect();
    let mut e = vec![DVec3::ZERO; grp.len()];
    let mut pdf = vec![0.0f64; grp.len()];
    let (mut rays, mut counted) = (0u64, 0u64);
    for (k, &ik) in grp.iter().enumerate() {
        for s in &samples[ik] {
            let l = match *s {
                ReuseSample::Own { l } => {
                    e[k] += l.as_dvec3() * (PI / count[k]);
                    counted += 1;
                    continue;
                }
                ReuseSample::Point { l, .. } | ReuseSample::Sky { l, .. } => l.as_dvec3(),
            };
            let mut den = 0.0f64;
            for m in 0..grp.len() {
                pdf[m] = 0.0;
                // the record's density of this sample (0 where it could not have drawn it)
                // (the record that traced the sample drew it: its tests are not repeated, so that rounding near a
                // grazing angle cannot drop a sample's own technique)
                let own = m == k;
                let (w, q) = match *s {
                    ReuseSample::Point { x, ng, ns, .. } => {
                        let v = x - p[m];
                        let d = v.length();
                        if !(d > 0.0) {
                            continue;
                        }
                        let w = v / d;
                        let (cx, cs) = (-ng.dot(w), -ns.dot(w));
                        if !own && (cx <= 0.0 || cs <= 0.0) {
                            continue; // the far side of x's surface, or where its shading normal would flip
                        }
                        (w, cx.abs() as f64 / (d as f64 * d as f64))
                    }
                    ReuseSample::Sky { dir, .. } => (dir, 1.0),
                    ReuseSample::Own { .. } => unreachable!(),
                };
                let cm = if own { nrm[m].dot(w).abs() } else { nrm[m].dot(w) };
                if !(cm > 0.0) {
                    continue;
                }
                if m != k {
                    rays += 1;
                    let ray = match *s {
                        ReuseSample::Point { x, .. } => {
                            let v = x - origin[m];
                            let d = v.length();
                            // stop short of x so that its own surface does not occlude it
                            Ray { tmin, ..Ray::segment(origin[m], v / d, d * (1.0 - 1e-3)) }
                        }
                        _ => Ray { tmin, ..Ray::new(origin[m], w) },
                    };
                    if caster.occluded(&ray) {
                        continue;
                    }
                }
                pdf[m] = cm as f64 / PI * q;
                den += count[m] * pdf[m];
            }
            if den > 0.0 {
                for m in 0..grp.len() {
                    if pdf[m] > 0.0 {
                        e[m] += l * (PI * pdf[m] / den);
                        counted += 1;
                    }
                }
            }
        }
    }
    (e.into_iter().map(|v| v.as_vec3()).collect(), rays, counted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_irradiance_shortens_only_the_gradients_over_their_bound() {
        let mut r = IcRecord::new(Vec3::ZERO, Vec3::Y, 0.1, 10.0);
        r.r_unclamped = 2.0;
        r.e = [4.0, 4.0, 4.0];
        r.grad_t = [[0.6, 0.0, 0.8, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0; 4]];
        r.grad_r = [[5.0, 5.0, 5.0, 0.0]; 3];
        set_irradiance(&mut r, Vec3::new(1.0, 3.0, 0.5));
        assert_eq!(r.e, [1.0, 3.0, 0.5]);
        // channel 0: |g| R = 2 > 1, shortened to |g| = 0.5 in the same direction; channel 1: 2 ≤ 3, kept; 2: zero
        assert!(
            (Vec3::new(r.grad_t[0][0], r.grad_t[0][1], r.grad_t[0][2]) - Vec3::new(0.3, 0.0, 0.4)).length() < 1e-6,
            "{:?}",
            r.grad_t[0]
        );
        assert_eq!(r.grad_t[1], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(r.grad_t[2], [0.0; 4]);
        assert_eq!(r.grad_r, [[5.0, 5.0, 5.0, 0.0]; 3], "the rotational gradient is the record's own");
    }
}
