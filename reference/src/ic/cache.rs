//! The paper's `Insert` procedure (§3.6) on a whole batch: evaluate irradiance; insert the records as points in the
//! auxiliary k-NN structure; validity-radius clamping of the new records; neighbour clamping over the cache; the
//! final radius clamped to [R_min, R_max]; rebuild the main octree. Timed by phase for the IC statistics.
use super::clamp::{neighbour_clamp, validity_radius_clamp};
use super::evaluate::{evaluate, Content, EvalStats};
use super::interpolate::{interpolate, interpolate_with_gradient, Lookup};
use super::knn::PointSet;
use super::octree::Octree;
use super::record::{IcParams, IcRecord};
use crate::pt::PtContext;
use glam::Vec3;
use std::time::Instant;

/// The CPU's stage `ic/interpolate` of a screen-space pass (`IcBackend::interpolate_image`).
pub fn interpolate_image(cache: &IrradianceCache, g: &crate::gbuffer::GBuffer, visible: &[bool]) -> Vec<(f32, bool)> {
    use rayon::prelude::*;
    g.pixels
        .par_iter()
        .zip(visible)
        .map(|(px, &v)| {
            if !v {
                return (0.0, false);
            }
            let l = cache.lookup(px.p(), px.n());
            (crate::sampling::luminance(l.e), l.hit(&cache.params))
        })
        .collect()
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct InsertStats {
    pub records: usize,
    pub evaluate: EvalStats,
    pub seconds_evaluate: f64,
    pub seconds_knn: f64,
    pub seconds_validity_clamp: f64,
    pub seconds_neighbour_clamp: f64,
    /// the translational gradient's fit (`GradientFit`)
    pub seconds_gradient_fit: f64,
    pub seconds_octree: f64,
    /// new records whose radius the validity clamp lowered
    pub validity_clamped: usize,
}

#[derive(Clone, Debug, Default)]
pub struct IrradianceCache {
    pub params: IcParams,
    pub records: Vec<IcRecord>,
    /// per record: the validity-clamp bound from its own insertion (∞ when unclamped)
    pub validity_bound: Vec<f32>,
    pub octree: Octree,
    /// the error floor of the record evaluations, set by the first evaluated batch (`EvalStats::floor`)
    pub eval_floor: Option<f64>,
    /// the sums of the translational gradient's fit over the batches inserted so far
    pub gradient_fit: GradientFit,
    /// Ē of `IcParams::brightness`: the mean luminance of E over the first inserted batch (set by it, kept for the
    /// build, as `eval_floor` is)
    pub brightness_ref: Option<f64>,
}

/// The fit of `IcParams::translational_scale` (a phase of insertion, on the CPU as the rest of insertion): over
/// the pairs (i, j), i a record of a new batch and j any other record where i's weight w is positive, accumulate
/// w·π·Δ and w·π², where π = lum((p_j − p_i)·∇ₜE_i) is what the translational extrapolation predicts and
/// Δ = lum(E_j) − lum(E_i + (n_i × n_j)·∇ᵣE_i) what the records show. The slope
/// Σwπ Δ / Σwπ² is the s that best predicts E_j from record i; the gradient's own noise lowers it (attenuation),
/// which is the shrinkage that noise calls for. Record noise in E_j only adds variance: thousands of pairs average
/// it out. Summed per batch in record order, so the result does not depend on threads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GradientFit {
    pub pairs: u64,
    pub sxy: f64,
    pub sxx: f64,
}

impl GradientFit {
    /// The fitted scale, clamped to [0, 1]; None before any pair with a non-zero prediction (or if the sums are
    /// not finite: `clamp` passes NaN through).
    pub fn scale(&self) -> Option<f32> {
        (self.sxx > 0.0 && self.sxx.is_finite() && self.sxy.is_finite())
            .then(|| (self.sxy / self.sxx).clamp(0.0, 1.0) as f32)
    }

