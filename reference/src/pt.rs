//! Stage `pt`: the reference path tracer (the oracle every later claim is measured against).
//!
//! Unidirectional path tracing with next-event estimation (area lights by power then by area, suns, point lights,
//! the constant environment) combined with BSDF sampling by the power heuristic, Russian roulette from
//! `rr_start` on. Bounce limits: light reaches the camera after at most the primary hit plus
//! `max_diffuse_bounces` non-delta scattering events (default 2 = Mitsuba's `max_depth` 4 for diffuse scenes);
//! delta (mirror) bounces only count against `max_depth`. Every random number comes from the counter-based
//! stream keyed by (seed, pixel, sample, dimension) with a fixed dimension layout (`rng::dims`), so an image is
//! bit-identical at any thread count, and the GPU twin draws the same numbers.
use crate::accel::{Ray, RayCaster};
use crate::bsdf::Bsdf;
use crate::ic::primary::PrimaryIrradiance;
use crate::ic::IrradianceCache;
use crate::image::Image;
use crate::lights::Lights;
use crate::rng::{dims, qmc, Rng};
use crate::sampling::{offset_ray_origin, power_heuristic, Frame};
use crate::scene::{Camera, Scene};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::time::Instant;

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

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Budget {
    /// exactly N samples per pixel
    Spp(u32),
    /// progressive passes over the image until the time is spent (or max_spp reached)
    Time { seconds: f64, max_spp: u32 },
    /// per pixel: stop once the relative standard error of the luminance mean is below `accuracy`
    Accuracy { accuracy: f32, min_spp: u32, max_spp: u32 },
}

/// Receives progress (the CLI wraps an indicatif bar); `()` ignores it.
pub trait Progress: Sync {
    fn start(&self, _total: u64, _what: &str) {}
    fn advance(&self, _n: u64) {}
    fn finish(&self) {}
    /// A long job of several stages (the audit): step `done` of `total` is starting, named `what`.
    fn step(&self, _done: u64, _total: u64, _what: &str) {}
}
impl Progress for () {}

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
    pub cache: Option<FinalCache<'a>>,
}

/// What the IC final render reads besides the cache.
#[derive(Clone, Copy)]
pub struct FinalCache<'a> {
    pub cache: &'a IrradianceCache,
    /// `ic/primary`: per pixel, the cache at the pixel centre's primary hit, reused by camera samples on that
    /// surface (None: every cached vertex walks the octree)
    pub primary: Option<&'a [PrimaryIrradiance]>,
    /// light samples (shadow rays) at a cached vertex, combined with its BSDF ray by multi-sample MIS (the paper
    /// casts 4 with one area light): the cache removed the indirect noise there, so direct light is what is left
    pub light_samples: u32,
    /// `primary` covers this window of a frame this wide (`render --crop`); None: the whole frame
    pub window: Option<(Window, u32)>,
}

impl<'a> FinalCache<'a> {
    /// One lookup per cached vertex and one light sample: the plain final render.
    pub fn plain(cache: &'a IrradianceCache) -> FinalCache<'a> {
        FinalCache { cache, primary: None, light_samples: 1, window: None }
    }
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
        self.trace(ray, rng, c, PathStart { nee_only_last: self.final_nee_only_last(), ..PathStart::camera(rng.index) })
            .0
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
        let (l, t, _) = self.trace_impl::<false>(ray, rng, c, start);
        (l, t)
    }

    /// The same, with the first hit as `ic/reuse` needs it (None on a miss).
    pub fn trace_first(&self, ray: Ray, rng: Rng, c: &mut Counters, start: PathStart) -> (Vec3, f32, Option<FirstHit>) {
        self.trace_impl::<true>(ray, rng, c, start)
    }

