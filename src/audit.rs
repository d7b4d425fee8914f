//! `irrcache audit`: speed against accuracy. Per scene: a converged PT reference (cached in the output directory,
//! keyed by scene hash and settings), PT at a ladder of spp, IC at a ladder of (record accuracy, final spp), each
//! scored against the reference (PSNR ×2, FLIP, relMSE) with its time; then the paper's Table 1 (lookups with
//! validity-radius clamping off/on) and Table 2 (rays/s, records, IC / render / total time, PT time to the same
//! PSNR, acceleration, errors, samples per pixel and per record, CPU share of the IC build), the charts
//! `psnr-vs-time` and `flip-vs-time` (SVG + PNG), equal-time crops (Fig. 3), the ×16 difference (Fig. 4), record
//! positions (Fig. 5) and the time breakdown by stage (§3.9). Everything goes to `report.md` and `report.json`, and
//! every run's image (with its ×16 difference and FLIP map) under `view/` for `report.html` (`crate::report`).
//! PT + OIDN (feature `denoise`) runs on every PT image of the ladder: what users pick instead of a cache.
use crate::backend::{self, Backend, Resolved};
use crate::bench;
use crate::machine::{describe, CpuClock, Machine};
use crate::pipeline::{self, Device};
use anyhow::{bail, Context, Result};
use irrcache_reference::ic::View;
use irrcache_reference::{
    accel::{self, CasterKind},
    ic::build::BuildParams,
    ic::primary::FinalParams,
    image::{write_file_atomic, Image},
    lights::Lights,
    metrics,
    pt::{self, Budget, Progress, PtContext, PtParams, Window},
    scene::Scene,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct AuditParams {
    pub width: u32,
    pub ref_spp: u32,
    pub pt_ladder: Vec<u32>,
    /// (record accuracy, final-render spp, first-round rays and build scale if not the defaults)
    pub ic_ladder: Vec<IcRung>,
    pub lookups: usize,
    pub seed: u32,
    /// the IC final render's settings (ic/primary, light samples at a cached vertex)
    pub final_params: FinalParams,
    /// further widths at which every scene's ladders run again (each into `OUT/width-W/`), for the resolution table
    pub resolutions: Vec<u32>,
    /// `--ic-reuse G` for every IC run (None: `record::REUSE_GROUP`)
    pub reuse: Option<u32>,
    /// `--ic-brightness X` for every IC run (None: `record::BRIGHTNESS`)
    pub brightness: Option<f32>,
    /// the reference rendered by the GPU path tracer (`--ref-backend gpu`, with `--backend gpu`): on a device
    /// machine whose CPU time is scarce. It is the same estimator as the CPU's, sample for sample (tests/diff/pt.rs)
    pub reference_on_gpu: bool,
}

impl AuditParams {
    /// The IC runs' path-reuse group.
    pub fn reuse_group(&self) -> u32 {
        self.reuse.unwrap_or(irrcache_reference::ic::record::REUSE_GROUP)
    }

    /// The IC runs' brightness weighting of the record density (`IcParams::brightness`).
    pub fn brightness(&self) -> f32 {
        self.brightness.unwrap_or(irrcache_reference::ic::record::BRIGHTNESS)
    }
}

/// One IC run of the audit's ladder: `--ic ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]`. Written to report.json as
/// [acc, spp] and up to its last field set: [acc, spp, rays or null, scale or null, κ or null, refine].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcRung {
    pub accuracy: f32,
    pub spp: u32,
    /// rays of the first evaluation round (`IcParams::initial_rays`; None: the default)
    pub rays: Option<u32>,
    /// the build's resolution scale (`BuildParams::resolution_scale`; None: the default)
    pub scale: Option<f32>,
    /// the records' κ (`IcParams::kappa`, as `--ic-kappa`; None: the default). A larger κ narrows each record's
    /// support, so the passes place more records: the cache's own error, not its noise, then falls. That pays on a
    /// scene whose records are quiet (the Cornell box), with more rays at the top of the ladder (BENCHMARKS.md,
    /// session 14)
    pub kappa: Option<f32>,
    /// the share of the time after the build that `ic/refine` takes (as `render --ic-refine`; None: the CLI's
    /// default `REFINE_SHARE`, so the audit's IC is the default render's; 0: the paper's build, then render)
    pub refine: Option<f32>,
    /// the anytime cache under a time budget (`--ic tT`: `render --method ic --time T`, every other setting the
    /// default): the build, densification and refinement, and the final render within T seconds
    pub time: Option<f32>,
    /// with `time`: the share of the refinement's time densification may take (as `render --ic-densify`; None: the
    /// CLI's default)
    pub densify: Option<f32>,
    /// with `time`: the final gather's path-traced bounces (as `render --ic-gather`; None: the CLI's default)
    pub gather: Option<u32>,
}

impl IcRung {
    pub fn new(accuracy: f32, spp: u32) -> IcRung {
        IcRung {
            accuracy,
            spp,
            rays: None,
            scale: None,
            kappa: None,
            refine: None,
            time: None,
            densify: None,
            gather: None,
        }
    }
    /// `--ic tT`: the default render with `--time T`
    pub fn timed(seconds: f32) -> IcRung {
        IcRung { time: Some(seconds), ..IcRung::new(irrcache_reference::ic::IcParams::default().accuracy, 1 << 16) }
    }
    /// the refinement share this rung runs with
    pub fn refine_share(&self) -> f32 {
        self.refine.unwrap_or(irrcache_reference::ic::refine::refine_share_for(self.gather.unwrap_or(0)))
    }
    /// how many of ACC, SPP, RAYS, SCALE, KAPPA, REFINE the rung writes: up to its last field that is set (the ones
    /// before it written empty or null)
    fn fields(&self) -> usize {
        if self.refine.is_some() {
            6
        } else if self.kappa.is_some() {
            5
        } else if self.scale.is_some() {
            4
        } else if self.rays.is_some() {
            3
        } else {
            2
        }
    }
    /// `ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]` or `tT`, as `--ic` takes it
    pub fn label(&self) -> String {
        if let Some(t) = self.time {
            let f = |x: Option<f32>| x.map(|v| v.to_string()).unwrap_or_default();
            return match (self.refine, self.densify, self.gather) {
                (None, None, None) => format!("t{t}"),
                (r, None, None) => format!("t{t}:{}", f(r)),
                (r, d, None) => format!("t{t}:{}:{}", f(r), f(d)),
                (r, d, g) => format!("t{t}:{}:{}:{}", f(r), f(d), g.map(|v| v.to_string()).unwrap_or_default()),
            };
        }
        let opt = |x: Option<String>| format!(":{}", x.unwrap_or_default());
        let mut s = format!("{}:{}", self.accuracy, self.spp);
        let n = self.fields();
        if n >= 3 {
            s += &opt(self.rays.map(|r| r.to_string()));
        }
        if n >= 4 {
            s += &opt(self.scale.map(|x| x.to_string()));
        }
        if n >= 5 {
            s += &opt(self.kappa.map(|k| k.to_string()));
        }
        if n >= 6 {
            s += &opt(self.refine.map(|k| k.to_string()));
        }
        s
    }
}