    /// The pairs of records `new` (indices into `records`) with every record in their supports.
    pub fn add_batch(&mut self, records: &[IcRecord], new: std::ops::Range<usize>, knn: &PointSet, params: &IcParams) {
        use crate::sampling::luminance;
        use rayon::prelude::*;
        let rot_only = IcParams { translational_extrapolation: false, ..*params };
        let sums: Vec<(u64, f64, f64)> = new
            .into_par_iter()
            .map(|i| {
                let ri = &records[i];
                let mut acc = (0u64, 0.0f64, 0.0f64);
                for (j, _) in knn.within(ri.p(), ri.support(params.kappa)) {
                    let rj = &records[j as usize];
                    if j as usize == i {
                        continue;
                    }
                    let w = super::interpolate::weight(ri, rj.p(), rj.n(), params.kappa);
                    if w <= 0.0 {
                        continue;
                    }
                    let d = rj.p() - ri.p();
                    let g = |c: usize| Vec3::new(ri.grad_t[c][0], ri.grad_t[c][1], ri.grad_t[c][2]).dot(d);
                    let pred = luminance(Vec3::new(g(0), g(1), g(2))) as f64;
                    let base = luminance(super::interpolate::extrapolate(ri, rj.p(), rj.n(), &rot_only)) as f64;
                    let diff = luminance(rj.irradiance()) as f64 - base;
                    // one non-finite pair (a NaN record that slipped through) would poison the whole fit
                    if !(pred.is_finite() && diff.is_finite()) {
                        continue;
                    }
                    acc.0 += 1;
                    acc.1 += w as f64 * pred * diff;
                    acc.2 += w as f64 * pred * pred;
                }
                acc
            })
            .collect();
        for (n, xy, xx) in sums {
            self.pairs += n;
            self.sxy += xy;
            self.sxx += xx;
        }
    }
}

/// `IcParams::brightness` b's factor on a record's radius: min(1, (lum E / Ē)^−b), at least 1/4; 1 where b or Ē is
/// 0. Only records brighter than Ē shrink: letting the dark ones grow as well (up to 4×) cost Sponza 3 % in ꟻLIP
/// (IC + OIDN, 16 spp; its sunlit scene spans a wide range of E), for under 0.15 dB on Sibenik.
pub fn brightness_radius_factor(e: Vec3, e_ref: f64, b: f32) -> f32 {
    if b <= 0.0 || !(e_ref > 0.0) {
        return 1.0;
    }
    let rel = (crate::sampling::luminance(e) as f64 / e_ref) as f32;
    if rel > 1.0 {
        rel.powf(-b).max(0.25)
    } else {
        1.0
    }
}

/// Scale the unclamped radius of records just evaluated by `brightness_radius_factor` (at most 1, so the gradient
/// limit R ≤ E/|∇ₜE| of `evaluate::finish`, which the cache file checks, still holds).
pub fn apply_brightness(records: &mut [IcRecord], e_ref: f64, params: &IcParams) {
    for r in records {
        r.r_unclamped *= brightness_radius_factor(r.irradiance(), e_ref, params.brightness);
    }
}

/// Cap the translational gradient so that extrapolating over the record's final radius changes E by at most E
/// (Radiance caps it so when the radius is raised to its minimum; Mitsuba scales by h_min/R_min). Without the cap,
/// records near corners — tiny hit distances, huge 1/r gradient terms — extrapolate to bright blotches
/// (found by tests/stability.rs: indirect-only, thin slats).
pub fn cap_gradient(r: &mut IcRecord) {
    for c in 0..3 {
        let g = r.grad_t[c];
        let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if len * r.radius > r.e[c] && len > 0.0 {
            let k = r.e[c] / (len * r.radius);
            r.grad_t[c] = [g[0] * k, g[1] * k, g[2] * k, 0.0];
        }
    }
}

impl IrradianceCache {
    pub fn new(params: IcParams) -> IrradianceCache {
        IrradianceCache {
            params,
            records: vec![],
            validity_bound: vec![],
            octree: Octree::build(&[], params.kappa),
            eval_floor: None,
            gradient_fit: GradientFit::default(),
            brightness_ref: None,
        }
    }

