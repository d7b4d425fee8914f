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
mod figures;
mod ladder;
mod markdown;
mod run;
mod scene;
mod score;
#[cfg(test)]
mod tests;

pub use ladder::{schedule, IcRung, Rung};
pub use markdown::{markdown, resolution_table, run_clock_table, vs_denoised_table, STEAL_WARNING};
pub use score::{mean_bias, pt_time_for_psnr, time_for_flip, vs_denoised_rows, vs_denoised_verdict, VsDenoised};

use crate::backend::{self, Backend, Resolved};
use crate::bench;
use crate::machine::{describe, Machine};
use anyhow::{bail, Context, Result};
use irrcache_reference::{config::Config, image::write_file_atomic, pt::Progress};
use scene::{audit_scene, Steps};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, serde::Serialize)]
pub struct AuditParams {
    pub width: u32,
    pub ref_spp: u32,
    pub pt_ladder: Vec<u32>,
    /// (record accuracy, final-render spp, first-round rays and build scale if not the defaults)
    pub ic_ladder: Vec<IcRung>,
    pub lookups: usize,
    pub seed: u32,
    /// every parameter of the PT and IC runs (`--preset`, `--config`, `--set`); an IC rung's fields override its
    /// keys for that rung
    pub config: Config,
    /// further widths at which every scene's ladders run again (each into `OUT/width-W/`), for the resolution table
    pub resolutions: Vec<u32>,
    /// the reference rendered by the GPU path tracer (`--ref-backend gpu`, with `--backend gpu`): on a device
    /// machine whose CPU time is scarce. It is the same estimator as the CPU's, sample for sample (tests/diff/pt.rs)
    pub reference_on_gpu: bool,
}

impl Default for AuditParams {
    fn default() -> Self {
        AuditParams {
            width: 64,
            ref_spp: 2048,
            pt_ladder: vec![4, 16, 64, 256],
            ic_ladder: vec![IcRung::new(0.4, 4), IcRung::new(0.2, 16), IcRung::new(0.1, 64)],
            lookups: 100_000,
            seed: 0,
            config: Config::default(),
            resolutions: vec![],
            reference_on_gpu: false,
        }
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Run {
    pub method: String,
    pub setting: String,
    pub seconds: f64,
    pub seconds_build: f64,
    pub seconds_render: f64,
    pub spp_mean: f64,
    pub psnr_linear: f64,
    /// the same with the reference's own noise (estimated from its two independent halves) taken out of the MSE
    pub psnr_linear_corrected: f64,
    pub psnr_srgb8: f64,
    pub flip: f64,
    pub rel_mse: f64,
    /// mean squared error ×10⁴ on linear [0,1] and on 8-bit values
    pub sq_error_hdr: f64,
    pub sq_error_png: f64,
    pub records: Option<usize>,
    pub samples_per_record: Option<f64>,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    /// share of the IC build spent in CPU insertion (k-NN, clamping, octree)
    pub insert_share: Option<f64>,
    pub breakdown: Option<Breakdown>,
    /// IC runs: the time PT needs for the same PSNR (read off the PT ladder; IC + OIDN: off the PT + OIDN
    /// ladder), whether that was extrapolated past the ladder, and that time over this run's
    pub baseline_seconds_same_psnr: Option<f64>,
    pub baseline_extrapolated: Option<bool>,
    pub acceleration: Option<f64>,
    /// the same by FLIP: the time the baseline ladder needs for this run's FLIP (log-time interpolation between
    /// the rungs around it; None outside the ladder, where FLIP has no model to extrapolate by), and that time over
    /// this run's. The issue asks for IC + OIDN against PT + OIDN by PSNR and by FLIP
    pub baseline_seconds_same_flip: Option<f64>,
    pub acceleration_flip: Option<f64>,
    /// the rung's place in the audit's interleaved schedule (`schedule`), from 0; a run and its + OIDN twin share it
    pub order: usize,
    /// the process's CPU seconds over the run, and the share of all CPUs' time the hypervisor stole meanwhile
    /// (`machine::CpuClock`; None where /proc cannot be read)
    pub cpu_seconds: Option<f64>,
    pub steal: Option<f64>,
    /// the image's mean luminance against the reference's, relative: (mean − mean_ref) / mean_ref (a cache's bias
    /// shows here; noise averages out over the image)
    pub bias: Option<f64>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Breakdown {
    pub evaluate: f64,
    pub insert: f64,
    pub other_build: f64,
    /// `ic/refine` after the build (0 without)
    pub refine: f64,
    pub render: f64,
    pub lookups: u64,
    pub misses: u64,
    /// GPU seconds per stage (timestamp queries) of this run, on the GPU backend: the §3.9 breakdown on the GPU
    pub gpu_stage_seconds: Option<std::collections::BTreeMap<String, f64>>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Table2 {
    /// the IC run's setting and linear PSNR (reference noise not removed: the figure PT's time is read at)
    pub setting: String,
    pub psnr_linear: f64,
    pub psnr_linear_corrected: f64,
    pub triangles: usize,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    pub ic_records: usize,
    pub ic_seconds: f64,
    pub render_seconds: f64,
    pub total_seconds: f64,
    pub pt_seconds_same_psnr: f64,
    pub pt_same_psnr_extrapolated: bool,
    pub acceleration: f64,
    pub sq_error_hdr: f64,
    pub sq_error_png: f64,
    pub psnr_srgb8: f64,
    pub pt_spp_same_psnr: f64,
    pub samples_per_record: f64,
    pub cpu_share: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct SceneAudit {
    pub scene: String,
    pub path: Option<String>,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub reference_spp: u32,
    pub reference_seconds: f64,
    pub reference_cached: bool,
    /// PSNR of the reference's own noise: its halves' PSNR against each other + 6.02 dB (the mean of two halves has
    /// a quarter of their difference's MSE)
    pub reference_noise_psnr: f64,
    pub runs: Vec<Run>,
    pub table1: Option<bench::LookupBench>,
    pub table2: Option<Table2>,
    pub files: Vec<String>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct AuditReport {
    pub machine: Machine,
    pub device: String,
    pub backend: Backend,
    pub params: AuditParams,
    pub scenes: Vec<SceneAudit>,
    /// the same audits at the further widths of `params.resolutions` (their files under `width-W/`)
    pub resolutions: Vec<SceneAudit>,
    pub denoiser: String,
}

fn slug(s: &str) -> String {
    crate::report::scene_slug(s)
}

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
        if !slugs.insert(slug(&scene.name)) {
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
        audits.push(audit_scene(&scene, s.as_deref(), out, p, gpu, progress, &steps, quiet)?);
        for &w in &extra {
            let dir = out.join(format!("width-{w}"));
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            if !quiet {
                eprintln!("audit: {} at {w} px wide (resolution table)", scene.name);
            }
            at_widths.push(audit_scene(&scene, s.as_deref(), &dir, &sub(w), gpu, progress, &steps, quiet)?);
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
    crate::charts::write_charts(&report, out)?;
    write_file_atomic(&out.join("report.md"), markdown(&report).as_bytes())?;
    // the HTML viewer, from the report.json just written (so `irrcache report OUT` writes the same page)
    crate::report::write_html(out)?;
    Ok(report)
}