impl serde::Serialize for IcRung {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        // [acc, spp], [acc, spp, rays], [acc, spp, rays or null, scale], [acc, spp, rays or null, scale or null, κ]
        if self.time.is_some() {
            return s.serialize_str(&self.label());
        }
        let n = self.fields();
        let mut q = s.serialize_seq(Some(n))?;
        q.serialize_element(&self.accuracy)?;
        q.serialize_element(&self.spp)?;
        if n >= 3 {
            q.serialize_element(&self.rays)?;
        }
        if n >= 4 {
            q.serialize_element(&self.scale)?;
        }
        if n >= 5 {
            q.serialize_element(&self.kappa)?;
        }
        if n >= 6 {
            q.serialize_element(&self.refine)?;
        }
        q.end()
    }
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
            final_params: FinalParams::default(),
            resolutions: vec![],
            reuse: None,
            brightness: None,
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

/// One rung of an audit's schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rung {
    Pt(u32),
    Ic(IcRung),
}

/// The order the audit runs its rungs in: PT 1, IC 1, PT 2, IC 2, …, then the longer ladder's rest.
pub fn schedule(pt: &[u32], ic: &[IcRung]) -> Vec<Rung> {
    let mut out = Vec::with_capacity(pt.len() + ic.len());
    for i in 0..pt.len().max(ic.len()) {
        out.extend(pt.get(i).map(|&s| Rung::Pt(s)));
        out.extend(ic.get(i).map(|&r| Rung::Ic(r)));
    }
    out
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

/// (mean luminance − the reference's) / the reference's.
pub fn mean_bias(img: &Image, reference: &Image) -> f64 {
    let mean = |im: &Image| {
        im.data.iter().map(|v| irrcache_reference::sampling::luminance(*v) as f64).sum::<f64>()
            / im.data.len().max(1) as f64
    };
    let r = mean(reference);
    if r > 0.0 {
        (mean(img) - r) / r
    } else {
        0.0
    }
}

fn score(img: &Image, reference: &Image) -> Result<(f64, f64, f64, f64, f64, f64)> {
    let c = metrics::compare(img, reference)?;
    let mse_hdr = 10f64.powf(-c.psnr_linear / 10.0);
    let mse_png = 255.0 * 255.0 * 10f64.powf(-c.psnr_srgb8 / 10.0);
    Ok((c.psnr_linear, c.psnr_srgb8, c.flip, c.rel_mse, mse_hdr * 1e4, mse_png))
}

/// Time PT would need to reach `psnr`, interpolating log(time) over the PT runs (extrapolated past the last one
/// with MSE ∝ 1/time, i.e. +10 dB per decade).
pub fn pt_time_for_psnr(pt: &[(f64, f64, f64)], psnr: f64) -> Option<(f64, f64, bool)> {
    let mut v: Vec<(f64, f64, f64)> = pt.iter().copied().filter(|p| p.1.is_finite()).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    if v.is_empty() {
        return None;
    }
    for w in v.windows(2) {
        let (a, b) = (w[0], w[1]);
        if (a.1 <= psnr && psnr <= b.1) || (b.1 <= psnr && psnr <= a.1) {
            let f = if (b.1 - a.1).abs() > 1e-9 { (psnr - a.1) / (b.1 - a.1) } else { 0.0 };
            let t = (a.0.ln() + f * (b.0.ln() - a.0.ln())).exp();
            let spp = (a.2.ln() + f * (b.2.ln() - a.2.ln())).exp();
            return Some((t, spp, false));
        }
    }
    // outside the ladder: from its nearest end, with PT's MSE ∝ 1 / time, and marked as extrapolated (a PSNR
    // below the ladder used to be read from its top end, which overstated PT's time there)
    let lowest = v.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let highest = v.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let end = if psnr < lowest.1 { lowest } else { highest };
    let k = 10f64.powf((psnr - end.1) / 10.0);
    Some((end.0 * k, end.2 * k, true))
}

/// The time a ladder of (seconds, FLIP) runs needs for `flip`: log-time interpolation, linear in FLIP, between the
/// two rungs (in time order) whose FLIPs bracket it; None outside the ladder (FLIP has no 1/t law to extrapolate by).
/// FLIP need not fall monotonically along a noisy ladder: then the first bracketing pair in time order is taken,
/// the earliest time that reaches the FLIP.
pub fn time_for_flip(ladder: &[(f64, f64)], flip: f64) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = ladder.iter().copied().filter(|p| p.0 > 0.0 && p.1.is_finite()).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    if !flip.is_finite() {
        return None;
    }
    v.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        ((a.1 >= flip && flip >= b.1) || (a.1 <= flip && flip <= b.1)).then(|| {
            let f = if (b.1 - a.1).abs() > 1e-12 { (flip - a.1) / (b.1 - a.1) } else { 0.0 };
            (a.0.ln() + f * (b.0.ln() - a.0.ln())).exp()
        })
    })
}

/// A name from a scene as Markdown text: HTML and the table's own syntax escaped, control characters shown
/// escaped (report.md is rendered by whatever opens it).
fn md(s: &str) -> String {
    let mut o = String::new();
    for c in irrcache_reference::files::printable(s).chars() {
        match c {
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '&' => o.push_str("&amp;"),
            '|' | '*' | '_' | '`' | '[' | ']' | '\\' | '#' => {
                o.push('\\');
                o.push(c);
            }
            _ => o.push(c),
        }
    }
    o
}

/// One IC run against the PT + OIDN ladder (`vs_denoised_rows`): the ladder's time to the run's PSNR and to its
/// FLIP, each as text (a bound, `> t` or `< t`, where the run is outside the ladder) and as a ratio to the run's
/// time (the bound's where it is one: a ranking value, not a measurement).
pub struct VsDenoised {
    pub label: String,
    pub seconds: f64,
    pub psnr: f64,
    pub flip: f64,
    pub bias: Option<f64>,
    pub psnr_time: String,
    pub psnr_ratio: Option<f64>,
    pub psnr_ratio_text: String,
    pub flip_time: String,
    pub flip_ratio: Option<f64>,
    pub flip_ratio_text: String,
}

/// Each IC run (not denoised: the default render; and a final gather's denoised image, the way it is meant to be
/// used) against the strongest baseline, the PT + OIDN ladder: the time that ladder needs for the run's PSNR and
/// for its FLIP, both read off the ladder (log time, linear in dB or FLIP) and never extrapolated: a denoised
/// image's error has no 1/t law. Outside the ladder the ratio is a bound. Empty without a ladder of two rungs.
pub fn vs_denoised_rows(runs: &[Run]) -> Vec<VsDenoised> {
    let ladder: Vec<&Run> = runs.iter().filter(|r| r.method == "pt+oidn").collect();
    let ic: Vec<&Run> =
        runs.iter().filter(|r| r.method == "ic" || (r.method == "ic+oidn" && r.setting.contains("gather"))).collect();
    if ladder.len() < 2 || ic.is_empty() {
        return vec![];
    }
    let psnr_ladder: Vec<(f64, f64)> = ladder.iter().map(|r| (r.seconds, r.psnr_linear)).collect();
    let flip_ladder: Vec<(f64, f64)> = ladder.iter().map(|r| (r.seconds, r.flip)).collect();
    let (t_lo, t_hi) = ladder.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r.seconds), b.max(r.seconds)));
    let (p_lo, p_hi) = ladder
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| (a.min(r.psnr_linear), b.max(r.psnr_linear)));
    let (f_lo, f_hi) =
        ladder.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| (a.min(r.flip), b.max(r.flip)));
    // (time, ratio text, ratio): read off the ladder, or the bound where the run is outside it
    let cell = |t: Option<f64>, better: bool, worse: bool, secs: f64| -> (String, String, Option<f64>) {
        match t {
            Some(t) => (format!("{t:.2}"), format!("{:.2}×", t / secs), Some(t / secs)),
            None if better => (format!("> {t_hi:.2}"), format!("> {:.2}×", t_hi / secs), Some(t_hi / secs)),
            None if worse => (format!("< {t_lo:.2}"), format!("< {:.2}×", t_lo / secs), Some(t_lo / secs)),
            None => ("".into(), "".into(), None),
        }
    };
    ic.into_iter()
        .map(|r| {
            let tp = time_for_flip(&psnr_ladder, r.psnr_linear);
            let (psnr_time, psnr_ratio_text, psnr_ratio) =
                cell(tp, r.psnr_linear > p_hi, r.psnr_linear < p_lo, r.seconds);
            let tf = time_for_flip(&flip_ladder, r.flip);
            let (flip_time, flip_ratio_text, flip_ratio) = cell(tf, r.flip < f_lo, r.flip > f_hi, r.seconds);
            VsDenoised {
                label: if r.method == "ic+oidn" { format!("{} + OIDN", r.setting) } else { r.setting.clone() },
                seconds: r.seconds,
                psnr: r.psnr_linear,
                flip: r.flip,
                bias: r.bias,
                psnr_time,
                psnr_ratio,
                psnr_ratio_text,
                flip_time,
                flip_ratio,
                flip_ratio_text,
            }
        })
        .collect()
}

