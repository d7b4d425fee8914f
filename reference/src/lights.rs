//! The scene's lights as one list for next-event estimation: emissive triangles (area lights, picked by power,
//! a point by area), directional suns, point and spot lights and the constant environment. Selection is by (estimated)
//! power Φ, as pbrt-v4's PowerLightSampler: area Φ = π·A·lum(Le), sun Φ = π r²·lum(E) over the scene's
//! bounding disk, point Φ = 4π·lum(I) (a spot's: its cone's solid angle × lum(I)), environment Φ = 4π²r²·lum(L).
use crate::sampling::{luminance, uniform_sphere, uniform_triangle};
use crate::scene::Scene;
use glam::Vec3;
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightRef {
    Triangle(u32),
    Sun(u32),
    Point(u32),
    Environment,
}

pub struct Lights {
    pub list: Vec<LightRef>,
    /// cumulative distribution over `list` (last = 1)
    pub cdf: Vec<f32>,
    pub pmf: Vec<f32>,
    /// per scene triangle: index into `list`, or u32::MAX when not emissive
    pub tri_light: Vec<u32>,
    pub env_light: Option<u32>,
    pub scene_radius: f32,
    /// a bounding sphere (centre, radius) of all emissive triangles, None without any (`nee_alone_ok`)
    pub area_bound: Option<(Vec3, f32)>,
    /// what sampling an emissive triangle reads, one entry per `LightRef::Triangle` (they come first in `list`,
    /// so `list[i]`'s is `area[i]`): one fetch instead of three vertex lookups, a cross product and a normalisation
    /// per light sample
    pub area: Vec<AreaTri>,
}

/// An emissive triangle as light sampling reads it.
#[derive(Clone, Copy, Debug)]
pub struct AreaTri {
    pub p0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// unit normal of the CCW front
    pub ng: Vec3,
    pub area: f32,
    pub emission: Vec3,
}

/// A path vertex this many bounding radii from every area light may take its light samples alone
/// (`Lights::nee_alone_ok`): there an emitter of area ≤ π r² seen at distance ≥ 3 r weighs at most ~Le/9 per
/// unit pmf, so NEE alone has bounded variance and the BSDF ray's MIS share of it is small.
pub const NEE_ALONE_RADII: f32 = 3.0;

/// ... and only with a BSDF at least this rough (GGX α; Lambertian counts as 1): a sharp glossy lobe reflecting
/// the sky or a light is found far better by its own BSDF ray than by NEE, whose samples it mostly rejects.
pub const NEE_ALONE_MIN_ALPHA: f32 = 0.1;

/// The rule of [`Lights::cached_light_samples`] given [`Lights::one_delta_light`] (the GPU front keeps only that
/// flag): one sample where all would be the same shadow ray, else the asked ones (at least one).
pub fn light_samples_for(one_delta_light: bool, asked: u32) -> u32 {
    if one_delta_light {
        1
    } else {
        asked.max(1)
    }
}

/// A light sample as seen from a shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub wi: Vec3,
    /// distance to the light point (∞ for the sun and the environment)
    pub dist: f32,
    /// radiance arriving along wi divided by the sampling pdf (selection included)
    pub weight: Vec3,
    /// solid-angle pdf including selection, for MIS (0 for delta lights)
    pub pdf: f32,
}

