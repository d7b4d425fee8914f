//! Ray casting: one trait, several backends (Embree 4, obvhs CWBVH, brute force for tests), cross-checked by
//! `tests/accel_oracle.rs`. Backends return only (t, primitive); everything else about a hit (barycentrics,
//! normals, uv) is computed by [`crate::scene::Scene`]-side code, identical whichever backend found it.
use crate::scene::Scene;
use glam::Vec3;

pub mod brute;
#[cfg(feature = "embree")]
pub mod embree;

/// The linked Embree's version (None: a build without the `embree` feature, or no device).
pub fn embree_version() -> Option<String> {
    #[cfg(feature = "embree")]
    return embree::version();
    #[cfg(not(feature = "embree"))]
    None
}
pub mod obvhs;
pub mod ray;

pub use ray::{Hit, Ray};

/// A closest-hit + any-hit query engine over a static triangle scene. Thread-safe.
pub trait RayCaster: Send + Sync {
    fn name(&self) -> &'static str;
    /// closest hit with t in [tmin, tmax]
    fn closest(&self, ray: &Ray) -> Option<Hit>;
    /// whether any hit has t in [tmin, tmax]
    fn occluded(&self, ray: &Ray) -> bool;
    /// [`Self::closest`] for a batch of rays (`out[i]` for `rays[i]`), in packets of [`PACKET`]. Casters with
    /// packet traversal (Embree's `rtcIntersect8`) share the node visits of coherent rays; the rest loop. On this
    /// project's machines packets were no faster than single rays (BENCHMARKS.md), so the renderers cast single rays.
    fn closest_packet(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.closest(r);
        }
    }
    /// [`Self::occluded`] for a batch of rays, in packets of [`PACKET`].
    fn occluded_packet(&self, rays: &[Ray], out: &mut [bool]) {
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded(r);
        }
    }
}

/// The widest packet [`RayCaster::closest_packet`] takes: 8 lanes, one AVX2 register of f32.
pub const PACKET: usize = 8;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CasterKind {
    Embree,
    Obvhs,
    Brute,
}

impl CasterKind {
    /// The default: Embree where it is built in, else obvhs.
    pub fn default_kind() -> CasterKind {
        if cfg!(feature = "embree") {
            CasterKind::Embree
        } else {
            CasterKind::Obvhs
        }
    }
    pub fn parse(s: &str) -> Option<CasterKind> {
        match s {
            "embree" => Some(CasterKind::Embree),
            "obvhs" => Some(CasterKind::Obvhs),
            "brute" => Some(CasterKind::Brute),
            _ => None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AccelError {
    #[error("Embree: {0}")]
    Embree(String),
    #[error("this build has no Embree (built without the `embree` feature)")]
    NoEmbree,
}

pub fn build(scene: &Scene, kind: CasterKind) -> Result<Box<dyn RayCaster>, AccelError> {
    Ok(match kind {
        #[cfg(feature = "embree")]
        CasterKind::Embree => Box::new(embree::EmbreeCaster::new(scene)?),
        #[cfg(not(feature = "embree"))]
        CasterKind::Embree => return Err(AccelError::NoEmbree),
        CasterKind::Obvhs => Box::new(obvhs::ObvhsCaster::new(scene)),
        CasterKind::Brute => Box::new(brute::BruteForce::new(scene)),
    })
}

/// Möller–Trumbore, f32, both faces; returns (t, u, v) with t in [tmin, tmax]. The reference test for the
/// brute-force caster and the barycentrics of every hit.
#[inline]
pub fn intersect_triangle(ray: &Ray, v: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - v[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let w = ray.dir.dot(q) * inv;
    if w < 0.0 || u + w > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= ray.tmin && t <= ray.tmax).then_some((t, u, w))
}