/// The table of [`vs_denoised_rows`] (report.md).
pub fn vs_denoised_table(runs: &[Run]) -> String {
    let rows = vs_denoised_rows(runs);
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from("\nThe IC runs against PT + OIDN, the strongest baseline (its time to the same PSNR and FLIP, read off its ladder, never extrapolated; a bound where the run is outside it):\n\n| IC setting | time s | PSNR lin dB | FLIP | mean bias | PT + OIDN s to same PSNR | ratio | PT + OIDN s to same FLIP | ratio |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in &rows {
        let bias = r.bias.map(|b| format!("{:+.2} %", 100.0 * b)).unwrap_or_default();
        s.push_str(&format!(
            "| {} | {:.3} | {:.2} | {:.4} | {bias} | {} | {} | {} | {} |\n",
            r.label, r.seconds, r.psnr, r.flip, r.psnr_time, r.psnr_ratio_text, r.flip_time, r.flip_ratio_text
        ));
    }
    s.push_str(&format!("\n{}\n", vs_denoised_verdict(&rows).unwrap_or_default()));
    s
}

/// One line: the IC runs that beat the strongest baseline most, by FLIP and by PSNR (None: no ladder).
pub fn vs_denoised_verdict(rows: &[VsDenoised]) -> Option<String> {
    let best = |key: fn(&VsDenoised) -> Option<f64>| {
        // (among equals the first: `max_by` keeps the last, so over the reversed rows)
        rows.iter().rev().filter(|r| key(r).is_some()).max_by(|a, b| key(a).unwrap().total_cmp(&key(b).unwrap()))
    };
    let (bf, bp) = (best(|r| r.flip_ratio)?, best(|r| r.psnr_ratio)?);
    let word = |x: f64| if x >= 1.0 { "sooner" } else { "later (PT + OIDN wins)" };
    Some(format!(
        "**Against PT + OIDN** (the strongest baseline): by FLIP the best IC run, {}, reaches its FLIP {} {}; by PSNR the best, {}, reaches its PSNR {} {}.",
        bf.label,
        bf.flip_ratio_text,
        word(bf.flip_ratio.unwrap()),
        bp.label,
        bp.psnr_ratio_text,
        word(bp.psnr_ratio.unwrap())
    ))
}

fn crop(img: &Image, x0: u32, y0: u32, w: u32, h: u32, zoom: u32) -> Image {
    let mut out = Image::new(w * zoom, h * zoom);
    for y in 0..h * zoom {
        for x in 0..w * zoom {
            out.data[(y * w * zoom + x) as usize] =
                img.get((x0 + x / zoom).min(img.width - 1), (y0 + y / zoom).min(img.height - 1));
        }
    }
    out
}

fn side_by_side(panels: &[Image]) -> Image {
    let h = panels.iter().map(|p| p.height).max().unwrap_or(1);
    let gap = 2;
    let w: u32 = panels.iter().map(|p| p.width + gap).sum::<u32>() - gap;
    let mut out = Image::new(w, h);
    let mut x0 = 0;
    for p in panels {
        for y in 0..p.height {
            for x in 0..p.width {
                out.data[(y * w + x0 + x) as usize] = p.get(x, y);
            }
        }
        x0 += p.width + gap;
    }
    out
}

fn slug(s: &str) -> String {
    crate::report::scene_slug(s)
}

/// The audit's overall progress: one step per reference half, PT run, IC run and lookup table.
struct Steps<'a> {
    progress: &'a dyn Progress,
    done: std::cell::Cell<u64>,
    total: u64,
}

impl Steps<'_> {
    fn per_scene(p: &AuditParams) -> u64 {
        2 + p.pt_ladder.len() as u64 + p.ic_ladder.len() as u64 + u64::from(p.lookups > 0)
    }
    fn next(&self, what: String) {
        self.progress.step(self.done.get(), self.total, &what);
        self.done.set(self.done.get() + 1);
    }
}

