//! obvhs: a PLOC-built compressed wide BVH (CWBVH, Ylitie et al. 2017), pure Rust, always built. The same
//! node array is what the GPU traversal uploads, so this caster is the GPU's CPU twin.
use super::{intersect_triangle, Hit, Ray, RayCaster};
use crate::scene::Scene;
use glam::{Vec3, Vec3A};
use obvhs::{cwbvh::{builder::build_cwbvh_from_tris, CwBvh}, ray::RayHit, triangle::Triangle, BvhBuildParams};
use std::time::Duration;

pub struct ObvhsCaster {
    pub bvh: CwBvh,
    /// triangles in BVH leaf order (`bvh.primitive_indices` maps back to scene ids)
    tris: Vec<[Vec3; 3]>,
}

impl ObvhsCaster {
    pub fn new(scene: &Scene) -> Self {
        let tris: Vec<Triangle> = (0..scene.triangles.len() as u32)
            .map(|i| {
                let v = scene.tri_vertices(i);
                Triangle { v0: Vec3A::from(v[0]), v1: Vec3A::from(v[1]), v2: Vec3A::from(v[2]) }
            })
            .collect();
        let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let ordered = bvh.primitive_indices.iter().map(|&i| scene.tri_vertices(i)).collect();
        ObvhsCaster { bvh, tris: ordered }
    }

    #[inline]
    fn to_obvhs(ray: &Ray) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(ray.origin), Vec3A::from(ray.dir), ray.tmin, ray.tmax)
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
            let rr = Ray { tmax: or.tmax, ..r };
            intersect_triangle(&rr, &self.tris[id]).map_or(f32::INFINITY, |h| h.0)
        });
        found.then(|| Hit { t: hit.t, prim: self.bvh.primitive_indices[hit.primitive_id as usize] })
    }
    fn occluded(&self, ray: &Ray) -> bool {
        let r = *ray;
        !self.bvh.ray_traverse_miss(Self::to_obvhs(ray), |_, id| intersect_triangle(&r, &self.tris[id]).map_or(f32::INFINITY, |h| h.0))
    }
}
