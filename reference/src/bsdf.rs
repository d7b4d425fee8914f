//! BSDFs of the glTF metallic-roughness model, reduced to what the scenes use:
//! - metallic 0, roughness 1: pure Lambertian (no specular lobe);
//! - otherwise glTF's `mix(fresnel_mix(ior, diffuse, ggx), conductor_fresnel(base, ggx), metallic)` with a
//!   GGX lobe (height-correlated Smith G, VNDF sampling — Heitz 2018);
//! - roughness 0: the GGX lobe becomes a perfect mirror (a delta lobe; never evaluated, only sampled).
//!
//! All directions are in the local shading frame (+Z = shading normal, on the side of the outgoing ray).
use crate::sampling::{cosine_hemisphere, luminance};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// G(μ) = ∫ (1 − wo·h)⁵ cosθi/π dωi for wo·n = μ = k/32, k = 0..=32: the part of the glTF mixture's diffuse lobe
/// that Schlick's term at the half vector takes away, averaged over the cosine-weighted hemisphere (so the
/// lobe's directional albedo is base·(1 − metallic)·(1 − f0)·(1 − G(μ)); quadrature on 2048² cosine-distributed
/// points, re-derived by `bsdf::tests::the_diffuse_fresnel_table_is_the_integral`; the shaders get these numbers
/// through gpu/src/shaders.rs's prelude)
pub const DIFFUSE_FRESNEL_TABLE: [f32; 33] = [
    0.028156, 0.025753, 0.023505, 0.021407, 0.019453, 0.017637, 0.015953, 0.014395, 0.012955, 0.011627, 0.010404,
    0.009281, 0.008252, 0.007310, 0.006450, 0.005668, 0.004957, 0.004313, 0.003731, 0.003208, 0.002739, 0.002319,
    0.001946, 0.001616, 0.001325, 0.001071, 0.000850, 0.000660, 0.000498, 0.000361, 0.000248, 0.000155, 0.000082,
];

/// G(μ) of [`DIFFUSE_FRESNEL_TABLE`], linearly interpolated.
#[inline]
pub fn diffuse_fresnel(mu: f32) -> f32 {
    let x = mu.clamp(0.0, 1.0) * 32.0;
    let i = (x as usize).min(31);
    let t = x - i as f32;
    DIFFUSE_FRESNEL_TABLE[i] * (1.0 - t) + DIFFUSE_FRESNEL_TABLE[i + 1] * t
}

#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    pub albedo: Vec3,
    pub metallic: f32,
    /// GGX α = roughness² (0: mirror)
    pub alpha: f32,
    pub f0_dielectric: f32,
    /// probability of sampling the specular lobe
    pub p_spec: f32,
}

#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// f·cosθ/pdf
    pub weight: Vec3,
    /// solid-angle pdf of the whole mixture (for MIS); for a delta lobe, its selection probability
    pub pdf: f32,
    pub delta: bool,
}

#[inline]
fn schlick(f0: Vec3, cos: f32) -> Vec3 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m5 = m * m * m * m * m;
    f0 + (Vec3::ONE - f0) * m5
}

#[inline]
fn schlick1(f0: f32, cos: f32) -> f32 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    f0 + (1.0 - f0) * m * m * m * m * m
}