#[expect(clippy::too_many_arguments)]
fn audit_scene(
    scene: &Scene,
    path: Option<&Path>,
    out: &Path,
    p: &AuditParams,
    gpu: Option<&irrcache_gpu::GpuContext>,
    progress: &dyn Progress,
    steps: &Steps,
    quiet: bool,
) -> Result<SceneAudit> {
    let cam = scene.camera(None)?;
    let (w, h) = cam.resolution(p.width, None).map_err(anyhow::Error::msg)?;
    let caster = accel::build(scene, CasterKind::default_kind())?;
    let lights = Lights::new(scene);
    let params = PtParams { seed: p.seed, ..PtParams::default() };
    let ctx = PtContext { scene, lights: &lights, caster: caster.as_ref(), params, cache: None };
    let name = slug(&scene.name);
    let mut files = Vec::new();

    // the scene on the GPU once (its BVH build is not part of any run's time, as the CPU caster's is not)
    let gpu_scene = match gpu {
        Some(g) => Some(irrcache_gpu::GpuScene::upload(g, scene)?),
        None => None,
    };
    let dev = match (gpu, gpu_scene.as_ref()) {
        (Some(g), Some(gs)) => Device::Gpu { ctx: g, scene: gs },
        _ => Device::Cpu,
    };
    // the reference, cached by scene and settings: two independent halves (seeds), averaged; their difference
    // estimates the reference's own noise
    let t = Instant::now();
    let mut halves = Vec::new();
    let mut cached = true;
    for (k, seed) in [0xEEFu32, 0xEF0].into_iter().enumerate() {
        steps.next(format!("{}: reference half {} of {} spp", scene.name, k + 1, p.ref_spp));
        let ref_path = out.join(format!(
            "reference-{name}-{:016x}-{w}x{h}-{}spp-b{}-half{k}.exr",
            scene.hash, p.ref_spp, params.max_diffuse_bounces
        ));
        let img = match Image::read_exr(&ref_path) {
            Ok(img) if img.width == w && img.height == h => img,
            _ => {
                if !quiet {
                    eprintln!("audit {}: reference {w}x{h}, half {} of {} spp", scene.name, k + 1, p.ref_spp);
                }
                // (a cached half that was unreadable is the audit's own file, to be written again, not an input)
                irrcache_reference::files::forget_input(&ref_path);
                cached = false;
                let half_ctx = PtContext { params: PtParams { seed, ..params }, ..ctx };
                let spp = Budget::Spp((p.ref_spp / 2).max(1));
                let r = if p.reference_on_gpu {
                    let view = View::new(&cam, w, h);
                    pipeline::final_render(dev, &half_ctx, None, view, Window::full(w, h), spp, progress)?.0.image
                } else {
                    pt::render(&half_ctx, &cam, w, h, spp, progress).image
                };
                r.write_exr(&ref_path)?;
                r
            }
        };
        files.push(ref_path.file_name().unwrap().to_string_lossy().into_owned());
        halves.push(img);
    }
    let reference = Image {
        width: w,
        height: h,
        data: halves[0].data.iter().zip(&halves[1].data).map(|(a, b)| (*a + *b) * 0.5).collect(),
    };
    let reference_noise_psnr = metrics::psnr_linear(&halves[0], &halves[1]) + 10.0 * 4f64.log10();
    let reference_seconds = t.elapsed().as_secs_f64();
    // the viewer's images (report.html): the reference, and every run's image, ×16 difference and FLIP map
    crate::report::write_reference_view(out, &scene.name, &reference)?;
    // each ladder's runs in ladder order
    let mut pt_runs: Vec<Run> = Vec::new();
    let mut runs: Vec<Run> = Vec::new();
    let mut images: Vec<(String, f64, Image)> = Vec::new();

    // PT rungs (and PT + OIDN on the same images) and IC rungs, interleaved (`schedule`): this machine's speed
    // drifts over minutes, and one ladder run after the other would carry that drift into every ratio between them
    let (aov_albedo, aov_normal) = crate::denoise::aovs(scene, caster.as_ref(), &cam, w, h);
    let mut ic_runs: Vec<(usize, Image, f32)> = Vec::new();
    for (order, job) in schedule(&p.pt_ladder, &p.ic_ladder).into_iter().enumerate() {
        let clock = CpuClock::now();
        // (process CPU seconds, steal share) from the rung's start to now
        let used = || clock.zip(CpuClock::now()).map(|(a, b)| a.since(&b));
        if let Rung::Pt(spp) = job {
            steps.next(format!("{}: PT {spp} spp", scene.name));
            let t = Instant::now();
            let (r, _) = pipeline::final_render(
                dev,
                &ctx,
                None,
                View::new(&cam, w, h),
                Window::full(w, h),
                Budget::Spp(spp),
                progress,
            )?;
            let (img, rays_ps, sps) = (r.image, r.stats.rays_per_second, r.stats.samples_per_second);
            let secs = t.elapsed().as_secs_f64();
            let os_pt = used();
            // a baseline rung (PT, or PT + OIDN on the same image): scored, viewed, no IC fields
            let mut baseline = |method: &str, image: &Image, seconds: f64, os: Option<(f64, f64)>| -> Result<()> {
                let (pl, ps, fl, rm, eh, ep) = score(image, &reference)?;
                crate::report::write_views(out, &scene.name, method, &format!("{spp} spp"), image, &reference)?;
                pt_runs.push(Run {
                    method: method.into(),
                    setting: format!("{spp} spp"),
                    seconds,
                    seconds_build: 0.0,
                    seconds_render: seconds,
                    spp_mean: spp as f64,
                    psnr_linear: pl,
                    psnr_linear_corrected: pl,
                    psnr_srgb8: ps,
                    flip: fl,
                    rel_mse: rm,
                    sq_error_hdr: eh,
                    sq_error_png: ep,
                    records: None,
                    samples_per_record: None,
                    rays_per_second: rays_ps,
                    samples_per_second: sps,
                    insert_share: None,
                    breakdown: None,
                    baseline_seconds_same_psnr: None,
                    baseline_extrapolated: None,
                    acceleration: None,
                    baseline_seconds_same_flip: None,
                    acceleration_flip: None,
                    order,
                    cpu_seconds: os.map(|o| o.0),
                    steal: os.map(|o| o.1),
                    bias: Some(mean_bias(image, &reference)),
                });
                Ok(())
            };
            baseline("pt", &img, secs, os_pt)?;
            if crate::denoise::available() {
                let td = Instant::now();
                let dn = crate::denoise::denoise(&img, &aov_albedo, &aov_normal)?;
                baseline("pt+oidn", &dn, secs + td.elapsed().as_secs_f64(), used())?;
            }
            images.push((format!("pt {spp} spp"), secs, img));
        }
        if let Rung::Ic(rung @ IcRung { accuracy: acc, spp, rays, scale, kappa, refine, time, densify, gather }) = job {
            let rays_note = rays.map(|r| format!(", {r} rays")).unwrap_or_default()
                + &scale.map(|x| format!(", built at {x}×")).unwrap_or_default()
                + &kappa.map(|k| format!(", κ {k}")).unwrap_or_default()
                + &refine.map(|k| format!(", refine {k}")).unwrap_or_default();
            steps.next(match time {
                Some(t) => format!("{}: IC, time {t} s", scene.name),
                None => format!("{}: IC accuracy {acc}, {spp} spp{rays_note}", scene.name),
            });
            let mut bp = BuildParams::default();
            bp.ic.accuracy = acc;
            bp.ic.seed = p.seed;
            bp.ic.reuse_group = p.reuse_group();
            bp.ic.brightness = p.brightness();
            if let Some(r) = rays {
                bp.ic.initial_rays = r;
            }
            if let Some(x) = scale {
                bp.resolution_scale = x;
            }
            if let Some(k) = kappa {
                bp.ic.kappa = k;
            }
            if let Some(g) = gather {
                bp.ic.gather = g;
                if rays.is_none() {
                    bp.ic.initial_rays = irrcache_reference::ic::record::default_first_round_rays(g);
                }
            }
            if let Some(t) = time {
                bp = pipeline::build_params_for(&bp, Budget::Time { seconds: t as f64, max_spp: spp });
            }
            let t = Instant::now();
            let t_start = t;
            let dump = out.join(format!(
                "dump-{name}-ic{acc}{}{}{}{}",
                rays.map(|r| format!("-r{r}")).unwrap_or_default(),
                scale.map(|x| format!("-s{x}")).unwrap_or_default(),
                kappa.map(|k| format!("-k{k}")).unwrap_or_default(),
                time.map(|k| format!("-t{k}")).unwrap_or_default()
                    + &refine.map(|k| format!("-f{k}")).unwrap_or_default()
                    + &densify.map(|k| format!("-d{k}")).unwrap_or_default()
                    + &gather.map(|k| format!("-g{k}")).unwrap_or_default()
            ));
            let before = gpu.map(|g| g.stage_seconds.lock().unwrap().clone());
            // the build and the final render on the audit's device (GPU: every stage but insertion)
            let (mut cache, _g, st) =
                pipeline::build_cache(dev, &ctx, View::new(&cam, w, h), &bp, Some(&dump), progress)?;
            // the anytime cache's improvement, as `render --spp` (or `--time`) runs it
            let tr = Instant::now();
            let budget = match time {
                Some(t) => Budget::Time { seconds: t as f64, max_spp: spp },
                None => Budget::Spp(spp),
            };
            pipeline::improve_for_budget(
                dev,
                &ctx,
                View::new(&cam, w, h),
                &bp,
                &mut cache,
                budget,
                t_start,
                rung.refine_share(),
                densify.unwrap_or(irrcache_reference::ic::refine::DENSIFY_SHARE),
                st.seconds_total,
                pipeline::evaluation_rate(&st),
                progress,
            )?;
            let budget = match time {
                Some(t) => {
                    Budget::Time { seconds: (t as f64 - t_start.elapsed().as_secs_f64()).max(1e-3), max_spp: spp }
                }
                None => Budget::Spp(spp),
            };
            let seconds_refine = tr.elapsed().as_secs_f64();
            let (r, _) = pipeline::final_render(
                dev,
                &ctx,
                Some((&cache, p.final_params)),
                View::new(&cam, w, h),
                Window::full(w, h),
                budget,
                progress,
            )?;
            let seconds_build = st.seconds_total;
            let secs = t.elapsed().as_secs_f64();
            let os_ic = used();
            let gpu_stage_seconds = gpu.zip(before).map(|(g, b)| {
                let now = g.stage_seconds.lock().unwrap().clone();
                now.into_iter()
                    .map(|(k, v)| (k.clone(), v - b.get(&k).copied().unwrap_or(0.0)))
                    .filter(|(_, d)| *d > 0.0)
                    .collect()
            });
            let (pl, ps, fl, rm, eh, ep) = score(&r.image, &reference)?;
            let setting = match time {
                Some(t) => format!(
                    "time {t} s{}{}{}",
                    refine.map(|r| format!(", refine {r}")).unwrap_or_default(),
                    densify.map(|d| format!(", densify {d}")).unwrap_or_default(),
                    gather.map(|g| format!(", gather {g}")).unwrap_or_default()
                ),
                None => format!("accuracy {acc}, {spp} spp{rays_note}"),
            };
            crate::report::write_views(out, &scene.name, "ic", &setting, &r.image, &reference)?;
            runs.push(Run {
                method: "ic".into(),
                setting: setting.clone(),
                seconds: secs,
                seconds_build,
                seconds_render: r.stats.seconds_render,
                spp_mean: r.stats.spp_mean,
                psnr_linear: pl,
                psnr_linear_corrected: pl,
                psnr_srgb8: ps,
                flip: fl,
                rel_mse: rm,
                sq_error_hdr: eh,
                sq_error_png: ep,
                records: Some(cache.records.len()),
                samples_per_record: Some(irrcache_reference::ic::refine::mean_samples(&cache)),
                rays_per_second: r.stats.rays_per_second,
                samples_per_second: r.stats.samples_per_second,
                insert_share: Some(st.seconds_insert / st.seconds_total.max(1e-9)),
                breakdown: Some(Breakdown {
                    evaluate: st.seconds_evaluate,
                    insert: st.seconds_insert,
                    other_build: st.seconds_other,
                    refine: seconds_refine,
                    render: r.stats.seconds_render,
                    lookups: r.stats.ic_lookups,
                    misses: r.stats.ic_misses,
                    gpu_stage_seconds,
                }),
                baseline_seconds_same_psnr: None,
                baseline_extrapolated: None,
                acceleration: None,
                baseline_seconds_same_flip: None,
                acceleration_flip: None,
                order,
                cpu_seconds: os_ic.map(|o| o.0),
                steal: os_ic.map(|o| o.1),
                bias: Some(mean_bias(&r.image, &reference)),
            });
            let idx = runs.len() - 1;
            if crate::denoise::available() {
                // IC + OIDN: the IC image denoised with the same first-hit AOVs as PT + OIDN
                let td = Instant::now();
                let dn = crate::denoise::denoise(&r.image, &aov_albedo, &aov_normal)?;
                let secs_d = secs + td.elapsed().as_secs_f64();
                let os_d = used();
                let (pl, ps, fl, rm, eh, ep) = score(&dn, &reference)?;
                crate::report::write_views(out, &scene.name, "ic+oidn", &setting, &dn, &reference)?;
                let run = Run {
                    method: "ic+oidn".into(),
                    seconds: secs_d,
                    seconds_render: r.stats.seconds_render + (secs_d - secs),
                    psnr_linear: pl,
                    psnr_linear_corrected: pl,
                    psnr_srgb8: ps,
                    flip: fl,
                    rel_mse: rm,
                    sq_error_hdr: eh,
                    sq_error_png: ep,
                    breakdown: None,
                    cpu_seconds: os_d.map(|o| o.0),
                    steal: os_d.map(|o| o.1),
                    bias: Some(mean_bias(&dn, &reference)),
                    ..runs[idx].clone()
                };
                runs.push(run);
            }
            ic_runs.push((idx, r.image.clone(), acc));
            images.push((format!("ic {acc}"), secs, r.image));
        }
    }
    // the report lists PT's rungs first, then IC's, as before the interleaving
    let offset = pt_runs.len();
    pt_runs.append(&mut runs);
    let mut runs = pt_runs;
    let ic_runs: Vec<(usize, Image, f32)> = ic_runs.into_iter().map(|(i, img, a)| (i + offset, img, a)).collect();
    // Table 2 from the best IC run
    // MSE(X, ref) = MSE(X, truth) + MSE(ref noise) for independent noise: take the reference's share out
    let noise_mse = 10f64.powf(-reference_noise_psnr / 10.0);
    for r in runs.iter_mut() {
        let mse = 10f64.powf(-r.psnr_linear / 10.0);
        r.psnr_linear_corrected = -10.0 * (mse - noise_mse).max(mse * 1e-3).log10();
    }
    let pt_pts: Vec<(f64, f64, f64)> =
        runs.iter().filter(|r| r.method == "pt").map(|r| (r.seconds, r.psnr_linear, r.spp_mean)).collect();
    let oidn_pts: Vec<(f64, f64, f64)> =
        runs.iter().filter(|r| r.method == "pt+oidn").map(|r| (r.seconds, r.psnr_linear, r.spp_mean)).collect();
    let flip_ladder =
        |m: &str| -> Vec<(f64, f64)> { runs.iter().filter(|r| r.method == m).map(|r| (r.seconds, r.flip)).collect() };
    let (pt_flip, oidn_flip) = (flip_ladder("pt"), flip_ladder("pt+oidn"));
    for r in runs.iter_mut() {
        let (ladder, flips) = match r.method.as_str() {
            "ic" => (&pt_pts, &pt_flip),
            "ic+oidn" => (&oidn_pts, &oidn_flip),
            _ => continue,
        };
        if let Some((t, _, extra)) = pt_time_for_psnr(ladder, r.psnr_linear) {
            r.baseline_seconds_same_psnr = Some(t);
            r.baseline_extrapolated = Some(extra);
            r.acceleration = Some(t / r.seconds);
        }
        if let Some(t) = time_for_flip(flips, r.flip) {
            r.baseline_seconds_same_flip = Some(t);
            r.acceleration_flip = Some(t / r.seconds);
        }
    }
    // Table 2 and the figures: the IC run that pays most (the highest acceleration; the highest PSNR if none
    // could be scored)
    let key = |i: usize| runs[i].acceleration.filter(|a| a.is_finite()).unwrap_or(0.0);
    let best_ic = ic_runs
        .into_iter()
        .max_by(|a, b| key(a.0).total_cmp(&key(b.0)).then(runs[a.0].psnr_linear.total_cmp(&runs[b.0].psnr_linear)));
    let pt_fast = runs.iter().rfind(|r| r.method == "pt");
    let table2 = best_ic.as_ref().map(|(i, _, _)| {
        let ic = &runs[*i];
        let (tp, spp, extra) = pt_time_for_psnr(&pt_pts, ic.psnr_linear).unwrap_or((f64::NAN, f64::NAN, true));
        Table2 {
            setting: ic.setting.clone(),
            psnr_linear: ic.psnr_linear,
            psnr_linear_corrected: ic.psnr_linear_corrected,
            triangles: scene.triangles.len(),
            rays_per_second: pt_fast.map_or(0.0, |r| r.rays_per_second),
            samples_per_second: pt_fast.map_or(0.0, |r| r.samples_per_second),
            ic_records: ic.records.unwrap_or(0),
            ic_seconds: ic.seconds_build,
            render_seconds: ic.seconds_render,
            total_seconds: ic.seconds,
            pt_seconds_same_psnr: tp,
            pt_same_psnr_extrapolated: extra,
            acceleration: tp / ic.seconds,
            sq_error_hdr: ic.sq_error_hdr,
            sq_error_png: ic.sq_error_png,
            psnr_srgb8: ic.psnr_srgb8,
            pt_spp_same_psnr: spp,
            samples_per_record: ic.samples_per_record.unwrap_or(0.0),
            cpu_share: ic.insert_share.unwrap_or(0.0),
        }
    });
    // figures: equal-time crops (Fig. 3), ×16 difference (Fig. 4), record positions (Fig. 5)
    if let Some((i, ic_img, acc)) = &best_ic {
        let t_ic = runs[*i].seconds;
        let (_, _, pt_img) = images
            .iter()
            .filter(|(n, _, _)| n.starts_with("pt"))
            .min_by(|a, b| (a.1.ln() - t_ic.ln()).abs().total_cmp(&(b.1.ln() - t_ic.ln()).abs()))
            .unwrap();
        let (cw, ch) = ((w / 2).max(1), (h / 2).max(1));
        let zoom = (256 / cw.max(1)).clamp(1, 8);
        let fig3 = side_by_side(&[
            crop(&reference, w / 4, h / 4, cw, ch, zoom),
            crop(pt_img, w / 4, h / 4, cw, ch, zoom),
            crop(ic_img, w / 4, h / 4, cw, ch, zoom),
        ]);
        let f = format!("fig3-equal-time-{name}.png");
        fig3.write_png(&out.join(&f), 0.0)?;
        files.push(f);
        let f = format!("fig4-diff16-{name}.png");
        metrics::difference(ic_img, &reference, 16.0)?.write_png(&out.join(&f), 0.0)?;
        files.push(f);
        let f = format!("ic-{name}.png");
        ic_img.write_png(&out.join(&f), 0.0)?;
        files.push(f);
        let f = format!("reference-{name}.png");
        reference.write_png(&out.join(&f), 0.0)?;
        files.push(f);
        // the record positions of the best run's last pass
        let dump = out.join(format!("dump-{name}-ic{acc}"));
        if let Some(last) = std::fs::read_dir(&dump).ok().and_then(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("records_pass"))
                .max_by_key(|n| {
                    n.trim_start_matches("records_pass").trim_end_matches(".png").parse::<u32>().unwrap_or(0)
                })
        }) {
            let f = format!("fig5-records-{name}.png");
            // read as a regular file (a planted link to a device or a FIFO is refused) and written by the one
            // temporary-then-rename writer
            let src = dump.join(&last);
            if !std::fs::symlink_metadata(&src).is_ok_and(|m| m.file_type().is_file()) {
                bail!("{}: not a regular file the build wrote (a link or something planted); refusing to copy it into the report", src.display());
            }
            let bytes = irrcache_reference::files::read_regular(&src, irrcache_reference::files::memory_limit())
                .map_err(|e| anyhow::anyhow!("{}: {e}", src.display()))?;
            irrcache_reference::image::write_file_atomic(&out.join(&f), &bytes)?;
            files.push(f);
        }
    }
    if p.lookups > 0 {
        steps.next(format!("{}: Table 1, {} lookups", scene.name, p.lookups));
    }
    let table1 = if p.lookups > 0 {
        Some(bench::lookups(
            scene,
            &cam,
            w.max(64),
            (h * w.max(64) / w).max(1),
            2,
            p.lookups,
            128,
            CasterKind::default_kind(),
        )?)
    } else {
        None
    };
    Ok(SceneAudit {
        scene: scene.name.clone(),
        path: path.map(|p| p.display().to_string()),
        triangles: scene.triangles.len(),
        width: w,
        height: h,
        reference_spp: p.ref_spp,
        reference_seconds,
        reference_cached: cached,
        reference_noise_psnr,
        runs,
        table1,
        table2,
        files,
    })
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

