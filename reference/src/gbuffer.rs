//! Stage `gbuffer`: what the eye sees through each pixel centre — hit position, normal (facing the camera),
//! material id, primitive, and the pixel footprint in world units (the side of the pixel's cone at the hit,
//! divided by the cosine of incidence, capped at 5×), which sets the records' radius bounds [R_min, R_max].
use crate::accel::{Ray, RayCaster};
use crate::scene::{Camera, Scene};
use glam::Vec3;
use rayon::prelude::*;

pub const NO_HIT: u32 = u32::MAX;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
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

pub fn gbuffer(scene: &Scene, caster: &dyn RayCaster, cam: &Camera, width: u32, height: u32) -> GBuffer {
    let pixels = (0..width * height)
        .into_par_iter()
        .map(|i| {
            let ray = Ray::new(cam.position, cam.direction((i % width) as f32 + 0.5, (i / width) as f32 + 0.5, width, height));
            match caster.closest(&ray) {
                None => GPixel { prim: NO_HIT, depth: f32::INFINITY, ..Default::default() },
                Some(h) => {
                    let s = scene.surface(&ray, &h);
                    let n = if s.ng.dot(ray.dir) > 0.0 { -s.ng } else { s.ng };
                    GPixel {
                        pos: s.p.to_array(),
                        footprint: footprint(cam, height, h.t, n.dot(ray.dir)),
                        normal: n.to_array(),
                        material: s.material,
                        depth: h.t,
                        prim: h.prim,
                        _pad: [0; 2],
                    }
                }
            }
        })
        .collect();
    GBuffer { width, height, pixels }
}
