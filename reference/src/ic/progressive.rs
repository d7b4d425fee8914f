//! The progressive IC final render: passes of camera samples alternate with refinements of the cache, and every
//! image so far is read with the cache as it is now, not as it was when its samples were traced.
//!
//! Why: a cache refined after the final render began would otherwise leave the earlier samples with the older,
//! noisier records' error, so an image made of several passes would carry a mixture of every cache it saw; and a
//! render that refines only before its final pass can show no image until it ends.
//!
//! How: a camera sample whose primary hit reuses its pixel's `ic/primary` interpolation adds k ⊙ (E + d·∇E), with
//! k = β · diffuse albedo / π and d its offset from the pixel's hit (`pt::Deferred`): linear in the pixel's
//! (E, ∇E). The render keeps, per pixel, Σk and Σ k_c·d besides its sums (`pt::Accum`), so when a refinement
//! changes a pixel's interpolation to (E′, ∇E′) its sum moves by Σk ⊙ (E′ − E) + Σ_c (Σ k_c·d)·(∇E′_c − ∇E_c) —
//! exactly the samples' values under the new cache ([`recompose`]). What is not linear there keeps the values it
//! was traced with: octree lookups at other vertices (edges, silhouettes, glossy continuations; ~10 % of the
//! cached vertices on Classroom), a clamped extrapolation, and a pixel whose interpolation became a miss. The
//! sums of squares keep the traced values (the variance image is the traced samples').
use super::primary::PrimaryIrradiance;
use crate::pt::Accum;
use glam::DVec3;

/// Bring the sums `acc` (whose deferred parts were traced with the interpolations `baked`) to the interpolations
/// `now`; `baked` becomes `now` where the change was applied. A pixel valid in both moves to `now`; one valid only
/// in `now` had no deferred samples and adopts it; one that `now` lost keeps its baked values.
pub fn recompose(acc: &mut [Accum], baked: &mut [PrimaryIrradiance], now: &[PrimaryIrradiance]) -> Recomposed {
    assert!(acc.len() == baked.len() && baked.len() == now.len(), "one interpolation per pixel");
    let mut moved = 0;
    let mut sq = 0.0;
    for ((a, b), n) in acc.iter_mut().zip(baked.iter_mut()).zip(now) {
        if n.valid == 0 {
            continue;
        }
        if b.valid != 0 {
            let de = DVec3::from_array(n.e.map(f64::from)) - DVec3::from_array(b.e.map(f64::from));
            let mut d = a.k * de;
            for c in 0..3 {
                let g =
                    |p: &PrimaryIrradiance| DVec3::new(p.grad[c][0] as f64, p.grad[c][1] as f64, p.grad[c][2] as f64);
                d[c] += a.kd[c].dot(g(n) - g(b));
            }
            if d != DVec3::ZERO {
                moved += 1;
                let m = d / a.n.max(1) as f64;
                sq += m.length_squared() / 3.0;
            }
            a.sum += d;
        } else if a.k != DVec3::ZERO {
            // deferred samples need the interpolation they were traced with (cannot happen: a reuse needs it)
            continue;
        }
        *b = *n;
    }
    Recomposed { moved, mean_sq_change: sq / acc.len().max(1) as f64 }
}

/// What a recomposition changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Recomposed {
    /// pixels whose sums moved
    pub moved: usize,
    /// the mean over pixels and channels of the squared change of the pixel's mean. After a generation that
    /// doubles the records' rays, the change of an unbiased record is as large as its remaining error (the two
    /// halves' difference, halved, has the merged estimate's variance), so this estimates the image's squared
    /// error due to the records' noise, as the refinement left it
    pub mean_sq_change: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn recompose_moves_the_deferred_part_only() {
        let p = |e: f32, g: f32| PrimaryIrradiance {
            e: [e, 2.0 * e, 0.0],
            grad: [[g, 0.0, 0.0, 0.0], [0.0, g, 0.0, 0.0], [0.0; 4]],
            valid: 1,
            footprint: 0.01,
            ..Default::default()
        };
        // two samples: one reused at offset (0.1, 0, 0) with k = (1, 0.5, 0), one with nothing deferred (value 3)
        let k = Vec3::new(1.0, 0.5, 0.0);
        let d = Vec3::new(0.1, 0.2, 0.0);
        let value = |q: &PrimaryIrradiance| (k * q.extrapolate(d)).as_dvec3() + DVec3::splat(3.0);
        let old = p(1.0, 2.0);
        let mut a = Accum { sum: value(&old), n: 1, k: k.as_dvec3(), ..Default::default() };
        for c in 0..3 {
            a.kd[c] = d.as_dvec3() * k.as_dvec3()[c];
        }
        let mut acc = vec![a, Accum { sum: DVec3::ONE, n: 1, ..Default::default() }];
        let mut baked = vec![old, PrimaryIrradiance::default()];
        let new = p(1.5, -1.0);
        let now = vec![new, p(4.0, 0.0)];
        let r = recompose(&mut acc, &mut baked, &now);
        assert_eq!(r.moved, 1);
        let m = value(&new) - value(&old);
        assert!((r.mean_sq_change - m.length_squared() / 3.0 / 2.0).abs() < 1e-7, "{r:?}");
        assert!((acc[0].sum - value(&new)).abs().max_element() < 1e-6, "{:?} vs {:?}", acc[0].sum, value(&new));
        // the pixel without deferred samples keeps its sum and adopts the new interpolation
        assert_eq!(acc[1].sum, DVec3::ONE);
        assert_eq!(baked, now);
        // an interpolation that became a miss leaves the sum and the baked values alone
        let before = (acc.clone(), baked.clone());
        recompose(&mut acc, &mut baked, &[PrimaryIrradiance::default(), PrimaryIrradiance::default()]);
        assert_eq!((acc, baked), before);
    }
}