/// How the cache's cost grows with pixels: per scene and width, the IC run of that width's ladder that pays most
/// (its Table 2 row), against the PT ladder at the same width.
pub fn resolution_table(r: &AuditReport) -> String {
    let mut s = String::from("\n## Resolution table: the best IC run of each width's ladder against PT at that width\n\n| scene | size | pixels | IC run | records | pixels per record | samples per record | build s | final render s | total s | PSNR lin dB (ref. noise removed) | reference noise dB | PT time to same PSNR s | acceleration |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for sc in &r.scenes {
        let mut rows: Vec<&SceneAudit> =
            std::iter::once(sc).chain(r.resolutions.iter().filter(|x| x.scene == sc.scene)).collect();
        rows.sort_by_key(|x| x.width);
        for a in rows {
            let Some(t) = &a.table2 else { continue };
            let px = a.width as f64 * a.height as f64;
            s.push_str(&format!(
                "| {} | {}×{} | {} | {} | {} | {:.1} | {:.0} | {} | {} | {} | {} ({}) | {:.1} | {}{} | {}× |\n",
                a.scene,
                a.width,
                a.height,
                px,
                t.setting,
                t.ic_records,
                px / t.ic_records.max(1) as f64,
                t.samples_per_record,
                f(t.ic_seconds, 2),
                f(t.render_seconds, 2),
                f(t.total_seconds, 2),
                f(t.psnr_linear, 2),
                f(t.psnr_linear_corrected, 2),
                a.reference_noise_psnr,
                f(t.pt_seconds_same_psnr, 2),
                if t.pt_same_psnr_extrapolated { " (extrapolated)" } else { "" },
                f(t.acceleration, 2)
            ));
        }
    }
    s
}

