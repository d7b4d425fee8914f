//! Scoring: a run's image against the reference (PSNR ×2, FLIP, relMSE, squared errors, mean bias), the time a
//! baseline ladder needs for a PSNR or a FLIP (`pt_time_for_psnr`, `time_for_flip`), every IC run against its
//! baseline, Table 2, and the IC runs against PT + OIDN (`vs_denoised_rows`, `vs_denoised_verdict`).
use super::types::{Run, Table2};
use anyhow::Result;
use irrcache_reference::{image::Image, metrics};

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

pub(super) fn score(img: &Image, reference: &Image) -> Result<(f64, f64, f64, f64, f64, f64)> {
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

/// Every run's PSNR with the reference's own noise (`reference_noise_psnr`) taken out, and every IC run's baseline
/// (IC: the PT ladder; IC + OIDN: the PT + OIDN ladder): its time to the run's PSNR and to its FLIP, and those
/// times over the run's. Returns the PT ladder as (seconds, PSNR, spp), which Table 2 reads.
pub(super) fn against_baselines(runs: &mut [Run], reference_noise_psnr: f64) -> Vec<(f64, f64, f64)> {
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
    pt_pts
}

/// Of `ic_runs` (each IC run's index in `runs`, its image and its record accuracy), the one Table 2 and the figures
/// show.
pub(super) fn best_ic(runs: &[Run], ic_runs: Vec<(usize, Image, f32)>) -> Option<(usize, Image, f32)> {
    // Table 2 and the figures: the IC run that pays most (the highest acceleration; the highest PSNR if none
    // could be scored)
    let key = |i: usize| runs[i].acceleration.filter(|a| a.is_finite()).unwrap_or(0.0);
    ic_runs
        .into_iter()
        .max_by(|a, b| key(a.0).total_cmp(&key(b.0)).then(runs[a.0].psnr_linear.total_cmp(&runs[b.0].psnr_linear)))
}

/// Table 2 of the IC run `runs[i]`, against the PT ladder `pt_pts` (`against_baselines`), on a scene of `triangles`
/// triangles.
pub(super) fn table2(runs: &[Run], i: usize, pt_pts: &[(f64, f64, f64)], triangles: usize) -> Table2 {
    let pt_fast = runs.iter().rfind(|r| r.method == "pt");
    let ic = &runs[i];
    let (tp, spp, extra) = pt_time_for_psnr(pt_pts, ic.psnr_linear).unwrap_or((f64::NAN, f64::NAN, true));
    Table2 {
        setting: ic.setting.clone(),
        psnr_linear: ic.psnr_linear,
        psnr_linear_corrected: ic.psnr_linear_corrected,
        triangles,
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
}
