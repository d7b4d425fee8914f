//! The multipass cache construction (the paper's `Create_IC`, §3.1–3.2):
//! 1. G-buffer → geometry discontinuity pyramid → blend → dithering → first batch → Insert;
//! 2. passes until `candidates < min_candidates` or `max_passes` (both for the full-size image: `pass_rule`
//!    scales them to a smaller build): the screen-space stage (irradiance
//!    discontinuity from the cache's own interpolation at every pixel, pyramid, dithering, insertion of the
//!    selected pixels that have no record yet), then the world-space stage (eye paths, misses, Z-curve clusters,
//!    distinct normals, insertion).
//!
//! Every batch is evaluated and inserted at once (`IrradianceCache::insert`). With `dump`, each stage's images are
//! written for inspection (the paper's Fig. 5 as `records_pass*.png`).
use super::backend::{CpuBackend, IcBackend, StageError};
use super::cache::{InsertStats, IrradianceCache};
use super::discontinuity::{DiscParams, Map, Pyramid};
use super::dither::DitherParams;
use super::record::{IcParams, IcRecord};
use super::world::{records, WorldParams};
use super::{IrradianceImage, PassKey, View};
use crate::gbuffer::GBuffer;
use crate::image::Image;
use crate::pt::{Progress, PtContext};
use crate::scene::Camera;
use glam::Vec3;
use std::path::Path;
use std::time::Instant;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuildParams {
    pub ic: IcParams,
    pub disc: DiscParams,
    pub geometry_dither: DitherParams,
    pub irradiance_dither: DitherParams,
    pub world: WorldParams,
    /// the most passes after the first, and the fewest new records a pass must add for the next to run; both for a
    /// build at the image's full size (`pass_rule` scales them)
    pub max_passes: u32,
    pub min_candidates: u32,
    /// radius bounds in pixel footprints
    pub r_min_px: f32,
    pub r_max_px: f32,
    /// the build runs at this fraction of the image's width and height (G-buffer, discontinuities, dithering,
    /// interpolation and world-space stage, and the pixel footprints of the radius bounds); the final render stays
    /// at full size. Records come from world positions, so any view of the scene can use them. At 0.5 a 512-px
    /// Sponza gets ~4,100 records instead of ~11,600, for a lower PSNR sooner (BENCHMARKS.md, "Ablation").
    /// Default 1, as in the paper
    #[serde(default = "default_resolution_scale")]
    pub resolution_scale: f32,
    /// stop the passes (never the first, geometric one) where the next would end more than this many seconds after
    /// the build (or densification) began, judged by the pass before: `render --time T` gives the build half of T,
    /// so that a short budget still leaves time for the final render (Sibenik at 256 px, --time 4: the full build
    /// took 3.9 s and left the final render nothing). None: no deadline, as in the paper
    #[serde(default)]
    pub max_seconds: Option<f64>,
}

/// A `--dump` image's write: a failure (a full disk, a name that is one of the run's inputs) is a warning, since
/// the dump only shows the build; the render goes on.
fn dumped(r: Result<(), crate::image::ImageError>) {
    if let Err(e) = r {
        log::warn!("--dump: {e}");
    }
}

/// Under a time budget T the build's passes stop by `TIME_BUILD_SHARE` × T (`BuildParams::max_seconds`).
pub const TIME_BUILD_SHARE: f64 = 0.5;

/// ... and by `GATHER_BUILD_SHARE` × T for a final gather, whose image gains from every final-render sample and
/// whose records' errors are averaged over a hemisphere. Sponza 256 px, gather 1 + OIDN, at --time 4: 0.5 gave
/// 39.5 dB, FLIP 0.0474; 0.25 gave 40.7 dB, 0.0431; 0.12 gave 40.3 dB, 0.0448 (at --time 16 the build ends first)
pub const GATHER_BUILD_SHARE: f64 = 0.25;