fn f(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else {
        "—".into()
    }
}

/// Steal above this share of the machine's CPU time during a run is named in the report: its times are then
/// slower than the machine's own speed.
pub const STEAL_WARNING: f64 = 0.05;

/// The runs in the order they ran (the interleaved schedule), with their CPU seconds and the steal meanwhile, and a
/// warning line where steal reached `STEAL_WARNING`.
pub fn run_clock_table(runs: &[Run]) -> String {
    let mut order: Vec<&Run> = runs.iter().collect();
    order.sort_by_key(|r| r.order);
    let mut s = String::from("\nThe runs in the order they ran (PT and IC rungs interleaved), with the process's CPU time and the share of the machine's CPU time the hypervisor stole meanwhile:\n\n| order | method | setting | time s | CPU s | CPU / time | steal |\n|---|---|---|---|---|---|---|\n");
    for r in &order {
        let (cpu, ratio) = match r.cpu_seconds {
            Some(c) => (f(c, 2), f(c / r.seconds.max(1e-9), 2)),
            None => (String::new(), String::new()),
        };
        let steal = r.steal.map_or(String::new(), |x| format!("{:.1} %", 100.0 * x));
        s.push_str(&format!(
            "| {} | {} | {} | {} | {cpu} | {ratio} | {steal} |\n",
            r.order + 1,
            r.method,
            r.setting,
            f(r.seconds, 3)
        ));
    }
    if let Some(worst) = runs
        .iter()
        .filter(|r| r.steal.is_some_and(|x| x >= STEAL_WARNING))
        .max_by(|a, b| a.steal.unwrap().total_cmp(&b.steal.unwrap()))
    {
        s.push_str(&format!("\n**Steal reached {:.0} %** (during {} {}): the times of this sitting are slower than the machine, and ratios between runs with different steal are uncertain.\n", 100.0 * worst.steal.unwrap(), worst.method, worst.setting));
    }
    s
}