#[inline]
fn ggx_d(a2: f32, cos_h: f32) -> f32 {
    let d = cos_h * cos_h * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

#[inline]
fn smith_lambda(a2: f32, w: Vec3) -> f32 {
    let c2 = w.z * w.z;
    let t2 = ((1.0 - c2) / c2).max(0.0);
    0.5 * (-1.0 + (1.0 + a2 * t2).sqrt())
}

impl Bsdf {
    pub fn new(albedo: Vec3, metallic: f32, roughness: f32, ior: f32) -> Bsdf {
        if metallic == 0.0 && roughness >= 1.0 {
            return Bsdf { albedo, metallic: 0.0, alpha: 1.0, f0_dielectric: 0.0, p_spec: 0.0 };
        }
        let f0d = ((ior - 1.0) / (ior + 1.0)).powi(2);
        let alpha = if roughness == 0.0 { 0.0 } else { (roughness * roughness).max(1e-3) };
        let w_spec = (1.0 - metallic) * f0d + metallic * luminance(albedo).max(1e-3);
        let w_diff = (1.0 - metallic) * (1.0 - f0d) * luminance(albedo);
        let p_spec = if w_spec + w_diff > 0.0 {
            (w_spec / (w_spec + w_diff)).max(if metallic < 1.0 { 0.0 } else { 1.0 })
        } else {
            1.0
        };
        Bsdf {
            albedo,
            metallic,
            alpha,
            f0_dielectric: f0d,
            p_spec: if metallic >= 1.0 { 1.0 } else { p_spec.clamp(0.1, 0.9) },
        }
    }

    #[inline]
    pub fn is_lambertian(&self) -> bool {
        self.p_spec == 0.0
    }
    #[inline]
    pub fn is_mirror(&self) -> bool {
        self.alpha == 0.0
    }
    /// Has a diffuse lobe (metallic < 1): the irradiance cache serves it.
    #[inline]
    pub fn has_diffuse(&self) -> bool {
        self.metallic < 1.0
    }

    /// Directional albedo of the diffuse lobe alone, ∫ f_diffuse cosθi dωi at wo·n = `cos_o`: what multiplies
    /// E/π where the cache gives the irradiance E (exact for a uniform E; the lobe's Fresnel weight varies by
    /// under 3 % over the hemisphere, so the error is a small fraction of that where light is not uniform).
    #[inline]
    pub fn diffuse_albedo(&self, cos_o: f32) -> Vec3 {
        if self.is_lambertian() {
            return self.albedo;
        }
        let keep = if self.is_mirror() {
            // h = n under a mirror coat
            1.0 - schlick1(self.f0_dielectric, cos_o)
        } else {
            (1.0 - self.f0_dielectric) * (1.0 - diffuse_fresnel(cos_o))
        };
        self.albedo * ((1.0 - self.metallic) * keep)
    }

    /// The specular lobe's f(wo, wi)·cosθi alone (0 for a Lambertian BSDF and for a mirror's delta lobe).
    pub fn eval_specular(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 || self.is_lambertian() || self.is_mirror() {
            return Vec3::ZERO;
        }
        let h = (wo + wi).normalize();
        let (fs, _) = self.spec_color(wo.dot(h).max(0.0));
        self.ggx_lobe(wo, wi, h, fs).0
    }

    /// The GGX lobe's f·cosθi at half vector h with Fresnel colour fs, and its D(h) (for the lobe's pdf).
    #[inline]
    fn ggx_lobe(&self, wo: Vec3, wi: Vec3, h: Vec3, fs: Vec3) -> (Vec3, f32) {
        let a2 = self.alpha * self.alpha;
        let d = ggx_d(a2, h.z);
        let g2 = 1.0 / (1.0 + smith_lambda(a2, wo) + smith_lambda(a2, wi));
        (fs * (d * g2 / (4.0 * wo.z)), d)
    }

    /// Specular colour F(cos) of the mixture: dielectric scalar Fresnel and metal Schlick with F0 = base colour.
    #[inline]
    fn spec_color(&self, cos: f32) -> (Vec3, f32) {
        let fd = schlick1(self.f0_dielectric, cos);
        let fm = schlick(self.albedo, cos);
        (Vec3::splat((1.0 - self.metallic) * fd) + fm * self.metallic, fd)
    }

    /// f(wo, wi)·cosθi and the mixture's solid-angle pdf of wi (delta lobes excluded).
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        if self.is_lambertian() {
            return (self.albedo * (FRAC_1_PI * wi.z), wi.z * FRAC_1_PI);
        }
        let h = (wo + wi).normalize();
        let voh = wo.dot(h).max(0.0);
        let (fs, fd) = self.spec_color(voh);
        let diffuse = self.albedo * ((1.0 - self.metallic) * (1.0 - fd) * FRAC_1_PI * wi.z);
        let pdf_diff = (1.0 - self.p_spec) * wi.z * FRAC_1_PI;
        if self.is_mirror() {
            // the diffuse part under a mirror coat: Fresnel at the mirror's own half vector, h = n
            let (_, fd_n) = self.spec_color(wo.z);
            return (self.albedo * ((1.0 - self.metallic) * (1.0 - fd_n) * FRAC_1_PI * wi.z), pdf_diff);
        }
        let (spec, d) = self.ggx_lobe(wo, wi, h, fs);
        let g1 = 1.0 / (1.0 + smith_lambda(self.alpha * self.alpha, wo));
        let pdf_spec = g1 * d / (4.0 * wo.z);
        (diffuse + spec, self.p_spec * pdf_spec + pdf_diff)
    }

    /// Sample wi given wo; `u_lobe` picks the lobe, `u` the direction.
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        if self.is_lambertian() {
            let wi = cosine_hemisphere(u);
            if wi.z <= 0.0 {
                return None;
            }
            return Some(BsdfSample { wi, weight: self.albedo, pdf: wi.z * FRAC_1_PI, delta: false });
        }
        let spec = u_lobe < self.p_spec;
        if self.is_mirror() && spec {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            let (fs, _) = self.spec_color(wo.z);
            return Some(BsdfSample { wi, weight: fs / self.p_spec, pdf: self.p_spec, delta: true });
        }
        let wi = if spec {
            let h = sample_vndf(wo, self.alpha, u);
            let wi = 2.0 * wo.dot(h) * h - wo;
            if wi.z <= 0.0 {
                return None;
            }
            wi
        } else {
            cosine_hemisphere(u)
        };
        let (f, pdf) = self.eval(wo, wi);
        if !(pdf > 0.0) {
            return None;
        }
        Some(BsdfSample { wi, weight: f / pdf, pdf, delta: false })
    }
}

