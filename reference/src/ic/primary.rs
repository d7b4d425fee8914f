//! Stage `ic/primary`: screen-space irradiance for primary hits (the paper's §3.9: "screen space IC should be used
//! for primary visible points"). Before the IC final render, the cache is interpolated once per pixel at the
//! pixel centre's primary hit, with the translational gradient of the interpolated E. A camera sample whose
//! primary hit lies on the same surface (same triangle, or the same plane, within two pixel footprints) reuses it,
//! extrapolated by the gradient over its sub-pixel offset; only samples that leave that surface (edges,
//! silhouettes, glossy continuations) walk the octree. Without it the final render made one octree lookup per
//! sample (~100 records visited each), which cost more than the whole direct-lighting path tracer.
use super::cache::IrradianceCache;
use super::View;
use crate::accel::Ray;
use crate::bsdf::Bsdf;
use crate::gbuffer::footprint;
use crate::pt::{Budget, Cached, Counters, FinalLookup, Progress, PtContext, RenderOutput, Sums, Window};
use crate::scene::Camera;
use glam::Vec3;
use rayon::prelude::*;

/// A reuse needs the sample's geometric normal within ~0.8° of the pixel's (cos ≥ this).
pub const SAME_NORMAL_COS: f32 = 0.9999;
/// ... its hit within this many footprints of the pixel's hit ...
pub const MAX_OFFSET_FOOTPRINTS: f32 = 2.0;
/// ... and, on another triangle, within this fraction of a footprint of the pixel's plane.
pub const PLANE_FOOTPRINTS: f32 = 0.01;

/// The IC final render's settings ([`FinalCache`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FinalParams {
    /// reuse the pixel's interpolation for camera samples on its surface (`final_render.primary=false` turns it off)
    pub primary: bool,
    /// light samples at a cached vertex (`final_render.light_samples`); one where NEE there can pick only one delta light
    /// (`Lights::cached_light_samples`: all would be the same shadow ray). 2, not the paper's 4: at equal
    /// final-render time 2 beat 4 by ~0.2 dB on the Cornell box (256², 16–32 spp) and ~0.25 dB on Sibenik (512 px,
    /// 48–96 spp), and 1 was no better than 2 (BENCHMARKS.md, "Ablation")
    pub light_samples: u32,
}

impl Default for FinalParams {
    fn default() -> Self {
        FinalParams { primary: true, light_samples: 2 }
    }
}

/// What the IC final render reads besides the cache; the path tracer reads it as a [`FinalLookup`].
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

impl FinalLookup for FinalCache<'_> {
    fn gather(&self) -> u32 {
        self.cache.params.gather
    }
    fn holds_environment(&self) -> bool {
        self.cache.params.cache_environment
    }
    fn light_samples(&self) -> u32 {
        self.light_samples
    }
    /// The pixel's own interpolation where the primary hit is on its surface, else an octree lookup.
    fn irradiance(&self, pixel: Option<u32>, prim: u32, p: Vec3, ng: Vec3, c: &mut Counters) -> Option<Cached> {
        let reuse = match (pixel, self.primary) {
            (Some(px), Some(pr)) => {
                let i = match self.window {
                    Some((w, fw)) => w.local(px, fw),
                    None => Some(px as usize),
                };
                i.and_then(|i| pr.get(i)).and_then(|pi| pi.reuse_linear(prim, p, ng))
            }
            _ => None,
        };
        if let Some(r) = reuse {
            c.reused += 1;
            return Some(r);
        }
        c.lookups += 1;
        let lk = self.cache.lookup(p, ng);
        if lk.hit(&self.cache.params) {
            Some(Cached { e: lk.e, offset: None })
        } else {
            c.misses += 1;
            None
        }
    }
}

/// One per pixel; twin of `PrimaryIrradiance` in shaders/lib/types.wgsl. 96 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable, serde::Serialize)]
pub struct PrimaryIrradiance {
    /// the pixel centre's primary hit
    pub pos: [f32; 3],
    pub prim: u32,
    /// its geometric normal, facing the camera (what the final render looks the cache up with)
    pub normal: [f32; 3],
    /// world units per pixel there (`gbuffer::footprint`)
    pub footprint: f32,
    /// the interpolated indirect irradiance
    pub e: [f32; 3],
    /// 1 when the hit is Lambertian and the lookup hit the cache (Σw ≥ min_weight); 0: every sample looks up
    pub valid: u32,
    /// ∂E/∂x of the R, G, B channels (xyz; w unused)
    pub grad: [[f32; 4]; 3],
}
const _: () = assert!(std::mem::size_of::<PrimaryIrradiance>() == 96);