pub fn markdown(r: &AuditReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "# irrcache audit\n\nMachine: {} ({} logical CPUs, {} threads), {}. Device: {}. Backend: {:?}.\n\n",
        r.machine.cpu, r.machine.logical_cpus, r.machine.threads, r.machine.os, r.device, r.backend
    ));
    s.push_str(&format!("Settings: width {} px, reference {} spp, PT ladder {:?} spp, IC ladder (record accuracy, final spp[, first-round rays[, build scale[, κ]]]) {}, path reuse {}, record density weighted by brightness^{}, seed {}. {}\n\n", r.params.width, r.params.ref_spp, r.params.pt_ladder, r.params.ic_ladder.iter().map(IcRung::label).collect::<Vec<_>>().join(", "), match r.params.reuse_group() { 0 | 1 => "off".to_string(), g => format!("in groups of {g} on batches whose records' mean relative standard error is at least {}", irrcache_reference::ic::record::REUSE_MIN_ERROR) }, r.params.brightness(), r.params.seed, r.denoiser));
    s.push_str("Image viewer (every run beside the reference, split, zoom, exposure, ×16 difference and FLIP maps): [report.html](report.html).\n\n");
    s.push_str("Charts: [psnr-vs-time.svg](psnr-vs-time.svg) ([png](psnr-vs-time.png)), [flip-vs-time.svg](flip-vs-time.svg) ([png](flip-vs-time.png)).\n\n");
    s.push_str("## Table 1: 100k–1M lookups, validity-radius clamping off vs on (neighbour clamping on in both)\n\n| scene | records | off ns/lookup | on ns/lookup | acceleration | visited off/on | PSNR cost dB |\n|---|---|---|---|---|---|---|\n");
    for sc in &r.scenes {
        if let Some(t) = &sc.table1 {
            s.push_str(&format!(
                "| {} | {} | {:.0} | {:.0} | {:.1}× | {:.0} / {:.0} | {:.2} |\n",
                md(&sc.scene),
                t.runs[0].records,
                t.runs[0].ns_per_lookup,
                t.runs[1].ns_per_lookup,
                t.speedup,
                t.runs[0].visited_per_lookup,
                t.runs[1].visited_per_lookup,
                t.psnr_cost_db
            ));
        }
    }
    s.push_str("\n## Table 2: IC against PT (the IC run of the ladder with the highest acceleration)\n\n| scene | triangles | PT rays/s / samples/s | IC records | IC time s | render s | total s | PT time to same PSNR s | acceleration | sq. error hdr×1e4 / png | PSNR (png) | PT spp for that PSNR | samples per record | CPU share (insertion) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for sc in &r.scenes {
        if let Some(t) = &sc.table2 {
            s.push_str(&format!(
                "| {} | {} | {:.2}M / {:.2}M | {} | {} | {} | {} | {}{} | {}× | {} / {} | {} | {} | {:.0} | {:.1} % |\n",
                md(&sc.scene), t.triangles, t.rays_per_second / 1e6, t.samples_per_second / 1e6, t.ic_records, f(t.ic_seconds, 2), f(t.render_seconds, 2), f(t.total_seconds, 2),
                f(t.pt_seconds_same_psnr, 2), if t.pt_same_psnr_extrapolated { " (extrapolated)" } else { "" }, f(t.acceleration, 2), f(t.sq_error_hdr, 2), f(t.sq_error_png, 2), f(t.psnr_srgb8, 2), f(t.pt_spp_same_psnr, 0), t.samples_per_record, 100.0 * t.cpu_share
            ));
        }
    }
    if !r.resolutions.is_empty() {
        s.push_str(&resolution_table(r));
    }
    for sc in &r.scenes {
        s.push_str(&format!("\n## {} ({} triangles, {}×{}; reference {} spp{}, its own noise {:.1} dB)\n\n| method | setting | time s | PSNR lin dB | PSNR lin dB, ref. noise removed | PSNR png dB | FLIP | relMSE | spp | records | baseline s to same PSNR | acceleration | baseline s to same FLIP | acceleration by FLIP |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n", md(&sc.scene), sc.triangles, sc.width, sc.height, sc.reference_spp, if sc.reference_cached { ", cached" } else { "" }, sc.reference_noise_psnr));
        for run in &sc.runs {
            let base = run.baseline_seconds_same_psnr.map_or(String::new(), |t| {
                format!("{}{}", f(t, 2), if run.baseline_extrapolated == Some(true) { " (extrapolated)" } else { "" })
            });
            let acc = run.acceleration.map_or(String::new(), |a| format!("{a:.2}×"));
            // an IC run whose FLIP lies outside the baseline's ladder says so
            let (bf, af) = match (run.baseline_seconds_same_flip, run.acceleration_flip) {
                (Some(t), Some(a)) => (f(t, 2), format!("{a:.2}×")),
                _ if run.method.starts_with("ic") => ("outside the ladder".to_string(), String::new()),
                _ => (String::new(), String::new()),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {} | {base} | {acc} | {bf} | {af} |\n",
                run.method,
                run.setting,
                f(run.seconds, 3),
                f(run.psnr_linear, 2),
                f(run.psnr_linear_corrected, 2),
                f(run.psnr_srgb8, 2),
                f(run.flip, 4),
                f(run.rel_mse, 5),
                run.spp_mean,
                run.records.map_or("".into(), |n| n.to_string())
            ));
        }
        s.push_str(&vs_denoised_table(&sc.runs));
        s.push_str(&run_clock_table(&sc.runs));
        s.push_str("\nTime breakdown of the IC runs (§3.9): evaluate / insert / other build / refine / final render, lookups (misses)\n\n");
        for run in sc.runs.iter().filter(|r| r.breakdown.is_some()) {
            let b = run.breakdown.as_ref().unwrap();
            let tot = (b.evaluate + b.insert + b.other_build + b.refine + b.render).max(1e-9);
            s.push_str(&format!("- {}: evaluate {:.0} %, insert {:.0} %, other {:.0} %, refine {:.0} %, render {:.0} % of {:.2} s; {} lookups ({} misses)\n", run.setting, 100.0 * b.evaluate / tot, 100.0 * b.insert / tot, 100.0 * b.other_build / tot, 100.0 * b.refine / tot, 100.0 * b.render / tot, tot, b.lookups, b.misses));
            if let Some(g) = &b.gpu_stage_seconds {
                let total: f64 = g.values().sum::<f64>().max(1e-12);
                let parts: Vec<String> =
                    g.iter().map(|(k, v)| format!("{k} {v:.3} s ({:.0} %)", 100.0 * v / total)).collect();
                s.push_str(&format!("  - GPU time by stage: {}\n", parts.join(", ")));
            }
        }
        s.push('\n');
        for fl in &sc.files {
            if fl.ends_with(".png") {
                s.push_str(&format!("![{fl}]({fl}) "));
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::{pt_time_for_psnr, run_clock_table, schedule, time_for_flip, vs_denoised_table, IcRung, Run, Rung};

    #[test]
    fn ic_runs_are_read_off_the_denoised_ladder() {
        let run = |method: &str, seconds: f64, psnr: f64, flip: f64| Run {
            method: method.into(),
            setting: format!("{method} {seconds}"),
            seconds,
            seconds_build: 0.0,
            seconds_render: seconds,
            spp_mean: 1.0,
            psnr_linear: psnr,
            psnr_linear_corrected: psnr,
            psnr_srgb8: psnr,
            flip,
            rel_mse: 0.1,
            sq_error_hdr: 1.0,
            sq_error_png: 1.0,
            records: None,
            samples_per_record: None,
            rays_per_second: 1.0,
            samples_per_second: 1.0,
            insert_share: None,
            breakdown: None,
            baseline_seconds_same_psnr: None,
            baseline_extrapolated: None,
            acceleration: None,
            baseline_seconds_same_flip: None,
            acceleration_flip: None,
            order: 0,
            cpu_seconds: None,
            steal: None,
            bias: None,
        };
        let mut runs = vec![
            run("pt", 1.0, 20.0, 0.2),
            run("pt+oidn", 1.0, 30.0, 0.10),
            run("pt+oidn", 4.0, 40.0, 0.05),
            run("ic", 1.0, 35.0, 0.075),
            run("ic", 2.0, 45.0, 0.2),
            run("ic+oidn", 2.0, 45.0, 0.2),
        ];
        runs[3].bias = Some(0.0025);
        let t = vs_denoised_table(&runs);
        // 35 dB and FLIP 0.075 are half way along the ladder in log time: 2 s, twice the IC's 1 s
        assert!(t.contains("| ic 1 | 1.000 | 35.00 | 0.0750 | +0.25 % | 2.00 | 2.00× | 2.00 | 2.00× |"), "{t}");
        // above the ladder's PSNR: a lower bound; worse than its first FLIP: an upper bound
        assert!(t.contains("| ic 2 | 2.000 | 45.00 | 0.2000 |  | > 4.00 | > 2.00× | < 1.00 | < 0.50× |"), "{t}");
        assert!(!t.contains("ic+oidn"), "only the plain IC runs, and a gather's denoised one: {t}");
        let mut g = run("ic+oidn", 1.0, 35.0, 0.075);
        g.setting = "time 1 s, gather 1".into();
        runs.push(g);
        assert!(
            vs_denoised_table(&runs)
                .contains("| time 1 s, gather 1 + OIDN | 1.000 | 35.00 | 0.0750 |  | 2.00 | 2.00× |"),
            "a gather's denoised image is compared"
        );
        assert_eq!(vs_denoised_table(&runs[..1]), "", "no ladder, no table");
        // the verdict names the best run by each measure, and says who wins
        let v = super::vs_denoised_verdict(&super::vs_denoised_rows(&runs)).unwrap();
        assert!(v.contains("by FLIP the best IC run, ic 1, reaches its FLIP 2.00× sooner"), "{v}");
        assert!(v.contains("by PSNR the best, ic 1, reaches its PSNR 2.00× sooner"), "{v}");
        assert!(vs_denoised_table(&runs).contains(&v), "the table carries the verdict");
        let losing =
            vec![run("pt+oidn", 1.0, 30.0, 0.10), run("pt+oidn", 4.0, 40.0, 0.05), run("ic", 4.0, 35.0, 0.075)];
        let v = super::vs_denoised_verdict(&super::vs_denoised_rows(&losing)).unwrap();
        assert!(v.contains("0.50× later (PT + OIDN wins)"), "{v}");
        assert!(super::vs_denoised_verdict(&super::vs_denoised_rows(&runs[..1])).is_none());
    }

    #[test]
    fn rungs_run_interleaved_and_the_clock_table_warns_of_steal() {
        let (a, b) = (IcRung::new(0.2, 16), IcRung::new(0.1, 64));
        assert_eq!(
            schedule(&[4, 16, 64], &[a, b]),
            [Rung::Pt(4), Rung::Ic(a), Rung::Pt(16), Rung::Ic(b), Rung::Pt(64)]
        );
        assert_eq!(schedule(&[4], &[a, b]), [Rung::Pt(4), Rung::Ic(a), Rung::Ic(b)]);
        assert_eq!(schedule(&[], &[]), []);
        let run = |method: &str, order: usize, steal: Option<f64>| Run {
            method: method.into(),
            setting: format!("s{order}"),
            seconds: 2.0,
            seconds_build: 0.0,
            seconds_render: 2.0,
            spp_mean: 1.0,
            psnr_linear: 30.0,
            psnr_linear_corrected: 30.0,
            psnr_srgb8: 30.0,
            flip: 0.1,
            rel_mse: 0.1,
            sq_error_hdr: 1.0,
            sq_error_png: 1.0,
            records: None,
            samples_per_record: None,
            rays_per_second: 1.0,
            samples_per_second: 1.0,
            insert_share: None,
            breakdown: None,
            baseline_seconds_same_psnr: None,
            baseline_extrapolated: None,
            acceleration: None,
            baseline_seconds_same_flip: None,
            acceleration_flip: None,
            order,
            cpu_seconds: steal.map(|_| 3.0),
            steal,
            bias: None,
        };
        // listed by order, not by the report's PT-first order
        let t = run_clock_table(&[run("pt", 0, Some(0.01)), run("pt", 2, Some(0.02)), run("ic", 1, Some(0.0))]);
        let (p0, i1, p2) = (
            t.find("| 1 | pt | s0 |").unwrap(),
            t.find("| 2 | ic | s1 |").unwrap(),
            t.find("| 3 | pt | s2 |").unwrap(),
        );
        assert!(p0 < i1 && i1 < p2, "{t}");
        assert!(t.contains("| 1 | pt | s0 | 2.000 | 3.00 | 1.50 | 1.0 % |") && !t.contains("Steal reached"), "{t}");
        let t = run_clock_table(&[run("pt", 0, Some(0.12)), run("ic", 1, Some(0.3)), run("pt", 2, None)]);
        assert!(
            t.contains("**Steal reached 30 %** (during ic s1)") && t.contains("| 3 | pt | s2 | 2.000 |  |  |  |"),
            "{t}"
        );
    }

    #[test]
    fn flip_time_is_read_off_the_ladder_and_never_extrapolated() {
        // (seconds, FLIP): FLIP falls with time
        let ladder = [(4.0, 0.03), (1.0, 0.05), (16.0, 0.02)];
        let t = time_for_flip(&ladder, 0.04).unwrap();
        assert!((t - 2.0).abs() < 1e-9, "halfway in FLIP between 1 s and 4 s: 2 s in log time ({t})");
        assert!((time_for_flip(&ladder, 0.02).unwrap() - 16.0).abs() < 1e-9);
        assert_eq!(time_for_flip(&ladder, 0.01), None, "better than the best rung: outside the ladder");
        assert_eq!(time_for_flip(&ladder, 0.06), None, "worse than the first rung");
        assert_eq!(time_for_flip(&ladder, f64::NAN), None);
    }

    #[test]
    fn pt_time_is_read_off_the_ladder_and_extrapolated_from_its_nearest_end() {
        // (seconds, PSNR, spp): each 4× the time is +6 dB
        let ladder = [(1.0, 40.0, 16.0), (4.0, 46.0, 64.0), (16.0, 52.0, 256.0)];
        let (t, spp, extra) = pt_time_for_psnr(&ladder, 43.0).unwrap();
        assert!((t - 2.0).abs() < 1e-9 && (spp - 32.0).abs() < 1e-9 && !extra, "inside: log-time interpolation");
        let (t, _, extra) = pt_time_for_psnr(&ladder, 55.0).unwrap();
        assert!((t - 32.0).abs() < 0.1 && extra, "above: MSE ∝ 1/t from the top end ({t})");
        let (t, _, extra) = pt_time_for_psnr(&ladder, 37.0).unwrap();
        assert!((t - 0.5).abs() < 0.01 && extra, "below: from the bottom end, not the top ({t})");
    }
}
