//! obvhs: a PLOC-built compressed wide BVH (CWBVH, Ylitie et al. 2017), pure Rust, always built. The same
//! node array is what the GPU traversal uploads, so this caster is the GPU's CPU twin.
use super::caster::RayCaster;
use crate::ray::{intersect_triangle, Hit, Ray};
use crate::scene::Scene;
use glam::{Vec3, Vec3A};
use obvhs::{
    cwbvh::{builder::build_cwbvh_from_tris, CwBvh},
    ray::RayHit,
    triangle::Triangle,
    BvhBuildParams,
};
use std::time::Duration;

pub struct ObvhsCaster {
    pub bvh: CwBvh,
    /// triangles in BVH leaf order (`bvh.primitive_indices` maps back to scene ids)
    tris: Vec<[Vec3; 3]>,
}

/// The scene's triangles as obvhs builds them (the CPU CWBVH here, the GPU's BVH2 in irrcache-gpu).
pub fn triangles(scene: &Scene) -> Vec<Triangle> {
    (0..scene.triangles.len() as u32)
        .map(|i| {
            let v = scene.tri_vertices(i);
            Triangle { v0: Vec3A::from(v[0]), v1: Vec3A::from(v[1]), v2: Vec3A::from(v[2]) }
        })
        .collect()
}

impl ObvhsCaster {
    pub fn new(scene: &Scene) -> Self {
        let tris = triangles(scene);
        let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let ordered = bvh.primitive_indices.iter().map(|&i| scene.tri_vertices(i)).collect();
        ObvhsCaster { bvh, tris: ordered }
    }

    /// Traversal starts `SHIFT` behind the real origin: obvhs 0.4's CWBVH node test clamps t_entry to 1e-4
    /// (`node::EPSILON`), which culls every node closer than that to the origin and misses hits at t < 1e-4
    /// (rays leaving one wall into a corner). Triangles are still intersected with the real ray.
    const SHIFT: f32 = 2e-4;

    #[inline]
    fn to_obvhs(ray: &Ray) -> obvhs::ray::Ray {
        let d = ray.dir + Vec3::ZERO;
        let o = ray.origin - d * Self::SHIFT;
        // `+ 0.0` turns −0.0 components into +0.0: obvhs 0.4 picks the traversal octant from the comparison
        // d < 0 but the slab inverse from the sign bit, and with −0.0 the two disagree and the ray misses
        // (found by tests/accel_oracle.rs on axis-aligned rays).
        obvhs::ray::Ray::new(Vec3A::from(o), Vec3A::from(d), ray.tmin + Self::SHIFT, ray.tmax + Self::SHIFT)
    }
}

impl RayCaster for ObvhsCaster {
    fn name(&self) -> &'static str {
        "obvhs"
    }
    fn closest(&self, ray: &Ray) -> Option<Hit> {
        let mut hit = RayHit::none();
        let r = *ray;
        // our own Möller–Trumbore (same as the brute-force oracle), so the backends differ only in traversal
        let found = self.bvh.ray_traverse(Self::to_obvhs(ray), &mut hit, |or, id| {
            let rr = Ray { tmax: or.tmax - Self::SHIFT, ..r };
            intersect_triangle(&rr, &self.tris[id]).map_or(f32::INFINITY, |h| h.0 + Self::SHIFT)
        });
        // report the unshifted triangle distance (recomputed, so no rounding from the shift leaks out)
        found.then(|| {
            let id = hit.primitive_id as usize;
            let t = intersect_triangle(&Ray { tmin: f32::NEG_INFINITY, tmax: f32::INFINITY, ..r }, &self.tris[id])
                .map_or(hit.t - Self::SHIFT, |h| h.0);
            Hit { t, prim: self.bvh.primitive_indices[id] }
        })
    }
    fn occluded(&self, ray: &Ray) -> bool {
        let r = *ray;
        !self.bvh.ray_traverse_miss(Self::to_obvhs(ray), |_, id| {
            intersect_triangle(&r, &self.tris[id]).map_or(f32::INFINITY, |h| h.0)
        })
    }
}
