//! Stage `ic/world` (§3.2 "World space stage"): candidates from path-traced eye rays where interpolation is not
//! acceptable, sorted on a 3D Z-curve, grouped into clusters whose bounding box stays under a size limit, and a
//! few candidates with distinct normals taken from each cluster (the paper's Cornell-corner argument).
//!
//! Rays follow the final render's paths: jittered through the pixels, through delta bounces, to the first vertex
//! with a diffuse lobe — where the final render looks the cache up (a path whose BSDF sample is not a delta
//! lobe before that vertex never looks it up, so it gives no candidate). A vertex whose lookup misses (Σw below
//! the minimum weight) becomes a candidate. (The paper keeps points "at every bounce"; our final render only ever
//! looks up at that vertex, so records elsewhere would never be used.) A final gather (`IcParams::gather`) looks the
//! cache up `gather` diffuse bounces later: the eye paths then take those bounces (BSDF-sampled, as the final
//! render does) and the candidates are where the gathered vertices miss — the surfaces the gather rays reach,
//! which the screen-space passes never see.
use super::cache::IrradianceCache;
pub use super::morton::{morton, morton_frame_of};
use super::record::IcRecord;
use crate::accel::Ray;
use crate::bsdf::Bsdf;
use crate::gbuffer::footprint;
use crate::pt::PtContext;
use crate::rng::{dims, Rng};
use crate::sampling::{offset_ray_origin, Frame};
use glam::Vec3;
use rayon::prelude::*;

/// A world-space candidate: a path vertex whose lookup missed. 32 bytes, the WGSL twin's layout (the GPU stage
/// appends these with an atomic counter).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable, serde::Serialize)]
pub struct Candidate {
    pub pos: [f32; 3],
    pub footprint: f32,
    pub normal: [f32; 3],
    /// the eye path that produced it: the canonical order (the GPU's appends come in any order)
    pub key: u32,
}

impl Candidate {
    #[inline]
    pub fn p(&self) -> Vec3 {
        Vec3::from(self.pos)
    }
    #[inline]
    pub fn n(&self) -> Vec3 {
        Vec3::from(self.normal)
    }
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
    /// a cluster closes after this many members even if its box is still small: bounds the work of one GPU
    /// invocation in `cluster_next` (a dense miss region then gives several clusters, i.e. more records)
    #[serde(default = "default_max_cluster")]
    pub max_cluster: u32,
}

fn default_max_cluster() -> u32 {
    256
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            paths_per_pixel: 0.25,
            cluster_px: 8.0,
            normal_angle_deg: 30.0,
            per_cluster: 3,
            max_cluster: default_max_cluster(),
        }
    }
}