    /// (FIRST: keep the first hit; the plain `trace` compiles without it)
    #[inline(always)]
    fn trace_impl<const FIRST: bool>(
        &self,
        mut ray: Ray,
        rng: Rng,
        c: &mut Counters,
        start: PathStart,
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
            let bsdf = Bsdf::new(scene.albedo(mat, sh.uv), mat.metallic, mat.roughness, mat.ior);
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
                if diffuse_bounces == fc.cache.params.gather && bsdf.has_diffuse() {
                    let reuse = match (depth, start.pixel, fc.primary) {
                        (0, Some(px), Some(pr)) => {
                            let i = match fc.window {
                                Some((w, fw)) => w.local(px, fw),
                                None => Some(px as usize),
                            };
                            i.and_then(|i| pr.get(i)).and_then(|pi| pi.reuse(hit.prim, sh.p, ng))
                        }
                        _ => None,
                    };
                    if let Some(e) = reuse {
                        c.reused += 1;
                        cached_e = Some(e);
                    } else {
                        c.lookups += 1;
                        let lk = fc.cache.lookup(sh.p, ng);
                        if lk.hit(&fc.cache.params) {
                            cached_e = Some(lk.e);
                        } else {
                            c.misses += 1;
                        }
                    }
                    if cached_e.is_some() {
                        n_light = fc.light_samples.max(1);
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
            let no_env = cached_e.is_some() && self.cache.is_some_and(|fc| fc.cache.params.cache_environment);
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
            if let Some(e) = cached_e {
                l += beta * bsdf.diffuse_albedo(wo.z) * std::f32::consts::FRAC_1_PI * e;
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
            (Vec3::ZERO, first_t, first_hit)
        }
    }
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PtStats {
    pub width: u32,
    pub height: u32,
    pub rays_closest: u64,
    pub rays_shadow: u64,
    pub rays_total: u64,
    pub seconds_render: f64,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    pub spp_mean: f64,
    pub spp_min: u32,
    pub spp_max: u32,
    pub nonfinite_samples: u64,
    pub threads: usize,
    pub ic_lookups: u64,
    pub ic_misses: u64,
    /// cached vertices served by the pixel's `ic/primary` interpolation
    pub ic_reused: u64,
    /// the IC final render's `ic/primary` stage, included in `seconds_render`
    pub seconds_primary: f64,
}

pub struct RenderOutput {
    pub image: Image,
    /// per-pixel variance of the mean estimate (per channel): the Z-test's denominator
    pub variance: Image,
    pub spp: Vec<u32>,
    pub stats: PtStats,
}

#[derive(Clone, Copy, Default)]
struct Accum {
    sum: DVec3,
    sum2: DVec3,
    n: u32,
}

const TILE: u32 = 16;

/// A pixel window of a frame, x0 <= x < x1, y0 <= y < y1 (`render --crop`). Its pixels keep their frame index
/// in the random streams, so a window renders the same pixels, sample for sample, as the whole frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    pub fn full(width: u32, height: u32) -> Window {
        Window { x0: 0, y0: 0, x1: width, y1: height }
    }
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    /// Non-empty and inside a `width` × `height` frame.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height
    }
    /// The index, in a window-sized buffer, of frame pixel `pix` of a frame `frame_width` wide (None outside).
    pub fn local(&self, pix: u32, frame_width: u32) -> Option<usize> {
        let (x, y) = (pix % frame_width, pix / frame_width);
        (x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1)
            .then(|| ((y - self.y0) * self.width() + (x - self.x0)) as usize)
    }
}

/// Render an image with the given budget. Work is split in 16×16 tiles over rayon; every pixel's samples are
/// summed in sample order, so the result does not depend on the thread count.
pub fn render(
    ctx: &PtContext,
    camera: &Camera,
    width: u32,
    height: u32,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    render_window(ctx, camera, width, height, Window::full(width, height), budget, progress)
}