/// GGX visible-normal sampling (Heitz 2018, JCGT 7(4)); wo in the local frame, wo.z > 0.
#[inline]
pub fn sample_vndf(wo: Vec3, alpha: f32, u: [f32; 2]) -> Vec3 {
    let vh = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt() } else { Vec3::X };
    let t2 = vh.cross(t1);
    let r = u[0].sqrt();
    let phi = 2.0 * PI * u[1];
    let p1 = r * phi.cos();
    let mut p2 = r * phi.sin();
    let s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Estimate ∫ f cos dω by sampling and compare with the estimate by uniform hemisphere integration.
    fn albedo_two_ways(b: &Bsdf, wo: Vec3) -> (Vec3, Vec3) {
        let n = 200_000u32;
        let (mut a, mut c) = (Vec3::ZERO, Vec3::ZERO);
        for i in 0..n {
            let mut r = Rng::new(9, i, 0);
            if let Some(s) = b.sample(wo, r.next_f32(), r.next_2d()) {
                a += s.weight;
            }
            // uniform hemisphere: pdf 1/(2π)
            let u = r.next_2d();
            let z = u[0];
            let rr = (1.0 - z * z).max(0.0).sqrt();
            let wi = Vec3::new(rr * (2.0 * PI * u[1]).cos(), rr * (2.0 * PI * u[1]).sin(), z);
            c += b.eval(wo, wi).0 * (2.0 * PI);
        }
        (a / n as f32, c / n as f32)
    }

    #[test]
    fn sampling_matches_evaluation() {
        let wo = Vec3::new(0.5, 0.1, 0.8).normalize();
        for b in [
            Bsdf::new(Vec3::new(0.8, 0.5, 0.2), 0.0, 1.0, 1.5),
            Bsdf::new(Vec3::new(0.8, 0.5, 0.2), 0.0, 0.5, 1.5),
            Bsdf::new(Vec3::new(0.9, 0.6, 0.3), 1.0, 0.3, 1.5),
            Bsdf::new(Vec3::new(0.5, 0.5, 0.5), 0.0, 0.22, 1.45),
        ] {
            let (a, c) = albedo_two_ways(&b, wo);
            assert!((a - c).abs().max_element() < 0.02, "{b:?}: sampled {a} vs integrated {c}");
            assert!(a.max_element() <= 1.0 + 1e-2, "energy gain {a}");
        }
    }

    #[test]
    fn the_diffuse_fresnel_table_is_the_integral() {
        // midpoint rule on a cosine-distributed grid, as the table was made (coarser: 512²)
        let n = 512;
        for k in [0usize, 5, 16, 27, 32] {
            let mu = k as f32 / 32.0;
            let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
            let mut sum = 0.0f64;
            for i in 0..n {
                for j in 0..n {
                    let wi = cosine_hemisphere([(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32]);
                    let voh = wo.dot((wo + wi).normalize()).clamp(0.0, 1.0);
                    sum += ((1.0 - voh) as f64).powi(5);
                }
            }
            let g = (sum / (n * n) as f64) as f32;
            assert!(
                (g - DIFFUSE_FRESNEL_TABLE[k]).abs() < 3e-5,
                "mu {mu}: integral {g} vs table {}",
                DIFFUSE_FRESNEL_TABLE[k]
            );
        }
    }

    #[test]
    fn diffuse_albedo_and_specular_lobe_split_the_mixture() {
        // ∫ f cos = diffuse albedo + ∫ f_spec cos, each estimated by uniform hemisphere integration
        for b in
            [Bsdf::new(Vec3::new(0.9, 0.8, 0.7), 0.0, 0.6, 1.5), Bsdf::new(Vec3::new(0.5, 0.6, 0.7), 0.3, 0.4, 1.5)]
        {
            for mu in [0.95f32, 0.5, 0.15] {
                let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                let n = 400_000u32;
                let (mut all, mut spec) = (Vec3::ZERO, Vec3::ZERO);
                for i in 0..n {
                    let mut r = Rng::new(3, i, 0);
                    let u = r.next_2d();
                    let z = u[0];
                    let rr = (1.0 - z * z).max(0.0).sqrt();
                    let wi = Vec3::new(rr * (2.0 * PI * u[1]).cos(), rr * (2.0 * PI * u[1]).sin(), z);
                    all += b.eval(wo, wi).0 * (2.0 * PI);
                    spec += b.eval_specular(wo, wi) * (2.0 * PI);
                }
                let (all, spec) = (all / n as f32, spec / n as f32);
                let diff = b.diffuse_albedo(mu);
                assert!(
                    (all - spec - diff).abs().max_element() < 4e-3,
                    "{b:?} mu {mu}: total {all} − specular {spec} vs diffuse albedo {diff}"
                );
                assert!(diff.min_element() > 0.0 && spec.max_element() > 0.0);
            }
        }
        let lam = Bsdf::new(Vec3::splat(0.5), 0.0, 1.0, 1.5);
        assert_eq!(lam.diffuse_albedo(0.3), Vec3::splat(0.5));
        assert_eq!(lam.eval_specular(Vec3::Z, Vec3::Z), Vec3::ZERO);
        assert!(!Bsdf::new(Vec3::splat(0.5), 1.0, 0.3, 1.5).has_diffuse());
    }

    #[test]
    fn lambertian_pdf_and_value() {
        let b = Bsdf::new(Vec3::splat(0.5), 0.0, 1.0, 1.5);
        let (f, pdf) = b.eval(Vec3::Z, Vec3::new(0.0, 0.6, 0.8));
        assert!((f.x - 0.5 / PI * 0.8).abs() < 1e-6 && (pdf - 0.8 / PI).abs() < 1e-6);
        assert!(b.is_lambertian());
    }

    #[test]
    fn mirror_reflects() {
        let b = Bsdf::new(Vec3::splat(0.9), 1.0, 0.0, 1.5);
        let wo = Vec3::new(0.3, 0.0, 0.954).normalize();
        let s = b.sample(wo, 0.5, [0.3, 0.3]).unwrap();
        assert!(s.delta && (s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
    }
}