impl Lights {
    pub fn new(scene: &Scene) -> Lights {
        let (lo, hi) = scene.bounds();
        let r = (0.5 * (hi - lo).length()).max(1e-3);
        let mut list = Vec::new();
        let mut power = Vec::new();
        let mut tri_light = vec![u32::MAX; scene.triangles.len()];
        let mut area_tris = Vec::new();
        let (mut alo, mut ahi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for (i, &m) in scene.tri_material.iter().enumerate() {
            let e = scene.materials[m as usize].emission;
            if e.max_element() > 0.0 {
                let [a, b, c] = scene.tri_vertices(i as u32);
                alo = alo.min(a.min(b).min(c));
                ahi = ahi.max(a.max(b).max(c));
                let cr = (b - a).cross(c - a);
                let area = 0.5 * cr.length();
                area_tris.push(AreaTri { p0: a, e1: b - a, e2: c - a, ng: cr.normalize(), area, emission: e });
                tri_light[i] = list.len() as u32;
                list.push(LightRef::Triangle(i as u32));
                power.push(PI * area * luminance(e).max(1e-6));
            }
        }
        for (i, s) in scene.suns.iter().enumerate() {
            list.push(LightRef::Sun(i as u32));
            power.push(PI * r * r * luminance(s.irradiance).max(1e-6));
        }
        for (i, p) in scene.points.iter().enumerate() {
            list.push(LightRef::Point(i as u32));
            let solid_angle = p.spot.map_or(4.0 * PI, |c| c.solid_angle());
            power.push(solid_angle * luminance(p.intensity).max(1e-6));
        }
        let mut env_light = None;
        if scene.environment.max_element() > 0.0 {
            env_light = Some(list.len() as u32);
            list.push(LightRef::Environment);
            power.push(4.0 * PI * PI * r * r * luminance(scene.environment).max(1e-6));
        }
        let total: f64 = power.iter().map(|&p| p as f64).sum();
        let pmf: Vec<f32> = power.iter().map(|&p| (p as f64 / total) as f32).collect();
        let mut acc = 0.0f64;
        let mut cdf: Vec<f32> = power
            .iter()
            .map(|&p| {
                acc += p as f64 / total;
                acc as f32
            })
            .collect();
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        // the environment is the last light (`sample_ex` leaves it out by reading the CDF below its start)
        debug_assert!(env_light.is_none_or(|e| e as usize == list.len() - 1));
        let area_bound = (alo.x <= ahi.x).then(|| (0.5 * (alo + ahi), 0.5 * (ahi - alo).length()));
        Lights { list, cdf, pmf, tri_light, env_light, scene_radius: r, area_bound, area: area_tris }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Whether NEE can pick only one delta light (a sun or a point light), the environment left out when `no_env`:
    /// then every light sample is the same shadow ray.
    pub fn one_delta_light(&self, no_env: bool) -> bool {
        let mut it = self.list.iter().filter(|l| !(no_env && **l == LightRef::Environment));
        matches!((it.next(), it.next()), (Some(LightRef::Sun(_) | LightRef::Point(_)), None))
    }

    /// The light samples a cached vertex of the IC final render takes of the `asked` ones
    /// (`FinalParams::light_samples`): one where they would all be the same shadow ray. That is a sun alone, once a
    /// cache that holds the environment's light leaves the sky out of NEE (Sponza, Classroom: 4 identical shadow
    /// rays per cached vertex before).
    pub fn cached_light_samples(&self, asked: u32, cache_environment: bool) -> u32 {
        light_samples_for(self.one_delta_light(cache_environment), asked)
    }

    /// Whether a path's last vertex at `p` may take its light samples alone (`PathStart::nee_only_last`): no
    /// area light, or `p` more than `NEE_ALONE_RADII` bounding radii from the emissive triangles' bounding sphere's
    /// centre. Close to an area light NEE alone has heavy tails (1/r²: the furnace fixture's closed form missed by
    /// 3 %), and MIS with the BSDF ray is needed.
    #[inline]
    pub fn nee_alone_ok(&self, p: Vec3) -> bool {
        match self.area_bound {
            None => true,
            Some((c, r)) => (p - c).length_squared() > (NEE_ALONE_RADII * r) * (NEE_ALONE_RADII * r),
        }
    }

    /// Pick a light by power with one uniform number (binary search over the CDF).
    #[inline]
    pub fn pick(&self, u: f32) -> usize {
        let i = self.cdf.partition_point(|&c| c <= u);
        i.min(self.list.len() - 1)
    }

    /// Sample a light as seen from point `p` (normal not needed: the BSDF's cosine handles the horizon).
    pub fn sample(&self, scene: &Scene, p: Vec3, u_sel: f32, u: [f32; 2]) -> Option<LightSample> {
        self.sample_ex(scene, p, u_sel, u, false)
    }

    /// The environment's selection probability (0 without one).
    #[inline]
    pub fn env_pmf(&self) -> f32 {
        self.env_light.map_or(0.0, |i| self.pmf[i as usize])
    }

    /// How a light's selection probability scales when the environment is left out: 1 / (1 − env_pmf), or 0 when
    /// nothing else is left (the MIS pdf of a triangle seen from such a vertex, `pdf_triangle` × this).
    #[inline]
    pub fn no_env_scale(&self) -> f32 {
        let pe = self.env_pmf();
        if pe >= 1.0 {
            0.0
        } else {
            1.0 / (1.0 - pe)
        }
    }

    /// `sample`, or with `no_env` a light other than the environment (the IC final render's cached vertex, whose
    /// cache holds the environment's light): the same CDF read over [0, 1 − env_pmf) — the environment is the last
    /// light — and the selection pmf renormalised.
    pub fn sample_ex(&self, scene: &Scene, p: Vec3, u_sel: f32, u: [f32; 2], no_env: bool) -> Option<LightSample> {
        if self.list.is_empty() {
            return None;
        }
        let (i, sel) = match self.env_light {
            Some(e) if no_env => {
                let pe = self.pmf[e as usize];
                if pe >= 1.0 {
                    return None;
                }
                let keep = 1.0 - pe;
                let i = self.pick(u_sel * keep).min(e as usize - 1);
                (i, self.pmf[i] / keep)
            }
            _ => {
                let i = self.pick(u_sel);
                (i, self.pmf[i])
            }
        };
        match self.list[i] {
            LightRef::Triangle(_) => {
                let AreaTri { p0, e1, e2, ng, area, emission: le } = self.area[i];
                let (b1, b2) = uniform_triangle(u);
                let q = p0 + e1 * b1 + e2 * b2;
                let d = q - p;
                let dist2 = d.length_squared();
                let dist = dist2.sqrt();
                let wi = d / dist;
                let cos_l = -ng.dot(wi);
                if cos_l <= 0.0 || dist2 == 0.0 {
                    return None; // back of a one-sided emitter
                }
                let pdf = sel * dist2 / (cos_l * area);
                Some(LightSample { wi, dist, weight: le / pdf, pdf })
            }
            LightRef::Sun(s) => {
                let sun = &scene.suns[s as usize];
                Some(LightSample { wi: -sun.direction, dist: f32::INFINITY, weight: sun.irradiance / sel, pdf: 0.0 })
            }
            LightRef::Point(k) => {
                let l = &scene.points[k as usize];
                let d = l.position - p;
                let dist2 = d.length_squared();
                if dist2 == 0.0 {
                    return None;
                }
                let dist = dist2.sqrt();
                let wi = d / dist;
                // a spot sends nothing outside its outer cone: no shadow ray (the GPU's twin skips it too)
                let falloff = l.falloff(wi);
                if falloff <= 0.0 {
                    return None;
                }
                Some(LightSample { wi, dist, weight: l.intensity * falloff / (dist2 * sel), pdf: 0.0 })
            }
            LightRef::Environment => {
                let wi = uniform_sphere(u);
                let pdf = sel / (4.0 * PI);
                Some(LightSample { wi, dist: f32::INFINITY, weight: scene.environment / pdf, pdf })
            }
        }
    }

    /// Solid-angle pdf (selection included) with which `sample` would have produced the emissive triangle
    /// point `q` seen from `p` (for MIS on BSDF-sampled hits).
    #[inline]
    pub fn pdf_triangle(&self, prim: u32, area: f32, cos_l: f32, dist2: f32) -> f32 {
        let li = self.tri_light[prim as usize];
        if li == u32::MAX || cos_l <= 0.0 {
            return 0.0;
        }
        self.pmf[li as usize] * dist2 / (cos_l * area)
    }

    #[inline]
    pub fn pdf_environment(&self) -> f32 {
        self.env_light.map_or(0.0, |i| self.pmf[i as usize] / (4.0 * PI))
    }
}
