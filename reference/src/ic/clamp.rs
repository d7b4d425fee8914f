//! Stage `ic/clamp` (§3.6 phases 2–3).
//!
//! **Validity-radius clamping** (the paper's heuristic): for each new record, walk its nearest records in order of
//! distance and keep a neighbour only if the direction to it is at least `clamp_angle_deg` away from the direction
//! to every neighbour kept so far; with `clamp_k` neighbours kept, the radius is clamped to the distance of the
//! farthest of them. In a dense batch this bounds how many records overlap any point — the lookup cost.
//!
//! **Neighbour clamping** (Křivánek et al. 2006) on the unclamped radii, over the whole cache (new and old records,
//! both directions): R_i ← min_j (R_j + ‖p_i − p_j‖). Computed as one Jacobi sweep over the radii before the sweep,
//! which is already the fixed point (by the triangle inequality), so the result does not depend on order or
//! threads. Only j with ‖p_i − p_j‖ < R_i can lower R_i, so a sphere query of radius R_i suffices.
use super::knn::PointSet;
use super::record::{IcParams, IcRecord};
use glam::Vec3;
use rayon::prelude::*;

/// Directional k-nearest neighbours of `i` (indices and distances, nearest first); fewer than k if the cache
/// runs out.
pub fn directional_neighbours(
    records: &[IcRecord],
    knn: &PointSet,
    i: usize,
    k: usize,
    cos_max: f32,
) -> Vec<(u32, f32)> {
    let p = records[i].p();
    let mut kept: Vec<(u32, f32, Vec3)> = Vec::with_capacity(k);
    let mut want = (4 * k).max(16);
    loop {
        kept.clear();
        let cand = knn.nearest(p, want + 1);
        for &(j, d) in &cand {
            if j as usize == i || d <= 1e-7 * (1.0 + p.length()) {
                continue; // itself, or a coincident record: no direction
            }
            let dir = (records[j as usize].p() - p) / d;
            if kept.iter().all(|&(_, _, e)| dir.dot(e) < cos_max) {
                kept.push((j, d, dir));
                if kept.len() == k {
                    break;
                }
            }
        }
        if kept.len() == k || cand.len() < want + 1 {
            break;
        }
        want *= 4;
    }
    kept.into_iter().map(|(j, d, _)| (j, d)).collect()
}

/// Validity-radius clamp of the records in `new`: returns, per record of `new`, the distance to its farthest
/// directional neighbour (∞ when fewer than k exist).
pub fn validity_radius_clamp(
    records: &[IcRecord],
    new: std::ops::Range<usize>,
    knn: &PointSet,
    params: &IcParams,
) -> Vec<f32> {
    let k = params.clamp_k.max(1) as usize;
    let cos_max = params.clamp_angle_deg.to_radians().cos();
    new.into_par_iter()
        .map(|i| {
            let nb = directional_neighbours(records, knn, i, k, cos_max);
            if nb.len() == k {
                nb[k - 1].1
            } else {
                f32::INFINITY
            }
        })
        .collect()
}

/// Neighbour clamping over all records: new unclamped radii.
pub fn neighbour_clamp(records: &[IcRecord], knn: &PointSet) -> Vec<f32> {
    (0..records.len())
        .into_par_iter()
        .map(|i| {
            let ri = records[i].r_unclamped;
            if !ri.is_finite() {
                // an infinite radius (no hits at all) is lowered by any finite neighbour: search all
                return records
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, r)| r.r_unclamped + (r.p() - records[i].p()).length())
                    .fold(ri, f32::min);
            }
            knn.within(records[i].p(), ri)
                .into_iter()
                .filter(|&(j, _)| j as usize != i)
                .map(|(j, d)| records[j as usize].r_unclamped + d)
                .fold(ri, f32::min)
        })
        .collect()
}