/// [`render`] restricted to a window of the `width` × `height` frame: the output images are the window's size.
pub fn render_window(
    ctx: &PtContext,
    camera: &Camera,
    width: u32,
    height: u32,
    win: Window,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    assert!(win.fits(width, height), "window {win:?} outside the {width}x{height} frame");
    let t0 = Instant::now();
    let (ww, wh) = (win.width(), win.height());
    let mut acc = vec![Accum::default(); (ww * wh) as usize];
    // tiles on the frame's 16-pixel grid (clipped to the window), so a tile's work is the same in any crop
    let tiles: Vec<(u32, u32)> = (win.y0 / TILE..win.y1.div_ceil(TILE))
        .flat_map(|ty| (win.x0 / TILE..win.x1.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .collect();
    let mut counters = Counters::default();
    let seed = ctx.params.seed;
    let raster = camera.raster(width, height);

    // one tile for samples [s0, s1) of each pixel (or adaptively); returns the tile's accumulators
    let run_tile =
        |&(x0, y0): &(u32, u32), s0: u32, s1: u32, adaptive: Option<(f32, u32)>| -> (Vec<(u32, Accum)>, Counters) {
            let mut c = Counters::default();
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            for y in y0.max(win.y0)..(y0 + TILE).min(win.y1) {
                for x in x0.max(win.x0)..(x0 + TILE).min(win.x1) {
                    let pix = y * width + x;
                    let mut a = Accum::default();
                    let mut s = s0;
                    loop {
                        let j = if ctx.params.stratified {
                            qmc::sample_2d(seed, pix, s, qmc::JITTER)
                        } else {
                            Rng::new(seed, pix, s).at(dims::PIXEL_JITTER).next_2d()
                        };
                        let dir = raster.direction(x as f32 + j[0], y as f32 + j[1]);
                        let li = ctx.radiance(Ray::new(camera.position, dir), Rng::new(seed, pix, s), &mut c);
                        let d = li.as_dvec3();
                        a.sum += d;
                        a.sum2 += d * d;
                        a.n += 1;
                        s += 1;
                        // (a SIGINT asked for the image so far: every pixel keeps at least this one sample)
                        if s >= s1 || crate::files::interrupted() {
                            break;
                        }
                        if let Some((accuracy, min_spp)) = adaptive {
                            if a.n >= min_spp && a.n % 8 == 0 && converged(&a, accuracy) {
                                break;
                            }
                        }
                    }
                    out.push(((y - win.y0) * ww + (x - win.x0), a));
                }
            }
            (out, c)
        };
    let mut merge = |results: Vec<(Vec<(u32, Accum)>, Counters)>, acc: &mut Vec<Accum>| {
        for (px, c) in results {
            counters += c;
            for (p, a) in px {
                let t = &mut acc[p as usize];
                t.sum += a.sum;
                t.sum2 += a.sum2;
                t.n += a.n;
            }
        }
    };

    // the IC final render is this loop reading the cache: named as such in progress lines
    let name = if ctx.cache.is_some() { "ic final render" } else { "pt" };
    match budget {
        Budget::Spp(n) => {
            progress.start(tiles.len() as u64, name);
            let res: Vec<_> = tiles
                .par_iter()
                .map(|t| {
                    let r = run_tile(t, 0, n.max(1), None);
                    progress.advance(1);
                    r
                })
                .collect();
            merge(res, &mut acc);
        }
        Budget::Accuracy { accuracy, min_spp, max_spp } => {
            progress.start(tiles.len() as u64, &format!("{name} (adaptive)"));
            let res: Vec<_> = tiles
                .par_iter()
                .map(|t| {
                    let r = run_tile(t, 0, max_spp.max(1), Some((accuracy, min_spp.max(2))));
                    progress.advance(1);
                    r
                })
                .collect();
            merge(res, &mut acc);
        }
        Budget::Time { seconds, max_spp } => {
            progress.start((seconds * 1000.0) as u64, &format!("{name} (time)"));
            let mut s = 0u32;
            let mut k = 1u32;
            loop {
                let tp = Instant::now();
                let s1 = (s + k).min(max_spp.max(1));
                let res: Vec<_> = tiles.par_iter().map(|t| run_tile(t, s, s1, None)).collect();
                merge(res, &mut acc);
                s = s1;
                let pass = tp.elapsed().as_secs_f64();
                let el = t0.elapsed().as_secs_f64();
                progress.advance(
                    ((el * 1000.0) as u64).min((seconds * 1000.0) as u64).saturating_sub(((el - pass) * 1000.0) as u64),
                );
                if s >= max_spp || el + pass * 0.5 >= seconds || crate::files::interrupted() {
                    break;
                }
                if pass < 0.1 {
                    k *= 2;
                }
            }
        }
    }
    progress.finish();
    let secs = t0.elapsed().as_secs_f64();
    let mut image = Image::new(ww, wh);
    let mut variance = Image::new(ww, wh);
    let mut spp = Vec::with_capacity(acc.len());
    for (i, a) in acc.iter().enumerate() {
        let n = a.n.max(1) as f64;
        let mean = a.sum / n;
        let var = if a.n > 1 { (a.sum2 / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0)) / n } else { DVec3::ZERO };
        image.data[i] = mean.as_vec3();
        variance.data[i] = var.as_vec3();
        spp.push(a.n);
    }
    let total_spp: u64 = spp.iter().map(|&n| n as u64).sum();
    let rays = counters.closest + counters.shadow;
    let stats = PtStats {
        width: ww,
        height: wh,
        rays_closest: counters.closest,
        rays_shadow: counters.shadow,
        rays_total: rays,
        seconds_render: secs,
        rays_per_second: rays as f64 / secs.max(1e-9),
        samples_per_second: total_spp as f64 / secs.max(1e-9),
        spp_mean: total_spp as f64 / spp.len().max(1) as f64,
        spp_min: spp.iter().copied().min().unwrap_or(0),
        spp_max: spp.iter().copied().max().unwrap_or(0),
        nonfinite_samples: counters.nonfinite,
        threads: rayon::current_num_threads(),
        ic_lookups: counters.lookups,
        ic_misses: counters.misses,
        ic_reused: counters.reused,
        seconds_primary: 0.0,
    };
    RenderOutput { image, variance, spp, stats }
}

/// Relative standard error of the luminance mean below `accuracy` (black pixels: absolute floor 1e-3).
fn converged(a: &Accum, accuracy: f32) -> bool {
    let n = a.n as f64;
    let lum = |v: DVec3| 0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z;
    // luminance is linear, so its second moment needs the cross terms; bound it by the channel variances
    let mean = a.sum / n;
    let var = (a.sum2 / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0));
    let var_l = lum(var.map(f64::sqrt)).powi(2);
    let se = (var_l / n).sqrt();
    se <= accuracy as f64 * lum(mean).max(1e-3)
}
