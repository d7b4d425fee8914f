//! Stage `gbuffer`: what the eye sees through each pixel centre — hit position, normal (facing the camera),
//! material id, primitive, and the pixel footprint in world units (the side of the pixel's cone at the hit,
//! divided by the cosine of incidence, capped at 5×), which sets the records' radius bounds [R_min, R_max].
use crate::accel::{Ray, RayCaster};
use crate::scene::{Camera, Scene};
use glam::Vec3;
use rayon::prelude::*;

pub const NO_HIT: u32 = u32::MAX;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable, serde::Serialize)]
pub struct GPixel {
    pub pos: [f32; 3],
    /// world units per pixel at the hit
    pub footprint: f32,
    pub normal: [f32; 3],
    pub material: u32,
    pub depth: f32,
    /// scene triangle, or NO_HIT
    pub prim: u32,
    pub _pad: [u32; 2],
}

impl GPixel {
    #[inline]
    pub fn hit(&self) -> bool {
        self.prim != NO_HIT
    }
    #[inline]
    pub fn p(&self) -> Vec3 {
        Vec3::from(self.pos)
    }
    #[inline]
    pub fn n(&self) -> Vec3 {
        Vec3::from(self.normal)
    }
}

#[derive(Clone, Debug)]
pub struct GBuffer {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<GPixel>,
}

/// World-space side of one pixel at distance `t` along a ray making angle `cos` with the surface normal.
#[inline]
pub fn footprint(cam: &Camera, height: u32, t: f32, cos: f32) -> f32 {
    t * 2.0 * (0.5 * cam.yfov).tan() / height as f32 / cos.abs().max(0.2)
}

/// The primary ray through pixel `i`'s centre.
#[inline]
pub fn pixel_ray(cam: &Camera, width: u32, height: u32, i: u32) -> Ray {
    Ray::new(cam.position, cam.direction((i % width) as f32 + 0.5, (i / width) as f32 + 0.5, width, height))
}

/// Stage `gbuffer` with the CPU caster.
pub fn gbuffer(scene: &Scene, caster: &dyn RayCaster, cam: &Camera, width: u32, height: u32) -> GBuffer {
    let hits: Vec<(u32, f32)> = (0..width * height)
        .into_par_iter()
        .map(|i| caster.closest(&pixel_ray(cam, width, height, i)).map_or((NO_HIT, f32::INFINITY), |h| (h.prim, h.t)))
        .collect();
    from_hits(scene, cam, width, height, &hits)
}

/// The G-buffer from each pixel's primary hit (triangle, distance) as some caster found it (Embree, obvhs, the
/// GPU). The distance is taken again as the ray's distance to that triangle's plane (the caster's where that is
/// not finite), so the G-buffer is a function of which triangle each pixel sees: the GPU build and the CPU build
/// start from the same pixels (the build's thresholds turn float-rounding differences into other record sets).
pub fn from_hits(scene: &Scene, cam: &Camera, width: u32, height: u32, hits: &[(u32, f32)]) -> GBuffer {
    let pixels = hits
        .par_iter()
        .enumerate()
        .map(|(i, &(prim, t_caster))| {
            if prim == NO_HIT || prim as usize >= scene.shading.len() {
                return GPixel { prim: NO_HIT, depth: f32::INFINITY, ..Default::default() };
            }
            let ray = pixel_ray(cam, width, height, i as u32);
            let ts = &scene.shading[prim as usize];
            let ng = Vec3::from(ts.e1).cross(Vec3::from(ts.e2));
            let t_plane = (Vec3::from(ts.p0) - ray.origin).dot(ng) / ray.dir.dot(ng);
            let t = if t_plane.is_finite() && t_plane > 0.0 { t_plane } else { t_caster };
            let h = crate::accel::Hit { t, prim };
            let s = scene.surface(&ray, &h);
            let n = if s.ng.dot(ray.dir) > 0.0 { -s.ng } else { s.ng };
            GPixel {
                pos: s.p.to_array(),
                footprint: footprint(cam, height, t, n.dot(ray.dir)),
                normal: n.to_array(),
                material: s.material,
                depth: t,
                prim,
                _pad: [0; 2],
            }
        })
        .collect();
    GBuffer { width, height, pixels }
}
