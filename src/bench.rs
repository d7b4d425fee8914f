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
    /// the same rays in packets of [`accel::PACKET`] (`RayCaster::closest_packet`)
    pub primary_packet_mrays_per_s: f64,
    pub diffuse_packet_mrays_per_s: f64,
    pub shadow_packet_mrays_per_s: f64,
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
    rate_with(caster, rays, occlusion, false)
}

/// Mrays/s, best of 3; with `packets`, in packets of [`accel::PACKET`] consecutive rays (camera rays of a row,
/// diffuse rays of neighbouring pixels).
fn rate_with(caster: &dyn RayCaster, rays: &[Ray], occlusion: bool, packets: bool) -> f64 {
    // best of 3: the machines are shared
    (0..3)
        .map(|_| {
            let t = Instant::now();
            let hits: usize = if packets {
                rays.par_chunks(accel::PACKET)
                    .map(|c| {
                        if occlusion {
                            let mut o = [false; accel::PACKET];
                            caster.occluded_packet(c, &mut o);
                            o.iter().filter(|&&b| b).count()
                        } else {
                            let mut o = [None; accel::PACKET];
                            caster.closest_packet(c, &mut o);
                            o.iter().filter(|h| h.is_some()).count()
                        }
                    })
                    .sum()
            } else if occlusion {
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
            primary_packet_mrays_per_s: rate_with(c.as_ref(), &primary, false, true),
            diffuse_packet_mrays_per_s: rate_with(c.as_ref(), &diffuse, false, true),
            shadow_packet_mrays_per_s: rate_with(c.as_ref(), &diffuse, true, true),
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

/// `run` on one thread with `caster` (best of 3: the machines are shared and noisy), then once more through a
/// recorder, and the recorded rays replayed alone in the same order through the same caster (best of 3): the
/// work's seconds, the rays' seconds and the number of ray queries.
fn timed_with_replay(
    caster: &dyn RayCaster,
    run: impl Fn(&dyn RayCaster) + Send + Sync,
) -> anyhow::Result<(f64, f64, usize)> {
    let best = |f: &dyn Fn()| {
        (0..3)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (work_seconds, recorded) = pool.install(|| {
        let work_seconds = best(&|| run(caster));
        let rec = Recorder { inner: caster, rays: Mutex::new(Vec::new()) };
        run(&rec);
        (work_seconds, rec.rays.into_inner().unwrap())
    });
    let ray_seconds = best(&|| {
        let n: usize = recorded
            .iter()
            .map(|(r, occ)| if *occ { caster.occluded(r) as usize } else { caster.closest(r).is_some() as usize })
            .sum();
        std::hint::black_box(n);
    });
    Ok((work_seconds, ray_seconds, recorded.len()))
}

/// Single-threaded PT render, then the same rays replayed alone (in the same order) through the same caster.
pub fn pt_share(scene: &Scene, cam: &Camera, w: u32, h: u32, spp: u32, kind: CasterKind) -> anyhow::Result<PtShare> {
    let caster = accel::build(scene, kind)?;
    let lights = Lights::new(scene);
    let params = PtParams::default();
    let (pt_seconds, ray_seconds, rays) = timed_with_replay(caster.as_ref(), |c| {
        let _ = pt::render(
            &PtContext { scene, lights: &lights, caster: c, params, cache: None },
            cam,
            w,
            h,
            Budget::Spp(spp),
            &(),
        );
    })?;
    Ok(PtShare {
        caster: caster.name().into(),
        spp,
        width: w,
        height: h,
        pt_seconds,
        ray_seconds,
        rays,
        samples_per_second: (w * h * spp) as f64 / pt_seconds,
        share_outside_rays: 1.0 - ray_seconds / pt_seconds,
    })
}

/// The record evaluation (`ic/evaluate`) measured like [`PtShare`]: records at every 8th visible
/// pixel, one round of `rays` hemisphere rays each, single-threaded; then the same rays replayed alone.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EvalShare {
    pub caster: String,
    pub records: usize,
    pub rays_per_record: u32,
    pub eval_seconds: f64,
    pub ray_seconds: f64,
    /// every ray query the evaluation cast (hemisphere rays, their paths' bounces and shadow rays)
    pub rays: usize,
    pub hemisphere_rays_per_second: f64,
    pub share_outside_rays: f64,
}

pub fn eval_share(
    scene: &Scene,
    cam: &Camera,
    w: u32,
    h: u32,
    rays: u32,
    kind: CasterKind,
) -> anyhow::Result<EvalShare> {
    use irrcache_reference::ic::evaluate::{evaluate, Content};
    let caster = accel::build(scene, kind)?;
    let lights = Lights::new(scene);
    let params = PtParams::default();
    let vis = visible_points(scene, cam, caster.as_ref(), w, h, false, 0);
    let base: Vec<IcRecord> = (0..w * h)
        .filter(|i| (i % w) % 8 == 4 && (i / w) % 8 == 4)
        .filter_map(|i| vis[i as usize].as_ref().map(|v| IcRecord::new(v.p, v.n, v.footprint, 20.0 * v.footprint)))
        .collect();
    // one round per record: the largest round is the first
    let ip = IcParams { initial_rays: rays, max_round_rays: rays, ..IcParams::default() };
    let (eval_seconds, ray_seconds, queries) = timed_with_replay(caster.as_ref(), |c| {
        let mut recs = base.clone();
        let _ = evaluate(
            &mut recs,
            0,
            &PtContext { scene, lights: &lights, caster: c, params, cache: None },
            &ip,
            Content::Indirect,
            None,
        );
    })?;
    // (the evaluation's first round: at least two sector groups, a power of two)
    let per = rays.max(2 * ip.group_rays).next_power_of_two();
    Ok(EvalShare {
        caster: caster.name().into(),
        records: base.len(),
        rays_per_record: per,
        eval_seconds,
        ray_seconds,
        rays: queries,
        hemisphere_rays_per_second: (base.len() as u64 * per as u64) as f64 / eval_seconds,
        share_outside_rays: 1.0 - ray_seconds / eval_seconds,
    })
}

// ---------------------------------------------------------------------------------------------------------
// `irrcache bench lookups`: the paper's Table 1 — time of 1M cache lookups with validity-radius clamping off vs
// on (neighbour clamping on in both), records visited per lookup, and what clamping costs in accuracy.

use irrcache_reference::ic::{IcParams, IcRecord, IrradianceCache};

#[derive(Clone, Debug, serde::Serialize)]
pub struct LookupRun {
    pub validity_clamping: bool,
    pub records: usize,
    pub octree_nodes: usize,
    pub octree_refs: usize,
    pub lookups: usize,
    pub seconds: f64,
    pub ns_per_lookup: f64,
    pub visited_per_lookup: f64,
    pub used_per_lookup: f64,
    pub hit_rate: f64,
    /// PSNR (linear, [0,1]) of the interpolated indirect radiance ρ/π·E at the pixels against direct evaluation
    pub psnr_indirect: f64,
    /// the same lookups on the GPU (timestamps), and the largest relative difference to the CPU's results
    pub gpu_ns_per_lookup: Option<f64>,
    pub gpu_max_rel_diff: Option<f64>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct LookupBench {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub record_stride: u32,
    pub runs: Vec<LookupRun>,
    pub speedup: f64,
    pub psnr_cost_db: f64,
}

struct Visible {
    p: irrcache_reference::glam::Vec3,
    n: irrcache_reference::glam::Vec3,
    albedo: irrcache_reference::glam::Vec3,
    footprint: f32,
}

fn visible_points(
    scene: &Scene,
    cam: &Camera,
    caster: &dyn RayCaster,
    w: u32,
    h: u32,
    jitter: bool,
    seed: u32,
) -> Vec<Option<Visible>> {
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            let j = if jitter { Rng::new(seed, i, 0).next_2d() } else { [0.5, 0.5] };
            let ray = Ray::new(cam.position, cam.direction((i % w) as f32 + j[0], (i / w) as f32 + j[1], w, h));
            let hit = caster.closest(&ray)?;
            let s = scene.surface(&ray, &hit);
            let n = if s.ng.dot(ray.dir) > 0.0 { -s.ng } else { s.ng };
            let m = &scene.materials[s.material as usize];
            let fp = irrcache_reference::gbuffer::footprint(cam, h, hit.t, n.dot(ray.dir));
            Some(Visible { p: s.p, n, albedo: scene.albedo(m, &s), footprint: fp })
        })
        .collect()
}

/// The lookup benchmark's settings (`bench lookups`' flags; the audit's Table 1).
#[derive(Clone, Copy, Debug)]
pub struct LookupSetup {
    pub width: u32,
    pub height: u32,
    /// a record at every `stride`-th pixel
    pub stride: u32,
    /// lookups at this many jittered visible points
    pub lookups: usize,
    /// each record's hemisphere rays
    pub rays: u32,
    pub caster: CasterKind,
}

/// Records at every `stride`-th pixel (a dense batch, inserted at once), lookups at `lookups` jittered visible
/// points, both caches built from the same evaluated records; with `gpu`, the lookups also run there.
pub fn lookups(
    scene: &Scene,
    cam: &Camera,
    setup: &LookupSetup,
    gpu: Option<&irrcache_gpu::GpuContext>,
) -> anyhow::Result<LookupBench> {
    let LookupSetup { width: w, height: h, stride, lookups, rays, caster: kind } = *setup;
    let caster = accel::build(scene, kind)?;
    let lights = Lights::new(scene);
    let ctx = PtContext { scene, lights: &lights, caster: caster.as_ref(), params: PtParams::default(), cache: None };
    let vis = visible_points(scene, cam, caster.as_ref(), w, h, false, 0);
    let mut batch = Vec::new();
    for y in (0..h).step_by(stride as usize) {
        for x in (0..w).step_by(stride as usize) {
            if let Some(v) = &vis[(y * w + x) as usize] {
                batch.push(IcRecord::new(v.p, v.n, 1.5 * v.footprint, 10.0 * v.footprint * stride as f32));
            }
        }
    }
    // the paper's Table 1 setting: neighbour clamping on in both
    let base = IcParams {
        initial_rays: rays,
        max_round_rays: rays,
        accuracy: 0.0,
        neighbour_clamping: true,
        ..IcParams::default()
    };
    irrcache_reference::ic::evaluate::evaluate(
        &mut batch,
        0,
        &ctx,
        &base,
        irrcache_reference::ic::evaluate::Content::Indirect,
        None,
    );
    // the reference: direct evaluation at every pixel centre (4× the record rays)
    let mut direct: Vec<IcRecord> = vis.iter().flatten().map(|v| IcRecord::new(v.p, v.n, 0.0, f32::INFINITY)).collect();
    let ref_params = IcParams {
        initial_rays: 4 * rays,
        max_round_rays: 4 * rays,
        accuracy: 0.0,
        gradients: false,
        ..IcParams::default()
    };
    irrcache_reference::ic::evaluate::evaluate(
        &mut direct,
        1 << 30,
        &ctx,
        &ref_params,
        irrcache_reference::ic::evaluate::Content::Indirect,
        None,
    );
    let mut queries = Vec::with_capacity(lookups);
    let mut s = 0u32;
    while queries.len() < lookups {
        let pts = visible_points(scene, cam, caster.as_ref(), w, h, true, 100 + s);
        queries.extend(pts.into_iter().flatten().map(|v| (v.p, v.n)));
        s += 1;
        if s > 1000 {
            break;
        }
    }
    queries.truncate(lookups);
    let mut runs = Vec::new();
    for vc in [false, true] {
        let mut cache = IrradianceCache::new(IcParams { validity_clamping: vc, ..base });
        cache.insert_evaluated(batch.clone());
        let t = std::time::Instant::now();
        let res: Vec<(u32, u32, bool)> = queries
            .par_iter()
            .map(|(p, n)| {
                let l = cache.lookup(*p, *n);
                (l.visited, l.used, l.hit(&cache.params))
            })
            .collect();
        let seconds = t.elapsed().as_secs_f64();
        let n = res.len().max(1) as f64;
        let (mut gpu_ns, mut gpu_diff) = (None, None);
        if let Some(g) = gpu {
            let gc = irrcache_gpu::stages::GpuCache::upload(g, Some(&cache))?;
            let (out, secs) = irrcache_gpu::stages::ic_lookups(g, &gc, &queries, 3)?;
            gpu_ns = Some(secs * 1e9 / n);
            let mut worst = 0.0f64;
            for ((p, nn), o) in queries.iter().zip(&out).step_by(17) {
                let c = cache.lookup(*p, *nn);
                let d = ((c.e - irrcache_reference::glam::Vec3::new(o[0], o[1], o[2])).abs().max_element()
                    / c.e.max_element().max(1e-3)) as f64;
                worst = worst.max(d.max(((c.wsum - o[3]).abs() / c.wsum.max(1e-3)) as f64));
            }
            gpu_diff = Some(worst);
        }
        // accuracy: interpolated vs direct indirect radiance at the pixel centres
        let mut a = irrcache_reference::image::Image::new(w, h);
        let mut b = irrcache_reference::image::Image::new(w, h);
        let mut k = 0;
        for (i, v) in vis.iter().enumerate() {
            if let Some(v) = v {
                let l = cache.lookup(v.p, v.n);
                let f = v.albedo / std::f32::consts::PI;
                a.data[i] = f * l.e;
                b.data[i] = f * direct[k].irradiance();
                k += 1;
            }
        }
        runs.push(LookupRun {
            validity_clamping: vc,
            records: cache.records.len(),
            octree_nodes: cache.octree.nodes.len(),
            octree_refs: cache.octree.refs.len(),
            lookups: res.len(),
            seconds,
            ns_per_lookup: seconds * 1e9 / n,
            visited_per_lookup: res.iter().map(|r| r.0 as f64).sum::<f64>() / n,
            used_per_lookup: res.iter().map(|r| r.1 as f64).sum::<f64>() / n,
            hit_rate: res.iter().filter(|r| r.2).count() as f64 / n,
            psnr_indirect: irrcache_reference::metrics::psnr_linear(&a, &b),
            gpu_ns_per_lookup: gpu_ns,
            gpu_max_rel_diff: gpu_diff,
        });
    }
    Ok(LookupBench {
        scene: scene.name.clone(),
        width: w,
        height: h,
        record_stride: stride,
        speedup: runs[0].seconds / runs[1].seconds,
        psnr_cost_db: runs[0].psnr_indirect - runs[1].psnr_indirect,
        runs,
    })
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct GpuRates {
    pub device: String,
    pub trusted_shaders: bool,
    pub primary_rays: usize,
    pub diffuse_rays: usize,
    pub primary_mrays_per_s: f64,
    pub diffuse_mrays_per_s: f64,
    pub shadow_mrays_per_s: f64,
    pub pt_width: u32,
    pub pt_height: u32,
    pub pt_spp: u32,
    pub pt_samples_per_s: f64,
    pub pt_mrays_per_s: f64,
}

/// The same ray sets through the GPU (timestamp queries, best of 3 dispatches), and a GPU PT run.
pub fn gpu_rates(
    ctx: &irrcache_gpu::GpuContext,
    scene: &Scene,
    cam: &Camera,
    w: u32,
    h: u32,
    pt_spp: u32,
) -> anyhow::Result<GpuRates> {
    use irrcache_gpu::stages::{self, Query};
    let gs = irrcache_gpu::GpuScene::upload(ctx, scene)?;
    let reference = accel::build(scene, CasterKind::Obvhs)?;
    let (primary, diffuse) = ray_sets(scene, cam, w, h, reference.as_ref());
    let p = stages::ray_rate(ctx, &gs, &primary, Query::Closest, 3)?;
    let d = stages::ray_rate(ctx, &gs, &diffuse, Query::Closest, 3)?;
    let s = stages::ray_rate(ctx, &gs, &diffuse, Query::Occluded, 3)?;
    let pt = stages::pt(ctx, &gs, irrcache_reference::ic::View::new(cam, w, h), &PtParams::default(), pt_spp, None)?;
    Ok(GpuRates {
        device: ctx.describe(),
        trusted_shaders: ctx.trusted,
        primary_rays: primary.len(),
        diffuse_rays: diffuse.len(),
        primary_mrays_per_s: primary.len() as f64 / p / 1e6,
        diffuse_mrays_per_s: diffuse.len() as f64 / d / 1e6,
        shadow_mrays_per_s: diffuse.len() as f64 / s / 1e6,
        pt_width: w,
        pt_height: h,
        pt_spp: pt.stats.spp,
        pt_samples_per_s: pt.stats.samples_per_second,
        pt_mrays_per_s: pt.stats.rays_per_second / 1e6,
    })
}
