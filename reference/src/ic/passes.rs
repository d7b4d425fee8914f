//! The passes of a build or a densification: the screen-space stage, then the world-space stage, each batch
//! inserted at once, until a pass adds fewer records than the pass rule asks; what they share.
use super::backend::{IcBackend, StageError};
use super::build_params::{BuildParams, BuildStats, PassStats};
use super::cache::IrradianceCache;
use super::dither::DitherParams;
use super::dump::{dump_irradiance, dump_mask, dump_pyramid, dump_records};
use super::record::IcRecord;
use super::world::records;
use super::{IrradianceImage, PassKey, View};
use crate::gbuffer::GBuffer;
use crate::pt::{Progress, PtContext};
use std::path::Path;
use std::time::Instant;

/// What the passes of one build or densification read, the same for each pass (`run_passes`, and the coverage
/// pass of a densification).
pub(super) struct Passes<'a> {
    /// the final image's view: the pass rule's size (the passes run at the G-buffer's)
    pub view: View<'a>,
    pub bp: &'a BuildParams,
    pub backend: &'a dyn IcBackend,
    /// the build's G-buffer, and the pixels the cache serves there (`visible_pixels`)
    pub g: &'a GBuffer,
    pub visible: &'a [bool],
    /// the passes are `pass_base + 1 ..`, so a later call draws from other streams
    pub pass_base: u32,
    /// a selected pixel closer than this many footprints to a record gets none (`far_from_records`)
    pub spacing_px: f32,
    /// `--dump`'s folder: each pass's images
    pub dump: Option<&'a Path>,
    pub progress: &'a dyn Progress,
    /// when the build or densification began: `BuildParams::max_seconds` counts from it
    pub t0: Instant,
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

/// The selected pixels farther than `spacing_px` footprints from every record (closer ones would add nothing).
pub(super) fn far_from_records(cache: &IrradianceCache, g: &GBuffer, sel: Vec<u32>, spacing_px: f32) -> Vec<u32> {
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
pub(super) fn record_at(g: &GBuffer, bp: &BuildParams, i: u32) -> IcRecord {
    let px = &g.pixels[i as usize];
    IcRecord::new(px.p(), px.n(), bp.r_min_px * px.footprint, bp.r_max_px * px.footprint)
}

/// The pixels the cache serves: a primary hit on a material with a diffuse lobe.
pub(super) fn visible_pixels(ctx: &PtContext, g: &GBuffer) -> Vec<bool> {
    g.pixels.iter().map(|p| p.hit() && ctx.scene.materials[p.material as usize].has_diffuse()).collect()
}

/// The end of a build or densification (started at `t0`, with `before` records): the translational scale fitted,
/// the records added, the time split, the mean rays per record.
pub(super) fn finish_stats(cache: &mut IrradianceCache, st: &mut BuildStats, before: usize, t0: Instant) {
    cache.apply_gradient_fit();
    st.records = cache.records.len() - before;
    st.gradient_fit_pairs = cache.gradient_fit.pairs;
    st.seconds_total = t0.elapsed().as_secs_f64();
    st.seconds_other = (st.seconds_total - st.seconds_evaluate - st.seconds_insert).max(0.0);
    st.mean_samples_per_record = super::refine::mean_samples(cache);
}

/// The build's insertion of one batch on `backend`, its time and counts added to `st`.
pub(super) fn run_insert(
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

/// The multipass part of `Create_IC` on `cache` (passes `p.pass_base + 1 ..`, so a later call draws from other
/// streams): screen-space and world-space stages until a pass adds fewer than the pass rule's records.
pub(super) fn run_passes(
    p: &Passes,
    cache: &mut IrradianceCache,
    has_record: &mut [bool],
    st: &mut BuildStats,
) -> Result<(), StageError> {
    let Passes { view, bp, backend, g, visible, pass_base, spacing_px, dump, progress, t0 } = *p;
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
            dump_irradiance(d, pass, w, h, &e);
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
