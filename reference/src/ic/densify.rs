//! Densification, the anytime cache's second lever (beside `ic/refine`): a built cache at a larger κ, its gaps
//! filled by a coverage pass, then the build's passes again.
use super::backend::{IcBackend, StageError};
use super::build_params::{BuildParams, BuildStats, PassStats};
use super::cache::IrradianceCache;
use super::passes::{far_from_records, finish_stats, record_at, run_insert, run_passes, visible_pixels, Passes};
use super::View;
use crate::pt::{Progress, PtContext};
use std::time::Instant;

/// Which densification: the new κ and where its passes are numbered from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Densify {
    /// κ from now on (larger than the cache's: every record's support R/κ narrows)
    pub kappa: f32,
    /// its passes are `pass_base + 1 ..`, other streams than the build's and than other densifications'
    pub pass_base: u32,
}

/// Densify a built cache (the anytime cache's second lever, beside `refine`): κ becomes `d.kappa` (larger: every
/// record's support R/κ narrows, and a lookup averages only nearer records), and the passes run again, as passes
/// `d.pass_base + 1 ..` (other streams than the build's), to fill what the narrower supports leave uncovered and
/// to follow the irradiance discontinuities the finer interpolation shows. The records stay; the interpolation
/// error falls with their spacing. The statistics are this densification's alone.
pub fn densify_with(
    ctx: &PtContext,
    view: View,
    bp: &BuildParams,
    cache: &mut IrradianceCache,
    d: Densify,
    progress: &dyn Progress,
    backend: &dyn IcBackend,
) -> Result<BuildStats, StageError> {
    let Densify { kappa, pass_base } = d;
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
    let passes =
        Passes { view, bp, backend, g: &g, visible: &visible, pass_base, spacing_px, dump: None, progress, t0 };
    fill_coverage(&passes, cache, &mut has_record, &mut st)?;
    run_passes(&passes, cache, &mut has_record, &mut st)?;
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
fn fill_coverage(
    p: &Passes,
    cache: &mut IrradianceCache,
    has_record: &mut [bool],
    st: &mut BuildStats,
) -> Result<(), StageError> {
    let Passes { bp, backend, g, visible, pass_base, spacing_px, .. } = *p;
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