impl PrimaryIrradiance {
    #[inline]
    pub fn p(&self) -> Vec3 {
        Vec3::from(self.pos)
    }
    #[inline]
    pub fn n(&self) -> Vec3 {
        Vec3::from(self.normal)
    }

    /// The irradiance for a camera sample whose primary hit is (`prim`, `p`, geometric normal `ng` facing the
    /// camera), or None when that hit is not on this pixel's surface (the sample looks the cache up itself).
    #[inline]
    pub fn reuse(&self, prim: u32, p: Vec3, ng: Vec3) -> Option<Vec3> {
        self.reuse_linear(prim, p, ng).map(|c| c.e)
    }

    /// [`PrimaryIrradiance::reuse`], with the sample's offset from the pixel's hit where no channel was clamped
    /// at 0 (then the value is linear in this pixel's (E, ∇E): `ic::progressive` recomposes it).
    #[inline]
    pub fn reuse_linear(&self, prim: u32, p: Vec3, ng: Vec3) -> Option<Cached> {
        if self.valid == 0 {
            return None;
        }
        let d = p - self.p();
        let n0 = self.n();
        let fp = self.footprint;
        let lim = MAX_OFFSET_FOOTPRINTS * fp;
        if d.length_squared() > lim * lim || ng.dot(n0) < SAME_NORMAL_COS {
            return None;
        }
        if prim != self.prim && d.dot(n0).abs() > PLANE_FOOTPRINTS * fp {
            return None;
        }
        let e = self.extrapolate(d);
        Some(Cached { e: e.max(Vec3::ZERO), offset: (e.min_element() >= 0.0).then_some(d) })
    }

    /// E + d·∇E, per channel (unclamped).
    #[inline]
    pub fn extrapolate(&self, d: Vec3) -> Vec3 {
        let g = |k: usize| Vec3::new(self.grad[k][0], self.grad[k][1], self.grad[k][2]);
        Vec3::new(self.e[0] + d.dot(g(0)), self.e[1] + d.dot(g(1)), self.e[2] + d.dot(g(2)))
    }
}

/// The cache at every pixel centre's primary hit (rayon over pixels; one camera ray and one lookup each).
pub fn primary_irradiance(
    ctx: &PtContext,
    cache: &IrradianceCache,
    cam: &Camera,
    w: u32,
    h: u32,
) -> Vec<PrimaryIrradiance> {
    primary_irradiance_window(ctx, cache, cam, w, h, Window::full(w, h))
}

/// [`primary_irradiance`] over a window of the frame (window-sized output).
pub fn primary_irradiance_window(
    ctx: &PtContext,
    cache: &IrradianceCache,
    cam: &Camera,
    w: u32,
    h: u32,
    win: Window,
) -> Vec<PrimaryIrradiance> {
    let scene = ctx.scene;
    let ww = win.width();
    let raster = cam.raster(w, h);
    (0..ww * win.height())
        .into_par_iter()
        .map(|i| {
            let (x, y) = (win.x0 + i % ww, win.y0 + i / ww);
            let ray = Ray::new(cam.position, raster.direction(x as f32 + 0.5, y as f32 + 0.5));
            let Some(hit) = ctx.caster.closest(&ray) else { return PrimaryIrradiance::default() };
            let sh = scene.surface(&ray, &hit);
            let mat = &scene.materials[sh.material as usize];
            // the facing rule of PtContext::trace
            let ng = if sh.ng.dot(-ray.dir) < 0.0 { -sh.ng } else { sh.ng };
            let bsdf = Bsdf::new(scene.albedo(mat, &sh), mat.metallic, mat.roughness, mat.ior);
            let mut out = PrimaryIrradiance {
                pos: sh.p.to_array(),
                prim: hit.prim,
                normal: ng.to_array(),
                footprint: footprint(cam, h, hit.t, ng.dot(ray.dir)),
                ..Default::default()
            };
            if bsdf.has_diffuse() {
                let (lk, g) = cache.lookup_with_gradient(sh.p, ng);
                if lk.hit(&cache.params) {
                    out.e = lk.e.to_array();
                    out.valid = 1;
                    out.grad = [g[0].extend(0.0).to_array(), g[1].extend(0.0).to_array(), g[2].extend(0.0).to_array()];
                }
            }
            out
        })
        .collect()
}

