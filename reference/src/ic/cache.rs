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
        IrradianceCache { params, records: vec![], validity_bound: vec![], octree: Octree::build(&[], params.kappa), eval_floor: None }
    }

    /// Evaluate and insert a batch (positions, normals, r_min/r_max set by the caller).
    pub fn insert(&mut self, mut batch: Vec<IcRecord>, ctx: &PtContext) -> InsertStats {
        let t = Instant::now();
        let ev = evaluate(&mut batch, self.records.len() as u32, ctx, &self.params, Content::Indirect, self.eval_floor);
        self.finish_insert(batch, ev, t)
    }

    /// The same, with the records evaluated by `backend` (the CPU's or the GPU's stage).
    pub fn insert_with(&mut self, mut batch: Vec<IcRecord>, backend: &dyn super::backend::IcBackend) -> super::backend::StageResult<InsertStats> {
        let t = Instant::now();
        let ev = backend.evaluate(&mut batch, self.records.len() as u32, &self.params, self.eval_floor)?;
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
        self.octree = Octree::build(&self.records, self.params.kappa);
        st.seconds_octree = t.elapsed().as_secs_f64();
        st
    }

    pub fn lookup(&self, p: Vec3, n: Vec3) -> Lookup {
        interpolate(&self.octree, &self.records, p, n, &self.params)
    }

    /// A lookup with the translational gradient of the interpolated E (for `ic/primary`).
    pub fn lookup_with_gradient(&self, p: Vec3, n: Vec3) -> (Lookup, [Vec3; 3]) {
        interpolate_with_gradient(&self.octree, &self.records, p, n, &self.params)
    }
}
