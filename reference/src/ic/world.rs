//! Stage `ic/world` (§3.2 "World space stage"): candidates from path-traced eye rays where interpolation is not
//! acceptable, sorted on a 3D Z-curve, grouped into clusters whose bounding box stays under a size limit, and a
//! few candidates with distinct normals taken from each cluster (the paper's Cornell-corner argument).
//!
//! Rays follow the final render's paths: jittered through the pixels, through delta and glossy bounces, to the
//! first Lambertian vertex — where the final render looks the cache up. A vertex whose lookup misses (Σw below
//! the minimum weight) becomes a candidate. (The paper keeps points "at every bounce"; our final render only ever
//! looks up at that vertex, so records elsewhere would never be used.)
use super::cache::IrradianceCache;
use super::record::IcRecord;
use crate::accel::Ray;
use crate::bsdf::Bsdf;
use crate::gbuffer::footprint;
use crate::pt::PtContext;
use crate::rng::{dims, Rng};
use crate::sampling::{offset_ray_origin, Frame};
use crate::scene::Camera;
use glam::Vec3;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub p: Vec3,
    pub n: Vec3,
    pub footprint: f32,
    /// the sample that produced it (canonical order for GPU comparisons)
    pub key: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldParams {
    /// eye paths per pixel
    pub paths_per_pixel: f32,
    /// a cluster's bounding box may not exceed this many pixel footprints (of its first point)
    pub cluster_px: f32,
    /// normals within this angle count as the same [degrees]
    pub normal_angle_deg: f32,
    /// at most this many candidates per cluster
    pub per_cluster: u32,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams { paths_per_pixel: 0.25, cluster_px: 8.0, normal_angle_deg: 30.0, per_cluster: 3 }
    }
}

/// Trace the eye paths of one pass; return the candidates in key order.
pub fn candidates(ctx: &PtContext, cache: &IrradianceCache, cam: &Camera, w: u32, h: u32, wp: &WorldParams, seed: u32, pass: u32) -> Vec<Candidate> {
    let n = ((w * h) as f32 * wp.paths_per_pixel).ceil() as u32;
    let scene = ctx.scene;
    (0..n)
        .into_par_iter()
        .filter_map(|k| {
            let mut r = Rng::new(seed ^ 0x5753_0000, k, pass);
            let pix = (r.next_f32() * (w * h) as f32) as u32 % (w * h);
            let j = r.next_2d();
            let rng = Rng::new(seed ^ 0x5753_0001, k, pass);
            let mut ray = Ray::new(cam.position, cam.direction((pix % w) as f32 + j[0], (pix / w) as f32 + j[1], w, h));
            let mut dist = 0.0f32;
            for depth in 0..ctx.params.max_depth {
                let hit = ctx.caster.closest(&ray)?;
                dist += hit.t;
                let sh = scene.surface(&ray, &hit);
                let mat = &scene.materials[sh.material as usize];
                let wo_w = -ray.dir;
                let (ng, mut ns) = if sh.ng.dot(wo_w) < 0.0 { (-sh.ng, -sh.ns) } else { (sh.ng, sh.ns) };
                if ns.dot(wo_w) <= 0.0 {
                    ns = ng;
                }
                if mat.is_lambertian() {
                    let l = cache.lookup(sh.p, ng);
                    if l.hit(&cache.params) {
                        return None;
                    }
                    return Some(Candidate { p: sh.p, n: ng, footprint: footprint(cam, h, dist, ng.dot(ray.dir)), key: k });
                }
                let frame = Frame::new(ns);
                let bsdf = Bsdf::new(scene.albedo(mat, sh.uv), mat.metallic, mat.roughness, mat.ior);
                let mut rr = rng.at(dims::bounce(depth) + dims::BSDF_LOBE);
                let (u_lobe, u) = (rr.next_f32(), rr.next_2d());
                let s = bsdf.sample(frame.to_local(wo_w), u_lobe, u)?;
                let wi = frame.to_world(s.wi);
                if wi.dot(ng) <= 0.0 {
                    return None;
                }
                ray = Ray::new(offset_ray_origin(sh.p, ng), wi);
            }
            None
        })
        .collect()
}

/// 30-bit Morton code of p within the box [lo, lo + size] (10 bits per axis).
#[inline]
pub fn morton(p: Vec3, lo: Vec3, size: f32) -> u32 {
    let q = ((p - lo) / size * 1023.0).clamp(Vec3::ZERO, Vec3::splat(1023.0));
    obvhs::ploc::morton::morton_encode_u32(q.x as u16, q.y as u16, q.z as u16)
}

#[derive(Clone, Debug, Default)]
pub struct Clusters {
    /// candidate indices in Z-curve order
    pub order: Vec<u32>,
    /// cluster start offsets into `order` (plus a final end)
    pub starts: Vec<u32>,
}

/// Sort along the Z-curve and cut into clusters whose bounding box stays within `cluster_px` footprints.
pub fn cluster(c: &[Candidate], wp: &WorldParams) -> Clusters {
    if c.is_empty() {
        return Clusters { order: vec![], starts: vec![0] };
    }
    let (lo, hi) = c.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), x| (a.min(x.p), b.max(x.p)));
    let size = (hi - lo).max_element().max(1e-12);
    let mut order: Vec<(u32, u32)> = c.iter().enumerate().map(|(i, x)| (morton(x.p, lo, size), i as u32)).collect();
    order.sort_unstable();
    let order: Vec<u32> = order.into_iter().map(|x| x.1).collect();
    let mut starts = vec![0u32];
    let (mut blo, mut bhi) = (c[order[0] as usize].p, c[order[0] as usize].p);
    let mut limit = wp.cluster_px * c[order[0] as usize].footprint;
    for (k, &i) in order.iter().enumerate().skip(1) {
        let p = c[i as usize].p;
        let (nlo, nhi) = (blo.min(p), bhi.max(p));
        if (nhi - nlo).max_element() > limit {
            starts.push(k as u32);
            blo = p;
            bhi = p;
            limit = wp.cluster_px * c[i as usize].footprint;
        } else {
            blo = nlo;
            bhi = nhi;
        }
    }
    starts.push(order.len() as u32);
    Clusters { order, starts }
}

/// From each cluster, up to `per_cluster` candidates whose normals differ pairwise by more than the angle.
pub fn select(c: &[Candidate], cl: &Clusters, wp: &WorldParams, r_min_px: f32, r_max_px: f32) -> Vec<IcRecord> {
    let cos_max = wp.normal_angle_deg.to_radians().cos();
    let mut out = Vec::new();
    for w in cl.starts.windows(2) {
        let mut taken: Vec<Vec3> = Vec::new();
        for &i in &cl.order[w[0] as usize..w[1] as usize] {
            let x = &c[i as usize];
            if taken.iter().all(|n| n.dot(x.n) < cos_max) {
                taken.push(x.n);
                out.push(IcRecord::new(x.p, x.n, r_min_px * x.footprint, r_max_px * x.footprint));
                if taken.len() as u32 >= wp.per_cluster {
                    break;
                }
            }
        }
    }
    out
}
