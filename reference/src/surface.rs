//! What a hit means: position, geometric and shading normals, uv, material — computed from (ray, t, prim)
//! alone, so every ray caster (and the GPU) yields the same shading inputs.
use crate::accel::{Hit, Ray};
use crate::scene::Scene;
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub p: Vec3,
    /// geometric normal of the CCW triangle (unflipped)
    pub ng: Vec3,
    /// interpolated shading normal (unflipped)
    pub ns: Vec3,
    pub uv: Vec2,
    pub material: u32,
    pub prim: u32,
    /// the ray arrived on the front side (the side `ng` points to)
    pub front: bool,
    pub area: f32,
}

impl Scene {
    #[inline]
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let tri = self.triangles[hit.prim as usize];
        let [v0, v1, v2] = self.tri_vertices(hit.prim);
        let p = ray.origin + ray.dir * hit.t;
        let e1 = v1 - v0;
        let e2 = v2 - v0;
        let c = e1.cross(e2);
        let area2 = c.length();
        let ng = c / area2;
        // barycentrics of p by projection (always defined, unlike re-intersecting)
        let d = p - v0;
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d20, d21) = (d.dot(e1), d.dot(e2));
        let den = d00 * d11 - d01 * d01;
        let b1 = ((d11 * d20 - d01 * d21) / den).clamp(0.0, 1.0);
        let b2 = ((d00 * d21 - d01 * d20) / den).clamp(0.0, 1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let n = |i: usize| self.normals[tri[i] as usize];
        let ns = (n(0) * b0 + n(1) * b1 + n(2) * b2).normalize_or(ng);
        let uv = |i: usize| self.uvs[tri[i] as usize];
        SurfaceHit {
            p,
            ng,
            ns,
            uv: uv(0) * b0 + uv(1) * b1 + uv(2) * b2,
            material: self.tri_material[hit.prim as usize],
            prim: hit.prim,
            front: ng.dot(ray.dir) < 0.0,
            area: 0.5 * area2,
        }
    }
}
