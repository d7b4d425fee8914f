//! Every ray against every triangle: the bottom of the oracle ladder, for tests on small scenes only.
use super::caster::RayCaster;
use crate::ray::{intersect_triangle, Hit, Ray};
use crate::scene::Scene;
use glam::Vec3;

pub struct BruteForce {
    tris: Vec<[Vec3; 3]>,
}

impl BruteForce {
    pub fn new(scene: &Scene) -> Self {
        BruteForce { tris: (0..scene.triangles.len() as u32).map(|i| scene.tri_vertices(i)).collect() }
    }
}

impl RayCaster for BruteForce {
    fn name(&self) -> &'static str {
        "brute"
    }
    fn closest(&self, ray: &Ray) -> Option<Hit> {
        let mut r = *ray;
        let mut best = None;
        for (i, t) in self.tris.iter().enumerate() {
            if let Some((t, _, _)) = intersect_triangle(&r, t) {
                r.tmax = t;
                best = Some(Hit { t, prim: i as u32 });
            }
        }
        best
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.tris.iter().any(|t| intersect_triangle(ray, t).is_some())
    }
}
