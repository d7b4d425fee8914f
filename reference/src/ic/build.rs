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
//!
//! Here the first pass and the entry points; the passes after it in `passes.rs`, shared with densification
//! (`densify.rs`); the parameters and statistics in `build_params.rs`, the `--dump` images in `dump.rs`. All are
//! named from here (`ic::build::…`).
use super::backend::{CpuBackend, IcBackend, StageError};
use super::cache::IrradianceCache;
use super::dump::{dump_first_pass, dump_records};
use super::passes::{finish_stats, record_at, run_insert, run_passes, visible_pixels, Passes};
use super::View;
use crate::gbuffer::GBuffer;
use crate::pt::{Progress, PtContext};
use std::path::Path;
use std::time::Instant;

pub use super::build_params::{
    time_build_share, BuildParams, BuildStats, PassStats, GATHER_BUILD_SHARE, TIME_BUILD_SHARE,
};
pub use super::densify::{densify_with, Densify};
pub use super::passes::{changed_records, pixels_in_supports};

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
        dump_first_pass(d, &g, ctx.scene.bounds(), &pyr, &b, &sel);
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

    let passes = Passes {
        view,
        bp,
        backend,
        g: &g,
        visible: &visible,
        pass_base: 0,
        spacing_px: bp.r_min_px,
        dump,
        progress,
        t0,
    };
    run_passes(&passes, &mut cache, &mut has_record, &mut st)?;
    progress.finish();
    finish_stats(&mut cache, &mut st, 0, t0);
    Ok((cache, g, st))
}
