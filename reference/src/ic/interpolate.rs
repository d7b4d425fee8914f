//! Stage `ic/interpolate` (§3.7): Tabellion–Lamorlette weights over the records found by the stackless octree
//! walk: w = 1 − κ·max(‖p−pᵢ‖/Rᵢ, √(1−n·nᵢ)/√(1−cos 10°)); records facing away (n·nᵢ ≤ 0) or in front of p
//! are skipped. The "in front" test is scale-free: reject when (p−pᵢ)·(n+nᵢ)/2 < −0.05·Rᵢ (Mitsuba's absolute
//! −0.05 becomes relative to the record's radius). With gradients: Eᵢ' = Eᵢ + (nᵢ×n)·∇ᵣEᵢ, ≥ 0, plus
//! (p−pᵢ)·s·∇ₜEᵢ with `translational_extrapolation` (on by default; s = `translational_scale`, fitted to the
//! records at the end of a build: see `IcParams`).
//! E = Σ w Eᵢ' / Σ w; Σw below `min_weight` is a miss.
use super::octree::{Octree, RefKey};
use super::record::{IcParams, IcRecord};
use glam::Vec3;

/// √(1 − cos 10°)
pub const SQRT_1_MINUS_COS10: f32 = 0.123_257_86;

#[derive(Clone, Copy, Debug, Default)]
pub struct Lookup {
    pub e: Vec3,
    pub wsum: f32,
    /// records tested (walk cost) and records with w > 0
    pub visited: u32,
    pub used: u32,
    pub nodes: u32,
}

impl Lookup {
    pub fn hit(&self, params: &IcParams) -> bool {
        self.wsum >= params.min_weight
    }
}

#[inline]
pub fn weight(r: &IcRecord, p: Vec3, n: Vec3, kappa: f32) -> f32 {
    weight_at(r.p(), r.n(), r.radius, p, n, kappa)
}

/// [`weight`] of a record at `pi` with normal `ni` and radius `radius` (what an octree key holds).
#[inline(always)]
pub fn weight_at(pi: Vec3, ni: Vec3, radius: f32, p: Vec3, n: Vec3, kappa: f32) -> f32 {
    let dn = n.dot(ni);
    if dn <= 0.0 {
        return 0.0;
    }
    // early outs without a square root or a division, for the records whose w would be ≤ 0 anyway (most of the
    // ~90 a lookup visits): κ·√(1−n·nᵢ)/√(1−cos 10°) ≥ 1 or κ‖p−pᵢ‖/Rᵢ ≥ 1, with a margin far above float
    // rounding, so that what is kept is computed as before, bit for bit
    let k2 = kappa * kappa;
    if (1.0 - dn) * k2 > (SQRT_1_MINUS_COS10 * SQRT_1_MINUS_COS10) * 1.0001 {
        return 0.0;
    }
    let dp = p - pi;
    if dp.length_squared() * k2 > radius * radius * 1.0001 {
        return 0.0;
    }
    if dp.dot(n + ni) * 0.5 < -0.05 * radius {
        return 0.0;
    }
    let ep = dp.length() / radius;
    let en = (1.0 - dn.min(1.0)).max(0.0).sqrt() / SQRT_1_MINUS_COS10;
    let w = 1.0 - kappa * ep.max(en);
    w.max(0.0)
}

#[inline]
pub fn extrapolate(r: &IcRecord, p: Vec3, n: Vec3, params: &IcParams) -> Vec3 {
    let e = r.irradiance();
    if !params.gradients {
        return e;
    }
    // (p − pᵢ)·s, then the dot: the WGSL twin's order
    let dp = if params.extrapolates_translation() { (p - r.p()) * params.translational_scale } else { Vec3::ZERO };
    let rot = r.n().cross(n);
    let g = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    Vec3::new(
        e.x + rot.dot(g(r.grad_r[0])) + dp.dot(g(r.grad_t[0])),
        e.y + rot.dot(g(r.grad_r[1])) + dp.dot(g(r.grad_t[1])),
        e.z + rot.dot(g(r.grad_r[2])) + dp.dot(g(r.grad_t[2])),
    )
    .max(Vec3::ZERO)
}

pub fn interpolate(octree: &Octree, records: &[IcRecord], p: Vec3, n: Vec3, params: &IcParams) -> Lookup {
    interpolate_impl::<false>(octree, records, p, n, params).0
}

/// The same, with the translational gradient of the interpolated E: the weighted mean of the used records'
/// gradients (the weights' own derivatives left out, as Křivánek's gradient-based extrapolation does); what
/// `ic/primary` extrapolates over a pixel's footprint; scaled by `translational_scale` as the lookups' own
/// extrapolation is. Zero unless `translational_extrapolation`.
pub fn interpolate_with_gradient(
    octree: &Octree,
    records: &[IcRecord],
    p: Vec3,
    n: Vec3,
    params: &IcParams,
) -> (Lookup, [Vec3; 3]) {
    interpolate_impl::<true>(octree, records, p, n, params)
}

#[inline(always)]
fn interpolate_impl<const GRAD: bool>(
    octree: &Octree,
    records: &[IcRecord],
    p: Vec3,
    n: Vec3,
    params: &IcParams,
) -> (Lookup, [Vec3; 3]) {
    let mut acc = Vec3::ZERO;
    let mut grad = [Vec3::ZERO; 3];
    let mut out = Lookup::default();
    let ws = octree.walk_keys(p, |k| {
        let w = weight_at(k.pos, k.normal, k.radius, p, n, params.kappa);
        if w > 0.0 {
            let r = &records[k.id as usize];
            debug_assert!(
                RefKey::of(r, k.id) == *k,
                "the octree's key of record {} is stale: rebuild the octree after changing records",
                k.id
            );
            acc += extrapolate(r, p, n, params) * w;
            if GRAD && params.extrapolates_translation() {
                for (g, t) in grad.iter_mut().zip(&r.grad_t) {
                    *g += Vec3::new(t[0], t[1], t[2]) * w;
                }
            }
            out.wsum += w;
            out.used += 1;
        }
    });
    out.visited = ws.records;
    out.nodes = ws.nodes;
    if out.wsum > 0.0 {
        out.e = acc / out.wsum;
        for g in grad.iter_mut() {
            *g = *g / out.wsum * params.translational_scale;
        }
    }
    (out, grad)
}
