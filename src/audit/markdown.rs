//! report.md: the audit's tables (Table 1, Table 2, the resolution table, each scene's runs, the IC runs against PT +
//! OIDN, the runs in the order they ran) and the time breakdowns, as Markdown.
use super::ladder::IcRung;
use super::score::{vs_denoised_rows, vs_denoised_verdict};
use super::types::{AuditReport, Run, SceneAudit};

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
        s.push_str(&format!("\n**Steal reached {:.0} %** (during {} {}): this run's times are slower than the machine's, and ratios between runs with different steal are uncertain.\n", 100.0 * worst.steal.unwrap(), worst.method, worst.setting));
    }
    s
}

pub fn markdown(r: &AuditReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "# irrcache audit\n\nMachine: {} ({} logical CPUs, {} threads), {}. Device: {}. Backend: {:?}.\n\n",
        r.machine.cpu, r.machine.logical_cpus, r.machine.threads, r.machine.os, r.device, r.backend
    ));
    s.push_str(&format!("Settings: width {} px, reference {} spp, PT ladder {:?} spp, IC ladder (record accuracy, final spp[, first-round rays[, build scale[, κ]]]) {}, path reuse {}, record density weighted by brightness^{}, seed {}; parameters {} (docs/parameters.md). {}\n\n", r.params.width, r.params.ref_spp, r.params.pt_ladder, r.params.ic_ladder.iter().map(IcRung::label).collect::<Vec<_>>().join(", "), match r.params.config.ic.reuse_group { 0 | 1 => "off".to_string(), g => format!("in groups of {g} on batches whose records' mean relative standard error is at least {}", r.params.config.ic.reuse_min_error) }, r.params.config.ic.brightness, r.params.seed, changed_keys(&r.params.config), r.denoiser));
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

/// The parameters an audit ran with, as the keys that differ from the default config (`--set` form).
fn changed_keys(c: &irrcache_reference::config::Config) -> String {
    let keys = c.changed_from(&irrcache_reference::config::Config::default());
    if keys.is_empty() {
        return "the default config".into();
    }
    let set: Vec<String> = keys.iter().map(|k| format!("`{k}={}`", c.value_text(k).unwrap_or_default())).collect();
    format!("the default config with {}", set.join(", "))
}
