//! What every ray caster answers (the trait the renderers call), and what building one can fail with.
use crate::ray::{Hit, Ray};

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

#[derive(Debug, thiserror::Error)]
pub enum AccelError {
    #[error("Embree: {0}")]
    Embree(String),
    #[error("this build has no Embree (built without the `embree` feature)")]
    NoEmbree,
}
