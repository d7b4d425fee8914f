//! Sampling routines and the orthonormal frame, f32 and branch-light so `shaders/lib/sampling.wgsl` mirrors
//! them one to one.
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Orthonormal basis around a unit normal (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub t: Vec3,
    pub b: Vec3,
    pub n: Vec3,
}

impl Frame {
    #[inline]
    pub fn new(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        Frame {
            t: Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
            b: Vec3::new(b, sign + n.y * n.y * a, -n.y),
            n,
        }
    }
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.t), v.dot(self.b), v.dot(self.n))
    }
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.t * v.x + self.b * v.y + self.n * v.z
    }
}

/// Concentric map of the unit square to the unit disk (Shirley & Chiu).
#[inline]
pub fn concentric_disk(u: [f32; 2]) -> Vec2 {
    let a = 2.0 * u[0] - 1.0;
    let b = 2.0 * u[1] - 1.0;
    if a == 0.0 && b == 0.0 {
        return Vec2::ZERO;
    }
    let (r, phi) = if a * a > b * b { (a, (PI / 4.0) * (b / a)) } else { (b, PI / 2.0 - (PI / 4.0) * (a / b)) };
    Vec2::new(r * phi.cos(), r * phi.sin())
}

/// Cosine-weighted hemisphere direction around +Z; pdf = cosθ/π.
#[inline]
pub fn cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let d = concentric_disk(u);
    Vec3::new(d.x, d.y, (1.0 - d.length_squared()).max(0.0).sqrt())
}

#[inline]
pub fn uniform_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform barycentrics on a triangle (the square-root parameterisation): weights of v1 and v2.
#[inline]
pub fn uniform_triangle(u: [f32; 2]) -> (f32, f32) {
    let su = u[0].sqrt();
    (su * (1.0 - u[1]), su * u[1])
}

#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 {
        0.0
    } else {
        a2 / (a2 + b2)
    }
}

#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Ray origin offset off a surface along its geometric normal, scale-aware (Wächter & Binder, Ray Tracing
/// Gems ch. 6): integer ULP steps far from the origin, a fixed epsilon near it. No tmin is needed.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let of = [(INT_SCALE * n.x) as i32, (INT_SCALE * n.y) as i32, (INT_SCALE * n.z) as i32];
    let step =
        |pc: f32, o: i32| -> f32 { f32::from_bits((pc.to_bits() as i32 + if pc < 0.0 { -o } else { o }) as u32) };
    let pi = Vec3::new(step(p.x, of[0]), step(p.y, of[1]), step(p.z, of[2]));
    Vec3::new(
        if p.x.abs() < ORIGIN { p.x + FLOAT_SCALE * n.x } else { pi.x },
        if p.y.abs() < ORIGIN { p.y + FLOAT_SCALE * n.y } else { pi.y },
        if p.z.abs() < ORIGIN { p.z + FLOAT_SCALE * n.z } else { pi.z },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for i in 0..1000 {
            let n = uniform_sphere([(i as f32 + 0.5) / 1000.0, (i as f32 * 0.618).fract()]);
            let f = Frame::new(n);
            assert!((f.t.length() - 1.0).abs() < 1e-5 && (f.b.length() - 1.0).abs() < 1e-5);
            assert!(f.t.dot(f.b).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5 && f.b.dot(n).abs() < 1e-5);
            let v = Vec3::new(0.3, -0.2, 0.9).normalize();
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }

    #[test]
    fn cosine_hemisphere_has_mean_cosine_two_thirds() {
        // E[cosθ] under pdf cosθ/π is 2/3.
        let n = 1 << 16;
        let m: f64 = (0..n)
            .map(|i| cosine_hemisphere([(i as f32 + 0.5) / n as f32, ((i as f32) * 0.754_877_7).fract()]).z as f64)
            .sum::<f64>()
            / n as f64;
        assert!((m - 2.0 / 3.0).abs() < 2e-3, "{m}");
    }

    #[test]
    fn offset_leaves_the_surface_on_the_normal_side() {
        for &p in &[Vec3::new(0.0, 0.0, 0.0), Vec3::new(100.0, -5.0, 0.3), Vec3::new(-1e4, 2e3, 1e-3)] {
            let n = Vec3::new(0.2, -0.9, 0.4).normalize();
            let o = offset_ray_origin(p, n);
            assert!((o - p).dot(n) > 0.0);
            assert!((o - p).length() < 1e-2 * (1.0 + p.length()) * 1e-2);
        }
    }
}