    /// Evaluate and insert a batch (positions, normals, r_min/r_max set by the caller).
    pub fn insert(&mut self, mut batch: Vec<IcRecord>, ctx: &PtContext) -> InsertStats {
        let t = Instant::now();
        let ev = evaluate(&mut batch, self.records.len() as u32, ctx, &self.params, Content::Indirect, self.eval_floor);
        self.finish_insert(batch, ev, t)
    }

    /// The same, with the records evaluated by `eval` (the batch, its first id, the cache's params and error floor):
    /// a backend's stage `ic/evaluate` (`IcBackend::evaluate`, the CPU's or the GPU's), whose error it passes on.
    pub fn insert_with<E>(
        &mut self,
        mut batch: Vec<IcRecord>,
        eval: impl FnOnce(&mut [IcRecord], u32, &IcParams, Option<f64>) -> Result<EvalStats, E>,
    ) -> Result<InsertStats, E> {
        let t = Instant::now();
        let ev = eval(&mut batch, self.records.len() as u32, &self.params, self.eval_floor)?;
        Ok(self.finish_insert(batch, ev, t))
    }

    fn finish_insert(&mut self, batch: Vec<IcRecord>, evaluate: EvalStats, t: Instant) -> InsertStats {
        let seconds_evaluate = t.elapsed().as_secs_f64();
        if !batch.is_empty() {
            self.eval_floor.get_or_insert(evaluate.floor);
        }
        let mut st = self.insert_evaluated(batch);
        st.evaluate = evaluate;
        st.seconds_evaluate = seconds_evaluate;
        st
    }

    /// Phases 1–4 for records that already carry irradiance and unclamped radii.
    pub fn insert_evaluated(&mut self, batch: Vec<IcRecord>) -> InsertStats {
        let mut st = InsertStats { records: batch.len(), ..Default::default() };
        let first = self.records.len();
        self.records.extend(batch);
        if self.params.brightness > 0.0 && first < self.records.len() {
            let b = &self.records[first..];
            let e_ref = *self.brightness_ref.get_or_insert_with(|| {
                b.iter().map(|r| crate::sampling::luminance(r.irradiance()) as f64).sum::<f64>() / b.len() as f64
            });
            apply_brightness(&mut self.records[first..], e_ref, &self.params);
        }
        let t = Instant::now();
        let knn = PointSet::new(self.records.iter().map(|r| r.p()).collect());
        st.seconds_knn = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bounds = if self.params.validity_clamping {
            validity_radius_clamp(&self.records, first..self.records.len(), &knn, &self.params)
        } else {
            vec![f32::INFINITY; self.records.len() - first]
        };
        st.validity_clamped = bounds.iter().zip(&self.records[first..]).filter(|(b, r)| **b < r.r_unclamped).count();
        self.validity_bound.extend(bounds);
        st.seconds_validity_clamp = t.elapsed().as_secs_f64();
        let t = Instant::now();
        if self.params.neighbour_clamping {
            let nc = neighbour_clamp(&self.records, &knn);
            for (r, v) in self.records.iter_mut().zip(nc) {
                r.r_unclamped = v;
            }
        }
        for (r, &b) in self.records.iter_mut().zip(&self.validity_bound) {
            r.radius = r.r_unclamped.min(b).max(r.r_min).min(r.r_max); // not clamp(): never panic on odd bounds
            cap_gradient(r);
        }
        st.seconds_neighbour_clamp = t.elapsed().as_secs_f64();
        let t = Instant::now();
        if self.params.fits_translation() {
            // (after the radii are final: the pairs are those of the lookups' supports)
            self.gradient_fit.add_batch(&self.records, first..self.records.len(), &knn, &self.params);
        }
        st.seconds_gradient_fit = t.elapsed().as_secs_f64();
        let t = Instant::now();
        self.octree = Octree::build(&self.records, self.params.kappa);
        st.seconds_octree = t.elapsed().as_secs_f64();
        st
    }

