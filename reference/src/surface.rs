//! What a hit means: position, geometric and shading normals, uv, material — computed from (ray, t, prim)
//! alone, so every ray caster (and the GPU) yields the same shading inputs.
use crate::accel::{Hit, Ray};
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// Everything shading needs about one triangle, packed in 112 bytes (two cache lines), so a hit costs one
/// scattered fetch instead of six (index, three positions, normals, uvs); also the layout the GPU will upload.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TriShading {
    pub p0: [f32; 3],
    pub material: u32,
    pub e1: [f32; 3],
    pub _pad0: u32,
    pub e2: [f32; 3],
    pub _pad1: u32,
    pub n: [[f32; 3]; 3],
    pub uv: [[f32; 2]; 3],
    pub _pad2: [u32; 1],
}
const _: () = assert!(std::mem::size_of::<TriShading>() == 112);

impl TriShading {
    pub fn build(scene: &Scene) -> Vec<TriShading> {
        (0..scene.triangles.len())
            .map(|i| {
                let t = scene.triangles[i];
                let [v0, v1, v2] = scene.tri_vertices(i as u32);
                TriShading {
                    p0: v0.to_array(),
                    material: scene.tri_material[i],
                    e1: (v1 - v0).to_array(),
                    e2: (v2 - v0).to_array(),
                    n: t.map(|k| scene.normals[k as usize].to_array()),
                    uv: t.map(|k| scene.uvs[k as usize].to_array()),
                    ..Default::default()
                }
            })
            .collect()
    }
}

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
        let ts = &self.shading[hit.prim as usize];
        let v0 = Vec3::from(ts.p0);
        let p = ray.origin + ray.dir * hit.t;
        let e1 = Vec3::from(ts.e1);
        let e2 = Vec3::from(ts.e2);
        let c = e1.cross(e2);
        let area2 = c.length();
        let ng = c / area2;
        // barycentrics of p by projection (always defined, unlike re-intersecting); the denominator is |e1 × e2|²
        // (Lagrange's identity) rather than d00·d11 − d01², which cancels to 0 on slivers
        let d = p - v0;
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d20, d21) = (d.dot(e1), d.dot(e2));
        let den = area2 * area2;
        let fix = |x: f32| if x.is_finite() { x } else { 0.0 };
        let b1 = fix((d11 * d20 - d01 * d21) / den).max(0.0).min(1.0);
        let b2 = fix((d00 * d21 - d01 * d20) / den).max(0.0).min(1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let n = |i: usize| Vec3::from(ts.n[i]);
        let ns = (n(0) * b0 + n(1) * b1 + n(2) * b2).normalize_or(ng);
        let uv = |i: usize| Vec2::from(ts.uv[i]);
        SurfaceHit {
            p,
            ng,
            ns,
            uv: uv(0) * b0 + uv(1) * b1 + uv(2) * b2,
            material: ts.material,
            prim: hit.prim,
            front: ng.dot(ray.dir) < 0.0,
            area: 0.5 * area2,
        }
    }
}
