//! A ray, a caster's answer to it (t, primitive) and the ray-triangle test: a leaf, so that `surface` and the
//! scene, which the casters read, can name them.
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

/// Möller–Trumbore, f32, both faces; returns (t, u, v) with t in [tmin, tmax]. The reference test for the
/// brute-force caster and the barycentrics of every hit.
#[inline]
pub fn intersect_triangle(ray: &Ray, v: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - v[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let w = ray.dir.dot(q) * inv;
    if w < 0.0 || u + w > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= ray.tmin && t <= ray.tmax).then_some((t, u, w))
}