/// The build's share of a time budget for a cache read after `gather` path-traced bounces.
pub fn time_build_share(gather: u32) -> f64 {
    if gather > 0 {
        GATHER_BUILD_SHARE
    } else {
        TIME_BUILD_SHARE
    }
}

fn default_resolution_scale() -> f32 {
    1.0
}

impl BuildParams {
    /// The build's image size for a `w` × `h` image (`resolution_scale`; at least 1 × 1).
    pub fn build_size(&self, w: u32, h: u32) -> (u32, u32) {
        let s = if self.resolution_scale.is_finite() && self.resolution_scale > 0.0 {
            self.resolution_scale.min(1.0)
        } else {
            1.0
        };
        (((w as f32 * s).round() as u32).max(1), ((h as f32 * s).round() as u32).max(1))
    }

    /// `(max_passes, min_candidates)` for a build of a `w` × `h` image at `build_size`: a build with a share a of
    /// the image's pixels finds about a as many candidates per pass (its paths and dithering are per build pixel),
    /// so it stops below a·`min_candidates` new records (at least 1, unless 0), after at most `max_passes`/a passes
    /// (at most 4 × `max_passes`). At full size the two are as given. Stopping by the full size's count instead
    /// cut a 0.55× Sibenik build at 512 px off after 11 passes with 155k of its 9.4M camera samples missing the
    /// cache, 1.3 dB below the 33 passes of this rule (BENCHMARKS.md, "Ablation").
    pub fn pass_rule(&self, w: u32, h: u32) -> (u32, u32) {
        let (bw, bh) = self.build_size(w, h);
        let a = ((bw as f64 * bh as f64) / (w.max(1) as f64 * h.max(1) as f64)).min(1.0);
        if a >= 1.0 {
            return (self.max_passes, self.min_candidates);
        }
        let passes = ((self.max_passes as f64 / a).round() as u32).min(self.max_passes.saturating_mul(4));
        let cands = if self.min_candidates == 0 { 0 } else { ((self.min_candidates as f64 * a).round() as u32).max(1) };
        (passes, cands)
    }
}