/// The IC final render on the CPU (§3.3): `ic/primary` (when `fp.primary`), then the path tracer reading the
/// cache; the primary stage's time is counted in `stats.seconds_render`.
pub fn final_render(
    ctx: &PtContext,
    cache: &IrradianceCache,
    fp: FinalParams,
    view: View,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    final_render_window(ctx, cache, fp, view, Window::full(view.width, view.height), budget, progress)
}

/// [`final_render`] over a window of the frame: the same pixels, sample for sample (`render --crop`).
pub fn final_render_window(
    ctx: &PtContext,
    cache: &IrradianceCache,
    fp: FinalParams,
    view: View,
    win: Window,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    let (cam, w, h) = (view.cam, view.width, view.height);
    let t = std::time::Instant::now();
    // (a final gather reads the cache at no primary hit)
    let use_primary = fp.primary && cache.params.gather == 0;
    let primary = if use_primary { primary_irradiance_window(ctx, cache, cam, w, h, win) } else { vec![] };
    let seconds_primary = t.elapsed().as_secs_f64();
    let fc = FinalCache {
        cache,
        primary: use_primary.then_some(&primary[..]),
        light_samples: ctx.lights.cached_light_samples(fp.light_samples, cache.params.cache_environment),
        window: (win != Window::full(w, h)).then_some((win, w)),
    };
    let mut out = crate::pt::render_window(&PtContext { cache: Some(&fc), ..*ctx }, cam, w, h, win, budget, progress);
    out.stats.seconds_render += seconds_primary;
    out.stats.seconds_primary = seconds_primary;
    out
}

/// Samples [s0, s1) of the IC final render over the whole frame added to `sums`, camera samples reusing the
/// interpolations `primary` (empty: every cached vertex walks the octree): one pass of the progressive render
/// (`ic::progressive`).
pub fn final_pass(
    ctx: &PtContext,
    cache: &IrradianceCache,
    fp: FinalParams,
    cam: &Camera,
    primary: &[PrimaryIrradiance],
    sums: &mut Sums,
    (s0, s1): (u32, u32),
) {
    let fc = FinalCache {
        cache,
        primary: (!primary.is_empty()).then_some(primary),
        light_samples: ctx.lights.cached_light_samples(fp.light_samples, cache.params.cache_environment),
        window: None,
    };
    sums.add_pass(&PtContext { cache: Some(&fc), ..*ctx }, cam, s0, s1);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn px() -> PrimaryIrradiance {
        PrimaryIrradiance {
            pos: [0.0; 3],
            prim: 7,
            normal: [0.0, 0.0, 1.0],
            footprint: 0.01,
            e: [1.0, 2.0, 3.0],
            valid: 1,
            grad: [[10.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]],
        }
    }

    #[test]
    fn reuse_extrapolates_on_the_same_surface_only() {
        let p = px();
        let n = Vec3::Z;
        // same triangle, half a footprint away: extrapolated by the gradient
        let e = p.reuse(7, Vec3::new(0.005, 0.0, 0.0), n).unwrap();
        assert!((e.x - 1.05).abs() < 1e-6 && e.y == 2.0 && e.z == 3.0, "{e}");
        // another triangle in the same plane: reused
        assert!(p.reuse(8, Vec3::new(0.0, 0.01, 0.0), n).is_some());
        // another triangle off the plane, another normal, too far, or an invalid pixel: looked up
        assert!(p.reuse(8, Vec3::new(0.0, 0.0, 0.001), n).is_none());
        assert!(p.reuse(7, Vec3::ZERO, Vec3::new(0.0, 0.1, 1.0).normalize()).is_none());
        assert!(p.reuse(7, Vec3::new(0.03, 0.0, 0.0), n).is_none());
        assert!(PrimaryIrradiance { valid: 0, ..p }.reuse(7, Vec3::ZERO, n).is_none());
        // never negative
        let steep = PrimaryIrradiance { grad: [[100.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]], ..p };
        assert_eq!(steep.reuse(7, Vec3::new(-0.015, 0.0, 0.0), n).unwrap().x, 0.0);
    }
}
