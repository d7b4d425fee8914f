//! The audit's data: its parameters, each run's scores and times, one scene's audit and the whole report (as
//! report.json holds them), and what every scene's audit shares while it runs.
use super::ladder::IcRung;
use crate::backend::Backend;
use crate::bench;
use crate::machine::{CpuClock, Machine};
use irrcache_reference::{
    config::Config,
    image::Image,
    pt::{Progress, PtStats},
};
use std::path::Path;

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
    /// one image of a progressive rung (`--ic pT`): which run and image it is. Absent on every other run (and in
    /// report.json files from before the field: `irrcache report` reads report.json as JSON values, not as `Run`)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progressive: Option<Progressive>,
}

/// Where a run stands in a progressive rung: the `run`-th progressive rung of its scene's ladder (from 1), its
/// `image`-th image (from 1) of `images`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Progressive {
    pub run: usize,
    pub image: usize,
    pub images: usize,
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

/// What every scene's audit shares: where its files go, the parameters, the device, progress and quietness.
#[derive(Clone, Copy)]
pub(super) struct AuditContext<'a> {
    pub out: &'a Path,
    pub p: &'a AuditParams,
    pub gpu: Option<&'a irrcache_gpu::GpuContext>,
    pub progress: &'a dyn Progress,
    pub steps: &'a Steps<'a>,
    pub quiet: bool,
}

/// The audit's overall progress: one step per reference half, PT run, IC run and lookup table.
pub(super) struct Steps<'a> {
    pub progress: &'a dyn Progress,
    pub done: std::cell::Cell<u64>,
    pub total: u64,
}

impl Steps<'_> {
    pub fn per_scene(p: &AuditParams) -> u64 {
        2 + p.pt_ladder.len() as u64 + p.ic_ladder.len() as u64 + u64::from(p.lookups > 0)
    }
    pub fn next(&self, what: String) {
        self.progress.step(self.done.get(), self.total, &what);
        self.done.set(self.done.get() + 1);
    }
}

/// One image of a progressive render as its callback noted it: the seconds since the rung's start (the build
/// included, the callback's own time not), the image and its stats, the CPU clock then, and the records' mean rays
/// (`AnytimeImage::rays_per_record`, filled in after the render).
pub struct Shot {
    pub seconds: f64,
    pub image: Image,
    pub stats: PtStats,
    pub cpu: Option<CpuClock>,
    pub rays: f64,
}

/// Which progressive rung: its time budget, its number among the scene's progressive rungs (from 1) and the CPU
/// clock at its start.
pub struct ProgressiveRung {
    pub seconds: f32,
    pub run: usize,
    pub clock: Option<CpuClock>,
}