impl Default for BuildParams {
    fn default() -> Self {
        BuildParams {
            ic: IcParams::default(),
            disc: DiscParams::default(),
            // F1 never fires at levels 0–1 (> 1): one record per 4×4 block on strong edges, per 8×8 block on
            // moderate ones, and one in every 16×16 block; F2 adds single pixels along discontinuities
            geometry_dither: DitherParams { thresholds: vec![2.0, 2.0, 0.75, 0.5, 0.0], density: 0.05 },
            irradiance_dither: DitherParams { thresholds: vec![2.0, 2.0, 0.6, 0.4, 0.3], density: 0.05 },
            world: WorldParams::default(),
            max_passes: 20,
            min_candidates: 100,
            r_min_px: 1.5,
            r_max_px: 20.0,
            resolution_scale: default_resolution_scale(),
            max_seconds: None,
        }
    }
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PassStats {
    pub pass: u32,
    pub screen_selected: usize,
    pub screen_records: usize,
    pub world_candidates: usize,
    pub world_clusters: usize,
    pub world_records: usize,
    pub candidates: usize,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct BuildStats {
    /// the passes stopped at `BuildParams::max_seconds`
    pub stopped_by_deadline: bool,
    pub records: usize,
    /// the record pairs of the translational scale's fit (the scale itself: the cache's `IcParams`)
    pub gradient_fit_pairs: u64,
    pub first_pass_records: usize,
    /// the pass rule this build ran under (`BuildParams::pass_rule`): at most this many passes, each to add at least
    /// this many records for the next to run
    pub max_passes: u32,
    pub min_candidates: u32,
    pub passes: Vec<PassStats>,
    pub seconds_total: f64,
    pub seconds_evaluate: f64,
    /// the part of `seconds_evaluate` spent in `ic/reuse`, and its shadow rays (0 without path reuse)
    pub seconds_reuse: f64,
    pub reuse_rays: u64,
    /// batches that reused their paths, and those skipped as quieter than `IcParams::reuse_min_error`
    pub reuse_batches: usize,
    pub reuse_batches_skipped: usize,
    pub seconds_insert: f64,
    pub seconds_other: f64,
    /// parts of `seconds_other`: the G-buffer, the discontinuity pyramids + dithering, the screen-space
    /// interpolation of every pass, the world-space stage
    pub seconds_gbuffer: f64,
    pub seconds_dither: f64,
    pub seconds_interpolate: f64,
    pub seconds_world: f64,
    /// pixels looked up again by the screen-space passes after the first (a full pass looks up `pixels_visible`)
    pub pixels_relooked: usize,
    pub pixels_visible: usize,
    pub mean_samples_per_record: f64,
    pub pixels: usize,
    pub inserts: Vec<InsertStats>,
    /// the GPU build: bytes written to the device's resident cache by each sync before a stage that reads it (the
    /// first is the whole upload), and what one whole upload of the finished cache writes; empty and 0 on the CPU
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub device_cache_bytes: Vec<u64>,
    #[serde(skip_serializing_if = "is_zero")]
    pub device_cache_full_bytes: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

fn map_image(m: &Map) -> Image {
    Image { width: m.width, height: m.height, data: m.data.iter().map(|&v| Vec3::splat(v)).collect() }
}

fn dump_pyramid(dir: &Path, name: &str, p: &Pyramid, b: &Map) {
    for (l, m) in p.levels.iter().enumerate() {
        dumped(map_image(m).write_png(&dir.join(format!("{name}_level{l}.png")), 0.0));
    }
    dumped(map_image(b).write_png(&dir.join(format!("{name}_blended.png")), 0.0));
}

fn dump_mask(dir: &Path, name: &str, w: u32, h: u32, sel: &[u32]) {
    let mut img = Image::new(w, h);
    for &i in sel {
        img.data[i as usize] = Vec3::ONE;
    }
    dumped(img.write_png(&dir.join(format!("{name}.png")), 0.0));
}

/// Record positions over the image (the paper's Fig. 5): every record projected through the camera.
fn dump_records(dir: &Path, name: &str, g: &GBuffer, cam: &Camera, cache: &IrradianceCache) {
    let (w, h) = (g.width, g.height);
    let mut img = Image::new(w, h);
    for (i, px) in g.pixels.iter().enumerate() {
        if px.hit() {
            img.data[i] = Vec3::splat(0.15 + 0.1 * px.n().y.abs());
        }
    }
    let t = (0.5 * cam.yfov).tan();
    for r in &cache.records {
        let d = r.p() - cam.position;
        let z = d.dot(cam.forward);
        if z <= 0.0 {
            continue;
        }
        let sx = d.dot(cam.right) / z / (t * w as f32 / h as f32);
        let sy = d.dot(cam.up) / z / t;
        let (x, y) = (((sx + 1.0) * 0.5 * w as f32) as i64, ((1.0 - sy) * 0.5 * h as f32) as i64);
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.data[(y as u32 * w + x as u32) as usize] = Vec3::new(1.0, 0.2, 0.1);
        }
    }
    dumped(img.write_png(&dir.join(format!("{name}.png")), 0.0));
}

/// The records whose lookups may differ from before an insertion (`radii_before`: every record's radius then): the
/// new ones, and the old ones whose radius changed, with the larger of their two radii (the old support).
pub fn changed_records(records: &[IcRecord], radii_before: &[f32]) -> Vec<IcRecord> {
    records
        .iter()
        .enumerate()
        .filter_map(|(i, r)| match radii_before.get(i) {
            None => Some(*r),
            Some(&old) if old != r.radius => Some(IcRecord { radius: old.max(r.radius), ..*r }),
            _ => None,
        })
        .collect()
}

/// The visible pixels inside the support (R/κ) of any of `recs`: where a pass's interpolation can have changed.
pub fn pixels_in_supports(g: &GBuffer, visible: &[bool], recs: &[IcRecord], kappa: f32) -> Vec<bool> {
    use rayon::prelude::*;
    if recs.is_empty() {
        return vec![false; visible.len()];
    }
    let oct = super::octree::Octree::build(recs, kappa);
    g.pixels
        .par_iter()
        .zip(visible)
        .map(|(px, &v)| {
            let mut inside = false;
            if v {
                let p = px.p();
                // a hair beyond the support: the lookup's own test is d < R/κ in f32
                oct.walk(p, |j| {
                    inside |= (recs[j as usize].p() - p).length() <= recs[j as usize].support(kappa) * 1.0001
                });
            }
            inside
        })
        .collect()
}

/// Build the cache for the view `cam` at `w`×`h`, evaluating records on the CPU.
pub fn create_ic(
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    dump: Option<&Path>,
    progress: &dyn Progress,
) -> (IrradianceCache, GBuffer, BuildStats) {
    match create_ic_with(ctx, view, bp, dump, progress, &CpuBackend(ctx)) {
        Ok(r) => r,
        Err(e) => unreachable!("the CPU backend has no failing stage: {e}"),
    }
}

/// The same on a backend (the CPU's or the GPU's): the first stage that fails ends the build with its error.
/// `w` × `h` is the final image's size; the build runs at `bp.build_size(w, h)`, the size of the returned G-buffer.
pub fn create_ic_with(
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    dump: Option<&Path>,
    progress: &dyn Progress,
    backend: &dyn IcBackend,
) -> Result<(IrradianceCache, GBuffer, BuildStats), StageError> {
    let cam = view.cam;
    let (w, h) = bp.build_size(view.width, view.height);
    let (max_passes, min_candidates) = bp.pass_rule(view.width, view.height);
    let t0 = Instant::now();
    let mut st = BuildStats { pixels: (w * h) as usize, max_passes, min_candidates, ..Default::default() };
    let mut cache = IrradianceCache::new(bp.ic);
    let tg = Instant::now();
    let g = backend.gbuffer(cam, w, h)?;
    st.seconds_gbuffer = tg.elapsed().as_secs_f64();
    let visible = visible_pixels(ctx, &g);
    st.pixels_visible = visible.iter().filter(|&&v| v).count();
    let mut has_record = vec![false; (w * h) as usize];
    let seed = bp.ic.seed;
    progress.start(max_passes as u64 + 1, "ic build");

    // the very first pass: geometry discontinuities
    let tp = Instant::now();
    let (pyr, b, sel) = backend.geometry_dither(&g, &bp.disc, &bp.geometry_dither, &visible, seed)?;
    st.seconds_dither += tp.elapsed().as_secs_f64();
    if let Some(d) = dump {
        let _ = std::fs::create_dir_all(d);
        let gb = Image { width: w, height: h, data: g.pixels.iter().map(|p| p.n() * 0.5 + Vec3::splat(0.5)).collect() };
        dumped(gb.write_png(&d.join("gbuffer_normals.png"), 0.0));
        let (lo, hi) = ctx.scene.bounds();
        let gp = Image {
            width: w,
            height: h,
            data: g
                .pixels
                .iter()
                .map(|p| if p.hit() { (p.p() - lo) / (hi - lo).max(Vec3::splat(1e-9)) } else { Vec3::ZERO })
                .collect(),
        };
        dumped(gp.write_png(&d.join("gbuffer_positions.png"), 0.0));
        dump_pyramid(d, "geometry_disc", &pyr, &b);
        dump_mask(d, "dither_pass0", w, h, &sel);
    }
    for &i in &sel {
        has_record[i as usize] = true;
    }
    st.first_pass_records = sel.len();
    run_insert(&mut cache, sel.iter().map(|&i| record_at(&g, bp, i)).collect(), &mut st, backend)?;
    st.passes.push(PassStats {
        pass: 0,
        screen_selected: sel.len(),
        screen_records: sel.len(),
        candidates: sel.len(),
        seconds: tp.elapsed().as_secs_f64(),
        ..Default::default()
    });
    if let Some(d) = dump {
        dump_records(d, "records_pass0", &g, cam, &cache);
    }
    progress.advance(1);

    run_passes(
        view,
        bp,
        backend,
        &mut cache,
        &g,
        &visible,
        &mut has_record,
        0,
        bp.r_min_px,
        &mut st,
        dump,
        progress,
        t0,
    )?;
    progress.finish();
    finish_stats(&mut cache, &mut st, 0, t0);
    Ok((cache, g, st))
}

/// Densify a built cache (the anytime cache's second lever, beside `refine`): κ becomes `kappa` (larger: every
/// record's support R/κ narrows, and a lookup averages only nearer records), and the passes run again, as passes
/// `pass_base + 1 ..` (other streams than the build's), to fill what the narrower supports leave uncovered and to
/// follow the irradiance discontinuities the finer interpolation shows. The records stay; the interpolation error
/// falls with their spacing. The statistics are this densification's alone.
#[expect(clippy::too_many_arguments)]
pub fn densify_with(
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    cache: &mut IrradianceCache,
    kappa: f32,
    pass_base: u32,
    progress: &dyn Progress,
    backend: &dyn IcBackend,
) -> Result<BuildStats, StageError> {
    let t0 = Instant::now();
    let (w, h) = bp.build_size(view.width, view.height);
    let (max_passes, min_candidates) = bp.pass_rule(view.width, view.height);
    let mut st = BuildStats { pixels: (w * h) as usize, max_passes, min_candidates, ..Default::default() };
    let tg = Instant::now();
    let g = backend.gbuffer(view.cam, w, h)?;
    st.seconds_gbuffer = tg.elapsed().as_secs_f64();
    let visible = visible_pixels(ctx, &g);
    st.pixels_visible = visible.iter().filter(|&&v| v).count();
    cache.params.kappa = kappa;
    cache.octree = super::octree::Octree::build(&cache.records, kappa);
    // the build's own selection mask is gone: the spacing test keeps new records off the old ones. The spacing
    // shrinks with the supports (R_min·κ_build/κ), or where records sit at their minimum radius (corners, edges)
    // their supports would no longer reach each other, and no pass could fill the gap
    let spacing_px = bp.r_min_px * (bp.ic.kappa / kappa).min(1.0);
    let mut has_record = vec![false; (w * h) as usize];
    let before = cache.records.len();
    progress.start(max_passes as u64, &format!("ic densify (κ {kappa:.2})"));
    fill_coverage(bp, backend, cache, &g, &visible, &mut has_record, pass_base, spacing_px, &mut st)?;
    run_passes(
        view,
        bp,
        backend,
        cache,
        &g,
        &visible,
        &mut has_record,
        pass_base,
        spacing_px,
        &mut st,
        None,
        progress,
        t0,
    )?;
    progress.finish();
    finish_stats(cache, &mut st, before, t0);
    Ok(st)
}

/// The coverage pass of a densification: the visible pixels that the narrower supports left without records get
/// records in rounds on coarse-to-fine blocks (8², 4², 2², single pixels): per block, the uncovered pixel nearest
/// its centre (ties by index), kept off the records by `spacing_px`; after each round the image is looked up again,
/// until fewer than 0.1 % of the visible pixels miss. Without it a densification left its gaps to the passes, whose
/// dithering adds few records a pass: on the stability suite's tiny light (32²) 3,690 of 6,768 lookups missed at
/// κ 2 and were path traced, −2.7 dB.
#[expect(clippy::too_many_arguments)]
fn fill_coverage(
    bp: &BuildParams,
    backend: &dyn IcBackend,
    cache: &mut IrradianceCache,
    g: &GBuffer,
    visible: &[bool],
    has_record: &mut [bool],
    pass_base: u32,
    spacing_px: f32,
    st: &mut BuildStats,
) -> Result<(), StageError> {
    let (w, h) = (g.width, g.height);
    let n_visible = visible.iter().filter(|&&v| v).count();
    for (round, block) in [8u32, 4, 2, 1].into_iter().enumerate() {
        let tp = Instant::now();
        let looks = backend.interpolate_image(cache, g, visible)?;
        st.seconds_interpolate += tp.elapsed().as_secs_f64();
        let uncovered: Vec<bool> = visible.iter().zip(&looks).map(|(&v, l)| v && !l.1).collect();
        let missing = uncovered.iter().filter(|&&u| u).count();
        if missing * 1000 <= n_visible {
            break;
        }
        let mut sel = vec![];
        for by in (0..h).step_by(block as usize) {
            for bx in (0..w).step_by(block as usize) {
                let c = (bx as f32 + block as f32 * 0.5, by as f32 + block as f32 * 0.5);
                let mut best: Option<(f32, u32)> = None;
                for y in by..(by + block).min(h) {
                    for x in bx..(bx + block).min(w) {
                        let i = y * w + x;
                        if uncovered[i as usize] && !has_record[i as usize] {
                            let d = (x as f32 + 0.5 - c.0).powi(2) + (y as f32 + 0.5 - c.1).powi(2);
                            if best.is_none_or(|(bd, _)| d < bd) {
                                best = Some((d, i));
                            }
                        }
                    }
                }
                sel.extend(best.map(|b| b.1));
            }
        }
        let sel = far_from_records(cache, g, sel, spacing_px);
        for &i in &sel {
            has_record[i as usize] = true;
        }
        run_insert(cache, sel.iter().map(|&i| record_at(g, bp, i)).collect(), st, backend)?;
        st.passes.push(PassStats {
            pass: pass_base + 100 + round as u32,
            screen_selected: sel.len(),
            screen_records: sel.len(),
            candidates: sel.len(),
            seconds: tp.elapsed().as_secs_f64(),
            ..Default::default()
        });
    }
    Ok(())
}

/// The selected pixels farther than `spacing_px` footprints from every record (closer ones would add nothing).
fn far_from_records(cache: &IrradianceCache, g: &GBuffer, sel: Vec<u32>, spacing_px: f32) -> Vec<u32> {
    sel.into_iter()
        .filter(|&i| {
            let px = &g.pixels[i as usize];
            let r = spacing_px * px.footprint;
            let mut near = false;
            cache.octree.walk(px.p(), |j| near |= (cache.records[j as usize].p() - px.p()).length() < r);
            !near
        })
        .collect()
}

/// A record at build pixel `i`: its hit, with the radius bounds in its footprints.
fn record_at(g: &GBuffer, bp: &BuildParams, i: u32) -> IcRecord {
    let px = &g.pixels[i as usize];
    IcRecord::new(px.p(), px.n(), bp.r_min_px * px.footprint, bp.r_max_px * px.footprint)
}

/// The pixels the cache serves: a primary hit on a material with a diffuse lobe.
fn visible_pixels(ctx: &PtContext, g: &GBuffer) -> Vec<bool> {
    g.pixels.iter().map(|p| p.hit() && ctx.scene.materials[p.material as usize].has_diffuse()).collect()
}

/// The end of a build or densification (started at `t0`, with `before` records): the translational scale fitted,
/// the records added, the time split, the mean rays per record.
fn finish_stats(cache: &mut IrradianceCache, st: &mut BuildStats, before: usize, t0: Instant) {
    cache.apply_gradient_fit();
    st.records = cache.records.len() - before;
    st.gradient_fit_pairs = cache.gradient_fit.pairs;
    st.seconds_total = t0.elapsed().as_secs_f64();
    st.seconds_other = (st.seconds_total - st.seconds_evaluate - st.seconds_insert).max(0.0);
    st.mean_samples_per_record = super::refine::mean_samples(cache);
}

/// The build's insertion of one batch on `backend`, its time and counts added to `st`.
fn run_insert(
    cache: &mut IrradianceCache,
    batch: Vec<IcRecord>,
    st: &mut BuildStats,
    backend: &dyn IcBackend,
) -> Result<(), StageError> {
    if batch.is_empty() {
        return Ok(());
    }
    let s = cache.insert_with(batch, |b, first_id, params, floor| backend.evaluate(b, first_id, params, floor))?;
    st.seconds_evaluate += s.seconds_evaluate;
    st.seconds_reuse += s.evaluate.reuse.seconds;
    st.reuse_rays += s.evaluate.reuse.rays;
    st.reuse_batches += (s.evaluate.reuse.groups > 0) as usize;
    st.reuse_batches_skipped += s.evaluate.reuse.skipped as usize;
    st.seconds_insert += s.seconds_knn
        + s.seconds_validity_clamp
        + s.seconds_neighbour_clamp
        + s.seconds_gradient_fit
        + s.seconds_octree;
    st.inserts.push(s);
    Ok(())
}

/// The multipass part of `Create_IC` on `cache` (passes `pass_base + 1 ..`, so a later call draws from other
/// streams): screen-space and world-space stages until a pass adds fewer than the pass rule's records.
#[expect(clippy::too_many_arguments)]
fn run_passes(
    view: View,
    bp: &BuildParams,
    backend: &dyn IcBackend,
    cache: &mut IrradianceCache,
    g: &GBuffer,
    visible: &[bool],
    has_record: &mut [bool],
    pass_base: u32,
    spacing_px: f32,
    st: &mut BuildStats,
    dump: Option<&Path>,
    progress: &dyn Progress,
    t0: Instant,
) -> Result<(), StageError> {
    let deadline =
        bp.max_seconds.filter(|s| *s >= 0.0 && s.is_finite()).map(|s| t0 + std::time::Duration::from_secs_f64(s));
    let cam = view.cam;
    let (w, h) = (g.width, g.height);
    let (max_passes, min_candidates) = bp.pass_rule(view.width, view.height);
    let seed = bp.ic.seed;
    // the previous pass's interpolation, and the records whose lookups changed since (new ones, and old ones whose
    // radius neighbour clamping lowered, with their old, larger support): only pixels inside one of those supports
    // are looked up again (the rest would sum the same records again)
    let mut prev_looks: Option<Vec<(f32, bool)>> = None;
    let mut changed: Vec<IcRecord> = vec![];
    for k in 1..=max_passes {
        let pass = pass_base + k;
        let tp = Instant::now();
        // screen-space stage: the cache's own interpolation at every pixel
        let looks = match prev_looks.take() {
            None => backend.interpolate_image(cache, g, visible)?,
            Some(mut prev) => {
                let dirty = pixels_in_supports(g, visible, &changed, cache.params.kappa);
                st.pixels_relooked += dirty.iter().filter(|&&d| d).count();
                let fresh = backend.interpolate_image(cache, g, &dirty)?;
                for (i, _) in dirty.iter().enumerate().filter(|(_, &d)| d) {
                    prev[i] = fresh[i];
                }
                prev
            }
        };
        st.seconds_interpolate += tp.elapsed().as_secs_f64();
        let radii_before: Vec<f32> = cache.records.iter().map(|r| r.radius).collect();
        let td = Instant::now();
        let e: Vec<f32> = looks.iter().map(|x| x.0).collect();
        let covered: Vec<bool> = looks.iter().map(|x| x.1).collect();
        let eligible: Vec<bool> = visible.iter().zip(has_record.iter()).map(|(&v, &r)| v && !r).collect();
        // F2's density decays with the pass: later passes refine only where F1's thresholds still fire
        let dp = DitherParams { density: bp.irradiance_dither.density / k as f32, ..bp.irradiance_dither.clone() };
        let img = IrradianceImage {
            width: w,
            height: h,
            e: &e,
            covered: &covered,
            visible,
            brightness: cache.params.brightness,
            e_ref: cache.brightness_ref.unwrap_or(0.0) as f32,
        };
        let (pyr, b, sel) = backend.irradiance_dither(&img, &bp.disc, &dp, &eligible, PassKey { seed, pass })?;
        st.seconds_dither += td.elapsed().as_secs_f64();
        // a selected pixel within R_min of an existing record adds nothing
        let sel = far_from_records(cache, g, sel, spacing_px);
        if let Some(d) = dump {
            dump_pyramid(d, &format!("irradiance_disc_pass{pass}"), &pyr, &b);
            dump_mask(d, &format!("dither_pass{pass}"), w, h, &sel);
            let ei = Image { width: w, height: h, data: e.iter().map(|&v| Vec3::splat(v)).collect() };
            dumped(ei.write_exr(&d.join(format!("interpolated_irradiance_pass{pass}.exr"))));
        }
        for &i in &sel {
            has_record[i as usize] = true;
        }
        let screen_records = sel.len();
        run_insert(cache, sel.iter().map(|&i| record_at(g, bp, i)).collect(), st, backend)?;
        // world-space stage
        let tw = Instant::now();
        let wo = backend.world(cache, View { cam, width: w, height: h }, &bp.world, PassKey { seed, pass })?;
        st.seconds_world += tw.elapsed().as_secs_f64();
        let batch = records(&wo.chosen, bp.r_min_px, bp.r_max_px);
        let world_records = batch.len();
        run_insert(cache, batch, st, backend)?;
        changed = changed_records(&cache.records, &radii_before);
        prev_looks = Some(looks);
        let total = screen_records + world_records;
        st.passes.push(PassStats {
            pass,
            screen_selected: screen_records,
            screen_records,
            world_candidates: wo.candidates,
            world_clusters: wo.clusters,
            world_records,
            candidates: total,
            seconds: tp.elapsed().as_secs_f64(),
        });
        if let Some(d) = dump {
            dump_records(d, &format!("records_pass{pass}"), g, cam, cache);
        }
        progress.advance(1);
        if (total as u32) < min_candidates {
            break;
        }
        // a deadline (`BuildParams::max_seconds`): no pass starts that would end past it, judged by the last one
        if let Some(d) = deadline {
            if Instant::now() + tp.elapsed() > d {
                st.stopped_by_deadline = true;
                break;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pass_rule_scales_with_the_build_size() {
        let bp = BuildParams::default();
        assert_eq!(bp.pass_rule(512, 288), (20, 100), "full size: as given");
        // 0.5 × 0.5: a quarter of the pixels
        let half = BuildParams { resolution_scale: 0.5, ..BuildParams::default() };
        assert_eq!(half.pass_rule(512, 288), (80, 25));
        // 0.55: 282 × 158 of 512 × 288, a = 0.3022
        let b55 = BuildParams { resolution_scale: 0.55, ..BuildParams::default() };
        assert_eq!(b55.build_size(512, 288), (282, 158));
        assert_eq!(b55.pass_rule(512, 288), (66, 30));
        // the pass cap at most 4 ×, a candidate count at least 1 unless 0
        let tiny = BuildParams { resolution_scale: 0.1, min_candidates: 3, ..BuildParams::default() };
        assert_eq!(tiny.pass_rule(512, 288), (80, 1));
        assert_eq!(BuildParams { min_candidates: 0, ..tiny }.pass_rule(512, 288).1, 0);
    }
}
