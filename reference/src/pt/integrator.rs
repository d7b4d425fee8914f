//! The integrator: the radiance along one path (NEE + MIS, roulette, the bounce limits) — a camera path, a
//! record's hemisphere ray or, with a cache, an IC final render's path — and what it reads ([`PtContext`],
//! [`PathStart`], a cache's [`FinalLookup`]) and counts ([`Counters`]).
use crate::accel::{Ray, RayCaster};
use crate::bsdf::Bsdf;
use crate::lights::Lights;
use crate::rng::{dims, qmc, Rng};
use crate::sampling::{offset_ray_origin, power_heuristic, Frame};
use crate::scene::Scene;
use glam::Vec3;

#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct PtParams {
    pub max_diffuse_bounces: u32,
    /// total path vertices (specular chains)
    pub max_depth: u32,
    /// the first bounce at which Russian roulette may end a path
    pub rr_start: u32,
    pub seed: u32,
    /// a camera path's vertices (pixel jitter, light samples, BSDF directions) from the stratified streams of
    /// `rng::qmc`, one set per vertex; false: every dimension from the independent PCG4D stream
    #[serde(default = "yes")]
    pub stratified: bool,
}

fn yes() -> bool {
    true
}

impl Default for PtParams {
    fn default() -> Self {
        PtParams { max_diffuse_bounces: 2, max_depth: 16, rr_start: 3, seed: 0, stratified: true }
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub closest: u64,
    pub shadow: u64,
    pub nonfinite: u64,
    /// irradiance-cache lookups of the IC final render, and the misses among them (path traced instead)
    pub lookups: u64,
    pub misses: u64,
    /// cached vertices served by `ic/primary` (the pixel's interpolation reused, no octree walk)
    pub reused: u64,
}

impl std::ops::AddAssign for Counters {
    fn add_assign(&mut self, o: Counters) {
        self.closest += o.closest;
        self.shadow += o.shadow;
        self.nonfinite += o.nonfinite;
        self.lookups += o.lookups;
        self.misses += o.misses;
        self.reused += o.reused;
    }
}

#[derive(Clone, Copy)]
pub struct PtContext<'a> {
    pub scene: &'a Scene,
    pub lights: &'a Lights,
    pub caster: &'a dyn RayCaster,
    pub params: PtParams,
    /// the IC final render (§3.3): at a camera path's first vertex with a diffuse lobe (through delta bounces
    /// only), the diffuse lobe's indirect light comes from this cache; direct light (NEE + the MIS'd BSDF ray)
    /// and the specular lobes' indirect light stay path traced
    pub cache: Option<&'a dyn FinalLookup>,
}

/// The irradiance cache as the IC final render's paths read it (`ic::primary::FinalCache` implements it): the path
/// tracer asks this for the cached indirect irradiance at a vertex and knows none of the cache's own types, so the
/// cache's stages, which trace paths, build on the path tracer and not the other way round.
pub trait FinalLookup: Sync {
    /// the diffuse bounces path traced before the cache is read (`IcParams::gather`)
    fn gather(&self) -> u32;
    /// the cache holds the environment's light (`IcParams::cache_environment`): NEE at a cached vertex leaves it out
    fn holds_environment(&self) -> bool;
    /// light samples (shadow rays) at a cached vertex, combined with its BSDF ray by multi-sample MIS
    fn light_samples(&self) -> u32;
    /// The cached indirect irradiance at a path vertex on triangle `prim` at `p`, geometric normal `ng` facing the
    /// ray; `pixel`: a camera path's pixel at its primary hit (for `ic/primary`), else None. None where the cache
    /// has no answer there (the path goes on path traced). Counts its lookups, misses and reuses in `c`.
    fn irradiance(&self, pixel: Option<u32>, prim: u32, p: Vec3, ng: Vec3, c: &mut Counters) -> Option<Cached>;
}

