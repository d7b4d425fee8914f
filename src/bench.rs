//! `irrcache bench rays`: Mrays/s of each ray caster on primary and diffuse rays, and the share of the path
//! tracer's time spent outside ray queries (by recording every ray of a PT render and replaying them alone).
//! Figures come from one run, as ratios; never from timed tests.
use irrcache_reference::{
    accel::{self, CasterKind, Ray, RayCaster},
    lights::Lights,
    pt::{self, Budget, PtContext, PtParams},
    rng::Rng,
    sampling::{cosine_hemisphere, offset_ray_origin, Frame},
    scene::{Camera, Scene},
};
use rayon::prelude::*;
use std::sync::Mutex;
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct RayRates {
    pub caster: String,
    pub build_seconds: f64,
    pub primary_rays: usize,
    pub diffuse_rays: usize,
    pub primary_mrays_per_s: f64,
    pub diffuse_mrays_per_s: f64,
    pub shadow_mrays_per_s: f64,
    pub threads: usize,
}

/// Primary rays (one jittered ray per pixel) and diffuse rays (cosine-distributed from the primary hits).
pub fn ray_sets(scene: &Scene, cam: &Camera, w: u32, h: u32, reference: &dyn RayCaster) -> (Vec<Ray>, Vec<Ray>) {
    let primary: Vec<Ray> = (0..w * h)
        .map(|i| {
            let j = Rng::new(7, i, 0).next_2d();
            Ray::new(cam.position, cam.direction((i % w) as f32 + j[0], (i / w) as f32 + j[1], w, h))
        })
        .collect();
    let diffuse: Vec<Ray> = primary
        .par_iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let hit = reference.closest(r)?;
            let s = scene.surface(r, &hit);
            let n = if s.ng.dot(r.dir) > 0.0 { -s.ng } else { s.ng };
            let d = Frame::new(n).to_world(cosine_hemisphere(Rng::new(7, i as u32, 1).next_2d()));
            Some(Ray::new(offset_ray_origin(s.p, n), d))
        })
        .collect();
    (primary, diffuse)
}

fn rate(caster: &dyn RayCaster, rays: &[Ray], occlusion: bool) -> f64 {
    // best of 3: the machines are shared
    (0..3)
        .map(|_| {
            let t = Instant::now();
            let hits: usize = if occlusion {
                rays.par_iter().filter(|r| caster.occluded(r)).count()
            } else {
                rays.par_iter().filter(|r| caster.closest(r).is_some()).count()
            };
            std::hint::black_box(hits);
            rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6
        })
        .fold(0.0, f64::max)
}

pub fn ray_rates(scene: &Scene, cam: &Camera, w: u32, h: u32, kinds: &[CasterKind]) -> anyhow::Result<Vec<RayRates>> {
    let reference = accel::build(scene, CasterKind::Obvhs)?;
    let (primary, diffuse) = ray_sets(scene, cam, w, h, reference.as_ref());
    let mut out = Vec::new();
    for &k in kinds {
        let t = Instant::now();
        let c = accel::build(scene, k)?;
        let build_seconds = t.elapsed().as_secs_f64();
        out.push(RayRates {
            caster: c.name().into(),
            build_seconds,
            primary_rays: primary.len(),
            diffuse_rays: diffuse.len(),
            primary_mrays_per_s: rate(c.as_ref(), &primary, false),
            diffuse_mrays_per_s: rate(c.as_ref(), &diffuse, false),
            shadow_mrays_per_s: rate(c.as_ref(), &diffuse, true),
            threads: rayon::current_num_threads(),
        });
    }
    Ok(out)
}

/// Wraps a caster and records every query (for the replay measurement).
struct Recorder<'a> {
    inner: &'a dyn RayCaster,
    rays: Mutex<Vec<(Ray, bool)>>,
}

impl RayCaster for Recorder<'_> {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn closest(&self, ray: &Ray) -> Option<accel::Hit> {
        self.rays.lock().unwrap().push((*ray, false));
        self.inner.closest(ray)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.rays.lock().unwrap().push((*ray, true));
        self.inner.occluded(ray)
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct PtShare {
    pub caster: String,
    pub spp: u32,
    pub width: u32,
    pub height: u32,
    pub pt_seconds: f64,
    pub ray_seconds: f64,
    pub rays: usize,
    pub samples_per_second: f64,
    /// 1 − ray time / PT time: shading, sampling, bookkeeping
    pub share_outside_rays: f64,
}

/// Single-threaded PT render, then the same rays replayed alone (in the same order) through the same caster.
pub fn pt_share(scene: &Scene, cam: &Camera, w: u32, h: u32, spp: u32, kind: CasterKind) -> anyhow::Result<PtShare> {
    let caster = accel::build(scene, kind)?;
    let lights = Lights::new(scene);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let params = PtParams::default();
    let (pt_seconds, recorded) = pool.install(|| {
        let ctx = PtContext { scene, lights: &lights, caster: caster.as_ref(), params };
        // best of 3 for both timings: the machines are shared and noisy
        let pt_seconds = (0..3)
            .map(|_| {
                let t = Instant::now();
                let _ = pt::render(&ctx, cam, w, h, Budget::Spp(spp), &());
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        let rec = Recorder { inner: caster.as_ref(), rays: Mutex::new(Vec::new()) };
        let ctx = PtContext { scene, lights: &lights, caster: &rec, params };
        let _ = pt::render(&ctx, cam, w, h, Budget::Spp(spp), &());
        (pt_seconds, rec.rays.into_inner().unwrap())
    });
    let ray_seconds = (0..3)
        .map(|_| {
            let t = Instant::now();
            let mut n = 0usize;
            for (r, occ) in &recorded {
                if *occ {
                    n += caster.occluded(r) as usize;
                } else {
                    n += caster.closest(r).is_some() as usize;
                }
            }
            std::hint::black_box(n);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    Ok(PtShare {
        caster: caster.name().into(),
        spp,
        width: w,
        height: h,
        pt_seconds,
        ray_seconds,
        rays: recorded.len(),
        samples_per_second: (w * h * spp) as f64 / pt_seconds,
        share_outside_rays: 1.0 - ray_seconds / pt_seconds,
    })
}
