//! `irrcache audit`: speed against accuracy. Per scene: a converged PT reference (cached in the output directory,
//! keyed by scene hash and settings), PT at a ladder of spp, IC at a ladder of (record accuracy, final spp), each
//! scored against the reference (PSNR ×2, FLIP, relMSE) with its time; then the paper's Table 1 (lookups with
//! validity-radius clamping off/on) and Table 2 (rays/s, records, IC / render / total time, PT time to the same
//! PSNR, acceleration, errors, samples per pixel and per record, CPU share of the IC build), the charts
//! `psnr-vs-time` and `flip-vs-time` (SVG + PNG), equal-time crops (Fig. 3), the ×16 difference (Fig. 4), record
//! positions (Fig. 5) and the time breakdown by stage (§3.9). Everything goes to `report.md` and `report.json`, and
//! every run's image (with its ×16 difference and FLIP map) under `view/` for `report.html` (`crate::report`).
//! PT + OIDN (feature `denoise`) runs on every PT image of the ladder: what users pick instead of a cache.
//!
//! The module by concern: `ladder` (the rungs and the order they run in), `scene` (one scene's audit, step by
//! step), `run` (the reference and one PT or IC rung, timed), `score` (PSNR / FLIP scores, the baselines' time to
//! them, Table 2), `figures` (the paper's figures) and `markdown` (report.md).
mod charts;
mod figures;
mod ladder;
mod markdown;
mod progressive;
mod run;
mod scene;
mod score;
#[cfg(test)]
mod tests;
pub mod types;

pub use ladder::{schedule, IcRung, Rung};
pub use markdown::{markdown, resolution_table, run_clock_table, vs_denoised_table, STEAL_WARNING};
pub use progressive::progressive_setting;
pub use score::{mean_bias, pt_time_for_psnr, time_for_flip, vs_denoised_rows, vs_denoised_verdict, VsDenoised};
pub use types::{AuditParams, AuditReport, Breakdown, Run, SceneAudit, Table2};

use crate::backend::{self, Backend, Resolved};
use crate::machine::describe;
use anyhow::{bail, Context, Result};
use irrcache_reference::{image::write_file_atomic, pt::Progress};
use scene::audit_scene;
use std::path::{Path, PathBuf};
use types::{AuditContext, Steps};

/// Run the audit over `scenes` (None: the built-in Cornell box) and write everything into `out`.
pub fn audit(
    scenes: &[Option<PathBuf>],
    out: &Path,
    p: &AuditParams,
    backend_choice: Backend,
    adapter: Option<&str>,
    progress: &dyn Progress,
    quiet: bool,
) -> Result<AuditReport> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let resolved = backend::resolve(backend_choice, adapter, quiet)?;
    let gpu = match &resolved {
        Resolved::Gpu(c) => Some(c.as_ref()),
        Resolved::Cpu => None,
    };
    if p.reference_on_gpu && gpu.is_none() {
        bail!("--ref-backend gpu needs the GPU backend (--backend gpu), and this audit runs on the CPU");
    }
    let mut audits = Vec::new();
    let mut at_widths = Vec::new();
    let extra: Vec<u32> = p.resolutions.iter().copied().filter(|&w| w != p.width).collect();
    // the further widths skip Table 1 (a lookup benchmark, not a function of the image size)
    let sub = |w: u32| AuditParams { width: w, lookups: 0, resolutions: vec![], ..p.clone() };
    let total =
        scenes.len() as u64 * (Steps::per_scene(p) + extra.iter().map(|&w| Steps::per_scene(&sub(w))).sum::<u64>());
    let steps = Steps { progress, done: std::cell::Cell::new(0), total };
    let mut slugs = std::collections::HashSet::new();
    for s in scenes {
        let scene = crate::render::load_scene(s.as_deref())?;
        // two scenes of one name would write the same image files: refused before the second one's work
        if !slugs.insert(crate::report::scene_slug(&scene.name)) {
            bail!(
                "two scenes are named {:?} ({}); the audit names its images after the scene",
                irrcache_reference::files::printable(&scene.name),
                s.as_deref().map_or("the built-in scene".into(), |p| irrcache_reference::files::printable(
                    &p.display().to_string()
                ))
            );
        }
        if !quiet {
            eprintln!(
                "audit: {} ({} triangles)",
                irrcache_reference::files::printable(&scene.name),
                scene.triangles.len()
            );
        }
        audits.push(audit_scene(&scene, s.as_deref(), &AuditContext { out, p, gpu, progress, steps: &steps, quiet })?);
        for &w in &extra {
            let dir = out.join(format!("width-{w}"));
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            if !quiet {
                eprintln!("audit: {} at {w} px wide (resolution table)", scene.name);
            }
            let sub = sub(w);
            let ctx = AuditContext { out: &dir, p: &sub, gpu, progress, steps: &steps, quiet };
            at_widths.push(audit_scene(&scene, s.as_deref(), &ctx)?);
        }
    }
    progress.step(steps.total, steps.total, "done");
    let report = AuditReport {
        machine: describe(),
        device: gpu.map_or_else(|| "CPU (rayon + Embree 4)".to_string(), |g| g.describe()),
        backend: resolved.backend(),
        params: p.clone(),
        scenes: audits,
        resolutions: at_widths,
        denoiser: if crate::denoise::available() {
            "PT + OIDN 2.5 (RT filter, HDR, first-hit albedo + normal AOVs; time includes the denoise)".into()
        } else {
            "PT + OIDN: not in this build (feature `denoise`)".into()
        },
    };
    write_file_atomic(&out.join("report.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    charts::write_charts(&report, out)?;
    write_file_atomic(&out.join("report.md"), markdown(&report).as_bytes())?;
    // the HTML viewer, from the report.json just written (so `irrcache report OUT` writes the same page)
    crate::report::write_html(out)?;
    Ok(report)
}