/// Trace the eye paths of one pass; return the candidates in key order.
pub fn candidates(
    ctx: &PtContext,
    cache: &IrradianceCache,
    view: super::View,
    wp: &WorldParams,
    key: super::PassKey,
) -> Vec<Candidate> {
    let (cam, w, h, seed, pass) = (view.cam, view.width, view.height, key.seed, key.pass);
    let n = paths(w, h, wp);
    let scene = ctx.scene;
    let raster = cam.raster(w, h);
    (0..n)
        .into_par_iter()
        .filter_map(|k| {
            let mut r = Rng::new(seed ^ 0x5753_0000, k, pass);
            let pix = (r.next_f32() * (w * h) as f32) as u32 % (w * h);
            let j = r.next_2d();
            let rng = Rng::new(seed ^ 0x5753_0001, k, pass);
            let mut ray = Ray::new(cam.position, raster.direction((pix % w) as f32 + j[0], (pix / w) as f32 + j[1]));
            let mut dist = 0.0f32;
            let mut bounces = 0u32;
            let gather = cache.params.gather;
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
                if mat.has_diffuse() && bounces == gather {
                    let l = cache.lookup(sh.p, ng);
                    if l.hit(&cache.params) {
                        return None;
                    }
                    return Some(Candidate {
                        pos: sh.p.to_array(),
                        normal: ng.to_array(),
                        footprint: footprint(cam, h, dist, ng.dot(ray.dir)),
                        key: k,
                    });
                }
                let frame = Frame::new(ns);
                let bsdf = Bsdf::new(scene.albedo(mat, &sh), mat.metallic, mat.roughness, mat.ior);
                let mut rr = rng.at(dims::bounce(depth) + dims::BSDF_LOBE);
                let (u_lobe, u) = (rr.next_f32(), rr.next_2d());
                let s = bsdf.sample(frame.to_local(wo_w), u_lobe, u)?;
                if !s.delta {
                    // the final render looks the cache up only at the vertex after `gather` non-delta bounces
                    bounces += 1;
                    if bounces > gather {
                        return None;
                    }
                }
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

/// The number of eye paths of one pass.
pub fn paths(w: u32, h: u32, wp: &WorldParams) -> u32 {
    ((w * h) as f32 * wp.paths_per_pixel).ceil() as u32
}

/// The Z-curve's frame: the candidates' lower corner and 1023 / (largest extent). Computed once on the host for
/// both devices, so the GPU quantizes with the same two numbers (a subtraction and a product, both correctly
/// rounded: the codes are exact on either device).
pub fn morton_frame(c: &[Candidate]) -> (Vec3, f32) {
    morton_frame_of(c.iter().map(|x| x.p()))
}

/// Candidate indices sorted on the Z-curve, ties in index order (what a stable radix sort of the codes gives).
pub fn sort_order(c: &[Candidate]) -> Vec<u32> {
    if c.is_empty() {
        return vec![];
    }
    let (lo, inv) = morton_frame(c);
    let mut order: Vec<(u32, u32)> = c.iter().enumerate().map(|(i, x)| (morton(x.p(), lo, inv), i as u32)).collect();
    order.sort_unstable();
    order.into_iter().map(|x| x.1).collect()
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clusters {
    /// candidate indices in Z-curve order
    pub order: Vec<u32>,
    /// cluster start offsets into `order` (plus a final end)
    pub starts: Vec<u32>,
}

/// Where a cluster opened at sorted position `i` closes: the first position whose point would push the box past
/// `cluster_px` footprints of the opening point, or `max_cluster` members, or the end. The paper's greedy cut
/// depends only on where the current cluster opened, so the cuts are the chain 0 → next(0) → … — which the GPU
/// finds for all positions at once by pointer jumping.
pub fn cluster_next(c: &[Candidate], order: &[u32], i: usize, wp: &WorldParams) -> usize {
    let first = &c[order[i] as usize];
    let limit = wp.cluster_px * first.footprint;
    let (mut lo, mut hi) = (first.p(), first.p());
    let end = order.len().min(i + wp.max_cluster.max(1) as usize);
    for (j, &o) in order.iter().enumerate().take(end).skip(i + 1) {
        let p = c[o as usize].p();
        lo = lo.min(p);
        hi = hi.max(p);
        if (hi - lo).max_element() > limit {
            return j;
        }
    }
    end
}

/// Sort along the Z-curve and cut into clusters whose bounding box stays within `cluster_px` footprints.
pub fn cluster(c: &[Candidate], wp: &WorldParams) -> Clusters {
    let order = sort_order(c);
    let starts = cluster_starts(c, &order, wp);
    Clusters { order, starts }
}

/// The cluster cuts along a sorted order (plus a final end).
pub fn cluster_starts(c: &[Candidate], order: &[u32], wp: &WorldParams) -> Vec<u32> {
    let mut starts = vec![0u32];
    let mut i = 0;
    while i < order.len() {
        i = cluster_next(c, order, i, wp);
        starts.push(i as u32);
    }
    starts
}

/// From each cluster, up to `per_cluster` candidates whose normals differ pairwise by more than the angle; the
/// chosen candidate indices in cluster order.
pub fn select_indices(c: &[Candidate], cl: &Clusters, wp: &WorldParams) -> Vec<u32> {
    let cos_max = wp.normal_angle_deg.to_radians().cos();
    let mut out = Vec::new();
    for w in cl.starts.windows(2) {
        let mut taken: Vec<Vec3> = Vec::new();
        for &i in &cl.order[w[0] as usize..w[1] as usize] {
            let x = &c[i as usize];
            if taken.iter().all(|n| n.dot(x.n()) < cos_max) {
                taken.push(x.n());
                out.push(i);
                if taken.len() as u32 >= wp.per_cluster {
                    break;
                }
            }
        }
    }
    out
}

/// Chosen candidates as new records (radius bounds in pixel footprints).
pub fn records(chosen: &[Candidate], r_min_px: f32, r_max_px: f32) -> Vec<IcRecord> {
    chosen.iter().map(|x| IcRecord::new(x.p(), x.n(), r_min_px * x.footprint, r_max_px * x.footprint)).collect()
}

/// What the world-space stage of one pass gives the build.
#[derive(Clone, Debug, Default)]
pub struct WorldOutput {
    /// the chosen candidates, cluster by cluster in Z-curve order
    pub chosen: Vec<Candidate>,
    pub candidates: usize,
    pub clusters: usize,
}

/// The whole stage on the CPU: candidates, Z-curve clusters, distinct normals.
pub fn world_stage(
    ctx: &PtContext,
    cache: &IrradianceCache,
    view: super::View,
    wp: &WorldParams,
    key: super::PassKey,
) -> WorldOutput {
    let c = candidates(ctx, cache, view, wp, key);
    let cl = cluster(&c, wp);
    let chosen = select_indices(&c, &cl, wp).into_iter().map(|i| c[i as usize]).collect();
    WorldOutput { chosen, candidates: c.len(), clusters: cl.starts.len().saturating_sub(1) }
}

/// `select_indices` then `records`.
pub fn select(c: &[Candidate], cl: &Clusters, wp: &WorldParams, r_min_px: f32, r_max_px: f32) -> Vec<IcRecord> {
    let chosen: Vec<Candidate> = select_indices(c, cl, wp).into_iter().map(|i| c[i as usize]).collect();
    records(&chosen, r_min_px, r_max_px)
}