    /// Set `translational_scale` from the fit so far (with `translational_fit` and some pairs; else unchanged).
    /// The build calls it once, after its last pass: a scale that changed between passes would change the
    /// interpolation of every pixel, not only of those in the supports of new records, which the passes
    /// re-interpolate (`build::pixels_in_supports`). So the passes interpolate at the initial scale.
    pub fn apply_gradient_fit(&mut self) {
        if self.params.fits_translation() {
            if let Some(s) = self.gradient_fit.scale() {
                self.params.translational_scale = s;
            }
        }
    }

    pub fn lookup(&self, p: Vec3, n: Vec3) -> Lookup {
        interpolate(&self.octree, &self.records, p, n, &self.params)
    }

    /// A lookup with the translational gradient of the interpolated E (for `ic/primary`).
    pub fn lookup_with_gradient(&self, p: Vec3, n: Vec3) -> (Lookup, [Vec3; 3]) {
        interpolate_with_gradient(&self.octree, &self.records, p, n, &self.params)
    }
}

#[cfg(test)]
mod brightness_tests {
    use super::*;

    fn rec(p: Vec3, e: f32, hmd_r: f32) -> IcRecord {
        let mut r = IcRecord::new(p, Vec3::Z, 1e-3, 10.0);
        r.e = [e; 3];
        r.r_unclamped = hmd_r;
        r.radius = hmd_r;
        r.samples = 64;
        r
    }

    #[test]
    fn the_radius_factor_shrinks_bright_records_within_its_bound() {
        let e = |x: f32| Vec3::splat(x);
        assert_eq!(brightness_radius_factor(e(4.0), 1.0, 0.0), 1.0, "b = 0: the paper's radius");
        assert_eq!(brightness_radius_factor(e(4.0), 0.0, 0.5), 1.0, "no reference yet");
        assert!((brightness_radius_factor(e(4.0), 1.0, 0.5) - 0.5).abs() < 1e-6, "4 × as bright: half the radius");
        assert!((brightness_radius_factor(e(16.0), 1.0, 1.0) - 0.25).abs() < 1e-6);
        assert_eq!(brightness_radius_factor(e(1e6), 1.0, 0.5), 0.25, "at least a quarter");
        for dark in [1.0, 0.25, 0.0] {
            assert_eq!(brightness_radius_factor(e(dark), 1.0, 0.5), 1.0, "E = {dark} Ē: unchanged");
        }
    }

    #[test]
    fn insertion_sets_the_reference_from_the_first_batch_and_keeps_it() {
        let p = IcParams { brightness: 0.5, validity_clamping: false, gradients: false, ..Default::default() };
        let mut c = IrradianceCache::new(p);
        // the first batch: E = 1 and 3, mean luminance 2
        c.insert_evaluated(vec![rec(Vec3::ZERO, 1.0, 1.0), rec(Vec3::X * 5.0, 3.0, 1.0)]);
        assert!((c.brightness_ref.unwrap() - 2.0).abs() < 1e-6);
        assert!(c.records[0].r_unclamped == 1.0 && (c.records[1].r_unclamped - (2.0f32 / 3.0).sqrt()).abs() < 1e-5);
        // a later, brighter batch is measured against the same Ē
        c.insert_evaluated(vec![rec(Vec3::Y * 5.0, 8.0, 1.0)]);
        assert!((c.brightness_ref.unwrap() - 2.0).abs() < 1e-6);
        assert!((c.records[2].r_unclamped - 0.5).abs() < 1e-5 && (c.records[2].radius - 0.5).abs() < 1e-5);
        // b = 0: radii untouched, no reference
        let mut c0 = IrradianceCache::new(IcParams { brightness: 0.0, ..p });
        c0.insert_evaluated(vec![rec(Vec3::ZERO, 1.0, 1.0), rec(Vec3::X * 5.0, 3.0, 1.0)]);
        assert!(c0.brightness_ref.is_none() && c0.records.iter().all(|r| r.r_unclamped == 1.0));
    }
}