/// A cached vertex's irradiance as `FinalLookup::irradiance` gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cached {
    pub e: Vec3,
    /// where `e` is the pixel's `ic/primary` interpolation extrapolated linearly (no channel clamped at 0): the
    /// vertex's offset from the pixel's primary hit, so `e` = E + offset·∇E is linear in the pixel's (E, ∇E) and
    /// the sample's cached light can be brought to a refined cache later (`ic::progressive`)
    pub offset: Option<Vec3>,
}

/// What a camera sample's cached light at its primary hit was made of, where it was linear in the pixel's
/// `ic/primary` (E, ∇E) (`Cached::offset`): the sample added `k ⊙ (E + offset·∇E)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Deferred {
    /// β · diffuse albedo / π at the vertex
    pub k: Vec3,
    pub offset: Vec3,
}

/// Where a path starts: a camera ray counts everything; a hemisphere ray of an irradiance record has already
/// used one diffuse bounce (the record's own) and leaves the emission of its first hit (direct light at the
/// record, which the final render path traces) uncounted.
#[derive(Clone, Copy, Debug)]
pub struct PathStart {
    pub diffuse_bounces: u32,
    pub count_first_emission: bool,
    /// count the environment where the first segment misses, even when `count_first_emission` is false (the
    /// record evaluation of a cache that holds the environment's light)
    pub count_first_environment: bool,
    /// a camera path's pixel (for `ic/primary`); None for other paths
    pub pixel: Option<u32>,
    /// at the path's last vertex (the diffuse-bounce limit reached; a BSDF no sharper than GGX α 0.1) the light
    /// samples take the whole weight and no BSDF ray is traced for the emission it would find: unbiased, one
    /// closest-hit ray fewer per path, more noise only where BSDF sampling would have found a light better than
    /// NEE does. Applied only where `Lights::nee_alone_ok` (far from every area light: near one NEE alone has
    /// heavy tails). The record evaluation and the IC final render set it; plain path tracing keeps MIS there (as
    /// Mitsuba's `path`)
    pub nee_only_last: bool,
    /// the path's vertices draw from the stratified streams (`rng::qmc`, indexed by the rng's (index, sample)) when
    /// `PtParams::stratified`: a camera path's (with `pixel`) and a record's hemisphere path (index = record,
    /// sample = ray)
    pub stratified: bool,
}

/// A path's first hit, for `ic/reuse`: the point, the geometric and shading normals on the side the ray came
/// from, and whether the radiance leaving it is the same in every direction (a Lambertian BSDF whose shading normal
/// was not replaced by the geometric one for this ray).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstHit {
    pub p: Vec3,
    pub ng: Vec3,
    pub ns: Vec3,
    pub lambertian: bool,
}

