//! A scene of report.json as the viewer shows it: each run with the images its folder holds (an audit from before
//! the viewer images: the figures it has), the IC run Table 2 is about, and the run of each method shown at equal
//! time.
use super::escape::{num, text, METHODS};
use super::views::{reference_file, scene_slug, view_file, ViewKind};
use anyhow::{Context, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// One run as the viewer shows it: its images, where the audit's folder holds them.
pub(super) struct RunView {
    pub method: String,
    pub setting: String,
    pub seconds: Option<f64>,
    pub img: Option<String>,
    pub diff: Option<String>,
    pub flip: Option<String>,
}

/// One scene as the viewer shows it.
pub(super) struct SceneView {
    pub name: String,
    pub slug: String,
    pub width: u64,
    pub height: u64,
    pub reference: Option<String>,
    pub runs: Vec<RunView>,
    /// method → the run shown at equal time
    pub equal_time: BTreeMap<String, usize>,
    pub best_ic: Option<usize>,
    /// no per-run viewer images: an audit written before them
    pub legacy: bool,
}

/// The IC run Table 2 is about: the one whose total time is Table 2's (the audit picks the highest acceleration),
/// else the highest acceleration, else the last.
fn best_ic(sc: &Value, runs: &[Value]) -> Option<usize> {
    let ic: Vec<usize> = (0..runs.len()).filter(|&i| text(&runs[i], "method") == "ic").collect();
    if let Some(t) = sc.get("table2").and_then(|t| num(t, "total_seconds")) {
        if let Some(&i) =
            ic.iter().find(|&&i| num(&runs[i], "seconds").is_some_and(|s| (s - t).abs() <= 1e-9 * t.abs().max(1.0)))
        {
            return Some(i);
        }
    }
    let acc = |i: usize| num(&runs[i], "acceleration").filter(|a| a.is_finite()).unwrap_or(f64::NEG_INFINITY);
    ic.iter().copied().max_by(|&a, &b| acc(a).total_cmp(&acc(b)).then(a.cmp(&b)))
}

pub(super) fn scene_view(sc: &Value, dir: &Path) -> Result<SceneView> {
    let name = sc.get("scene").and_then(Value::as_str).context("a scene without a name in report.json")?.to_string();
    let slug = scene_slug(&name);
    let runs_v: Vec<Value> = sc.get("runs").and_then(Value::as_array).cloned().unwrap_or_default();
    let exists = |rel: &str| -> Option<String> { dir.join(rel).is_file().then(|| rel.to_string()) };
    let mut runs: Vec<RunView> = runs_v
        .iter()
        .map(|r| {
            let (m, s) = (text(r, "method"), text(r, "setting"));
            RunView {
                method: m.to_string(),
                setting: s.to_string(),
                seconds: num(r, "seconds"),
                img: exists(&view_file(&name, m, s, ViewKind::Image)),
                diff: exists(&view_file(&name, m, s, ViewKind::Diff16)),
                flip: exists(&view_file(&name, m, s, ViewKind::Flip)),
            }
        })
        .collect();
    let best = best_ic(sc, &runs_v);
    let legacy = runs.iter().all(|r| r.img.is_none());
    let mut reference = exists(&reference_file(&name));
    if legacy {
        // an audit from before the viewer images: its figures hold the reference, the best IC run and its difference
        reference = reference.or_else(|| exists(&format!("reference-{slug}.png")));
        if let Some(b) = best {
            runs[b].img = exists(&format!("ic-{slug}.png"));
            runs[b].diff = exists(&format!("fig4-diff16-{slug}.png"));
        }
    }
    // equal time: each method's run nearest (in log time) to the best IC run's time; IC + OIDN: the best IC run's
    // setting denoised
    let target = best.and_then(|b| runs[b].seconds).or_else(|| {
        let mut t: Vec<f64> = runs.iter().filter_map(|r| r.seconds).collect();
        t.sort_by(f64::total_cmp);
        t.get(t.len() / 2).copied()
    });
    let mut equal_time = BTreeMap::new();
    for (m, _) in METHODS {
        let with_img = |i: &usize| runs[*i].method == m && runs[*i].img.is_some();
        let pick = match (m, best) {
            ("ic", Some(b)) if runs[b].img.is_some() => Some(b),
            ("ic+oidn", Some(b)) => (0..runs.len()).filter(with_img).find(|&i| runs[i].setting == runs[b].setting),
            _ => None,
        }
        .or_else(|| {
            let t = target?.max(1e-9).ln();
            (0..runs.len()).filter(with_img).min_by(|&a, &b| {
                let d = |i: usize| runs[i].seconds.map_or(f64::INFINITY, |s| (s.max(1e-9).ln() - t).abs());
                d(a).total_cmp(&d(b))
            })
        });
        if let Some(i) = pick {
            equal_time.insert(m.to_string(), i);
        }
    }
    Ok(SceneView {
        name,
        slug,
        width: sc.get("width").and_then(Value::as_u64).unwrap_or(0),
        height: sc.get("height").and_then(Value::as_u64).unwrap_or(0),
        reference,
        runs,
        equal_time,
        best_ic: best,
        legacy,
    })
}
