//! A ray and a caster's answer to it (t, primitive). A leaf of its own, so that `surface`, which the scene the
//! casters read is built on, can name them.
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    /// unit length
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

impl Ray {
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        Ray { origin, dir, tmin: 0.0, tmax: f32::INFINITY }
    }
    #[inline]
    pub fn segment(origin: Vec3, dir: Vec3, tmax: f32) -> Ray {
        Ray { origin, dir, tmin: 0.0, tmax }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
}