impl PathStart {
    pub const CAMERA: PathStart = PathStart {
        diffuse_bounces: 0,
        count_first_emission: true,
        count_first_environment: true,
        pixel: None,
        nee_only_last: false,
        stratified: false,
    };
    pub fn camera(pixel: u32) -> PathStart {
        PathStart { pixel: Some(pixel), stratified: true, ..PathStart::CAMERA }
    }
}
impl PtContext<'_> {
    /// Radiance along one camera path; `rng` is positioned at (seed, pixel, sample).
    pub fn radiance(&self, ray: Ray, rng: Rng, c: &mut Counters) -> Vec3 {
        self.radiance_deferred(ray, rng, c).0
    }

    /// [`PtContext::radiance`], and the part of it that is linear in the pixel's `ic/primary` interpolation
    /// (None where the sample did not reuse it, or clamped it).
    pub fn radiance_deferred(&self, ray: Ray, rng: Rng, c: &mut Counters) -> (Vec3, Option<Deferred>) {
        let start = PathStart { nee_only_last: self.final_nee_only_last(), ..PathStart::camera(rng.index) };
        let mut deferred = None;
        let (l, _, _) = self.trace_impl::<false>(ray, rng, c, start, &mut deferred);
        (l, deferred)
    }

    /// The IC final render lights its paths' last vertices (a cached vertex, or one at the bounce limit) by NEE
    /// alone where `Lights::nee_alone_ok` (`PathStart::nee_only_last`): one closest-hit ray fewer per camera
    /// sample at a cached vertex, so at equal time more samples (Sponza 512 px: +0.5 dB at equal final-render
    /// time, −0.66 dB at equal spp, BENCHMARKS.md). Plain path tracing keeps MIS there, as Mitsuba's `path` does.
    pub fn final_nee_only_last(&self) -> bool {
        self.cache.is_some()
    }

    /// Radiance arriving along `ray` and the distance of its first hit (∞ on a miss).
    pub fn trace(&self, ray: Ray, rng: Rng, c: &mut Counters, start: PathStart) -> (Vec3, f32) {
        let (l, t, _) = self.trace_impl::<false>(ray, rng, c, start, &mut None);
        (l, t)
    }

    /// The same, with the first hit as `ic/reuse` needs it (None on a miss).
    pub fn trace_first(&self, ray: Ray, rng: Rng, c: &mut Counters, start: PathStart) -> (Vec3, f32, Option<FirstHit>) {
        self.trace_impl::<true>(ray, rng, c, start, &mut None)
    }

    /// (FIRST: keep the first hit; the plain `trace` compiles without it)
    #[inline(always)]
    fn trace_impl<const FIRST: bool>(
        &self,
        mut ray: Ray,
        rng: Rng,
        c: &mut Counters,
        start: PathStart,
        deferred: &mut Option<Deferred>,
    ) -> (Vec3, f32, Option<FirstHit>) {
        let mut first_hit = None;
        let (scene, lights) = (self.scene, self.lights);
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut prev_pdf = 0.0f32;
        let mut prev_delta = true;
        // a camera path's or a record's vertices draw from the stratified streams (rng::qmc)
        let stratified = self.params.stratified && start.stratified;
        // light samples taken at the previous vertex (the BSDF ray's MIS weight counts them)
        let mut prev_nl = 1.0f32;
        let mut diffuse_bounces = start.diffuse_bounces;
        let mut first_t = f32::INFINITY;
        // past the bounce limit the last BSDF ray is still traced, for the emission it finds (its MIS half of
        // the last NEE), but nothing is scattered from its hit
        let mut emission_only = false;
        // the previous vertex was a cached one whose cache holds the environment: its BSDF ray counts no
        // environment, and a light it hits is weighed with the selection pmf that left the environment out
        let mut prev_no_env = false;
        // the previous vertex was a cached one with a specular lobe too (glTF mixture): its BSDF ray's hit counts
        // emission with the whole BSDF's weight, then the path goes on with the specular lobe's weight alone
        // (the cache served the diffuse lobe)
        let mut specular_beta: Option<Vec3> = None;
        for depth in 0..self.params.max_depth {
            let base = dims::bounce(depth);
            c.closest += 1;
            let hit = self.caster.closest(&ray);
            let count_emission = depth > 0 || start.count_first_emission;
            let Some(hit) = hit else {
                let count_env =
                    if depth == 0 { start.count_first_emission || start.count_first_environment } else { !prev_no_env };
                if count_env && scene.environment.max_element() > 0.0 {
                    let w =
                        if prev_delta { 1.0 } else { power_heuristic(prev_pdf, prev_nl * lights.pdf_environment()) };
                    l += beta * scene.environment * w;
                } else if let (true, Some(b)) = (prev_no_env, specular_beta) {
                    // a cache holding the sky serves the diffuse lobe's share of it; the specular lobe's share is
                    // this ray's alone (NEE there left the sky out)
                    l += b * scene.environment;
                }
                break;
            };
            if depth == 0 {
                first_t = hit.t;
            }
            let sh = scene.surface(&ray, &hit);
            let mat = &scene.materials[sh.material as usize];
            if count_emission && sh.front && mat.is_emissive() {
                let w = if prev_delta {
                    1.0
                } else {
                    let mut pdf_l = lights.pdf_triangle(sh.prim, sh.area, -sh.ng.dot(ray.dir), hit.t * hit.t);
                    if prev_no_env {
                        pdf_l *= lights.no_env_scale();
                    }
                    power_heuristic(prev_pdf, prev_nl * pdf_l)
                };
                l += beta * mat.emission * w;
            }
            // (a weight left by a delta sample is the path's own beta, and not the next vertex's to use)
            let spec_beta = specular_beta.take();
            if emission_only {
                match spec_beta {
                    Some(b) if b.max_element() > 0.0 => {
                        beta = b;
                        emission_only = false;
                    }
                    _ => break,
                }
            }
            // shade on the side the ray came from (surfaces are two-sided for reflection)
            let wo_w = -ray.dir;
            let (ng, mut ns) = if sh.ng.dot(wo_w) < 0.0 { (-sh.ng, -sh.ns) } else { (sh.ng, sh.ns) };
            let ns_flipped = ns.dot(wo_w) <= 0.0;
            if ns_flipped {
                ns = ng;
            }
            let frame = Frame::new(ns);
            let wo = frame.to_local(wo_w);
            let bsdf = Bsdf::new(scene.albedo(mat, &sh), mat.metallic, mat.roughness, mat.ior);
            if FIRST && depth == 0 {
                first_hit = Some(FirstHit { p: sh.p, ng, ns, lambertian: bsdf.is_lambertian() && !ns_flipped });
            }
            let origin = offset_ray_origin(sh.p, ng);

            // the IC final render: cached indirect diffuse at the first diffuse vertex (or, gathering, after
            // `IcParams::gather` path-traced diffuse bounces), from the pixel's own interpolation (ic/primary)
            // where the primary hit is on its surface, else from an octree lookup
            let mut cached_e = None;
            let mut n_light = 1u32;
            if let Some(fc) = self.cache {
                if diffuse_bounces == fc.gather() && bsdf.has_diffuse() {
                    let pixel = if depth == 0 { start.pixel } else { None };
                    cached_e = fc.irradiance(pixel, hit.prim, sh.p, ng, c);
                    if cached_e.is_some() {
                        n_light = fc.light_samples().max(1);
                    }
                }
            }

            // this vertex's numbers (rng::dims): two PCG4D calls, lanes [light select, light point ×2, BSDF lobe]
            // and [BSDF direction ×2, roulette, -]
            // a stratified camera path draws every vertex from the stratified streams, each vertex its own (padded);
            // a record's hemisphere path its first vertex only (at every vertex, records' odd/even error estimates
            // rose, and with them their rays: tests/ic_core/evaluate.rs's furnace)
            let qmc_vertex = stratified && (depth == 0 || start.pixel.is_some());
            let qo = qmc::vertex(depth);
            // a cache that holds the environment's light: NEE here samples the other lights only
            let no_env = cached_e.is_some() && self.cache.is_some_and(|fc| fc.holds_environment());
            let (ua, ub) = if qmc_vertex { ([0.0; 4], [0.0; 4]) } else { (rng.unit4(base), rng.unit4(base + 4)) };

            // the path's last vertex, lit by NEE alone (PathStart::nee_only_last)
            // (a cached vertex with a specular lobe keeps its BSDF ray: the path goes on along that lobe)
            let cached = cached_e.is_some();
            let cached_mixture = cached && !bsdf.is_lambertian();
            let last = start.nee_only_last
                && bsdf.alpha >= crate::lights::NEE_ALONE_MIN_ALPHA
                && ((cached && !cached_mixture) || diffuse_bounces >= self.params.max_diffuse_bounces)
                && lights.nee_alone_ok(sh.p);
            // next-event estimation: n_light samples, each MIS-weighted against the one BSDF ray by the power
            // heuristic over sample counts (n = 1: the usual one-sample weights, bit for bit)
            let nl = n_light as f32;
            for k in 0..n_light {
                let (u_sel, u_pt) = if qmc_vertex {
                    (
                        qmc::sample_1d(rng.seed, rng.index, rng.sample, qo + qmc::light_select(k)),
                        qmc::sample_2d(rng.seed, rng.index, rng.sample, qo + qmc::light_point(k)),
                    )
                } else if k == 0 {
                    (
                        ua[dims::LIGHT_SELECT as usize],
                        [ua[dims::LIGHT_POINT as usize], ua[dims::LIGHT_POINT as usize + 1]],
                    )
                } else {
                    let u = rng.unit4(dims::extra_light(k));
                    (u[0], [u[1], u[2]])
                };
                if let Some(ls) = lights.sample_ex(scene, origin, u_sel, u_pt, no_env) {
                    if ls.wi.dot(ng) > 0.0 {
                        let (f, pdf_b) = bsdf.eval(wo, frame.to_local(ls.wi));
                        if f.max_element() > 0.0 {
                            // stop just short of the light point so the emitter itself does not occlude
                            let tmax = if ls.dist.is_finite() { ls.dist * (1.0 - 1e-4) } else { f32::INFINITY };
                            c.shadow += 1;
                            if !self.caster.occluded(&Ray::segment(origin, ls.wi, tmax)) {
                                let w = if ls.pdf == 0.0 || last { 1.0 } else { power_heuristic(nl * ls.pdf, pdf_b) };
                                l += beta * f * ls.weight * (w / nl);
                            }
                        }
                    }
                }
            }
            if let Some(ce) = cached_e {
                let k = beta * bsdf.diffuse_albedo(wo.z) * std::f32::consts::FRAC_1_PI;
                l += k * ce.e;
                if let (0, Some(offset)) = (depth, ce.offset) {
                    *deferred = Some(Deferred { k, offset });
                }
            }
            if last {
                break;
            }

            // continue the path by BSDF sampling
            let (u_lobe, u_dir) = if qmc_vertex {
                (
                    qmc::sample_1d(rng.seed, rng.index, rng.sample, qo + qmc::BSDF_LOBE),
                    qmc::sample_2d(rng.seed, rng.index, rng.sample, qo + qmc::BSDF_DIR),
                )
            } else {
                (ua[dims::BSDF_LOBE as usize], [ub[(dims::BSDF_DIR - 4) as usize], ub[(dims::BSDF_DIR - 3) as usize]])
            };
            let Some(s) = bsdf.sample(wo, u_lobe, u_dir) else { break };
            if !s.delta {
                if cached || diffuse_bounces >= self.params.max_diffuse_bounces {
                    emission_only = true;
                }
                diffuse_bounces += 1;
            }
            let wi = frame.to_world(s.wi);
            if wi.dot(ng) <= 0.0 {
                break; // shading normal sent the ray under the surface
            }
            if cached_mixture {
                // the same ray estimates the specular lobe's indirect light: f_spec·cos / pdf of the mixture
                let w_spec = if s.delta { s.weight } else { bsdf.eval_specular(wo, s.wi) / s.pdf };
                specular_beta = Some(beta * w_spec);
            }
            beta *= s.weight;
            prev_pdf = s.pdf;
            prev_delta = s.delta;
            prev_nl = nl;
            prev_no_env = no_env;
            if depth + 1 >= self.params.rr_start {
                let q = beta.max_element().min(0.95);
                // (on the stratified first vertex too: roulette is not a QMC stream)
                let u_rr = if qmc_vertex {
                    rng.at(base + dims::ROULETTE).next_f32()
                } else {
                    ub[(dims::ROULETTE - 4) as usize]
                };
                if u_rr >= q {
                    break;
                }
                beta /= q;
                if let Some(b) = specular_beta.as_mut() {
                    *b /= q;
                }
            }
            ray = Ray::new(origin, wi);
        }
        if l.is_finite() {
            (l, first_t, first_hit)
        } else {
            c.nonfinite += 1;
            *deferred = None;
            (Vec3::ZERO, first_t, first_hit)
        }
    }
}
