//! Ray casting: one trait, several backends (Embree 4, obvhs CWBVH, brute force for tests), cross-checked by
//! `tests/accel_oracle.rs`. Backends return only (t, primitive); everything else about a hit (barycentrics,
//! normals, uv) is computed by [`crate::scene::Scene`]-side code, identical whichever backend found it.
use crate::scene::Scene;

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
pub mod caster;
pub mod obvhs;

pub use crate::ray::{intersect_triangle, Hit, Ray};
pub use caster::{AccelError, RayCaster, PACKET};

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
