//! One scene's section of the page: its viewer, its runs table (each row linked to its images), the time breakdown
//! of its IC runs and the paper's figures, and the scene's data for the viewer's script.
use super::escape::{esc, fmt, href, method_label, num, text};
use super::scene::SceneView;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

/// The id of run `i` of the scene with slug `slug` (its row in the runs table).
pub(super) fn run_id(slug: &str, i: usize) -> String {
    format!("run-{slug}-{i}")
}

/// Scene `s` (number `si` on the page; `v` its value in report.json) as the page shows it, appended to `b`; returns
/// its data for the viewer's script.
pub(super) fn scene_section(b: &mut String, si: usize, s: &SceneView, v: &Value, dir: &Path) -> Value {
    let _ = writeln!(
        b,
        "<section class=\"scene\" id=\"scene-{}\"><h2>{} <small>({} triangles, {}×{}; reference {} spp{})</small></h2>",
        esc(&s.slug),
        esc(&s.name),
        fmt(num(v, "triangles"), 0),
        s.width,
        s.height,
        fmt(num(v, "reference_spp"), 0),
        num(v, "reference_noise_psnr").map_or(String::new(), |n| format!(", its own noise {n:.1} dB"))
    );
    if s.legacy {
        let _ = writeln!(b, "<p class=\"note\">This audit predates the viewer's per-run images: only the reference, the best IC run and its ×16 difference are shown. A new <code>irrcache audit</code> writes them all.</p>");
    }
    let _ = writeln!(b, "<div class=\"viewer\" data-scene=\"{si}\" tabindex=\"-1\"></div>");
    let runs_v = v.get("runs").and_then(Value::as_array).cloned().unwrap_or_default();
    runs_table(b, si, s, &runs_v);
    let _ = writeln!(b, "<p class=\"note\">=t: the run the viewer shows for its method at equal time (nearest in time to the best IC run, {}). Click a row to show it.</p>", s.best_ic.and_then(|i| s.runs[i].seconds).map_or("none".into(), |t| format!("{t:.2} s")));
    // the time breakdown of the IC runs (§3.9)
    let bd: Vec<String> = runs_v
        .iter()
        .filter_map(|r| {
            let bk = r.get("breakdown").filter(|x| !x.is_null())?;
            let parts = [num(bk, "evaluate"), num(bk, "insert"), num(bk, "other_build"), num(bk, "render")].map(|x| x.unwrap_or(0.0));
            let tot = parts.iter().sum::<f64>().max(1e-9);
            Some(format!("<li>{}: evaluate {:.0} %, insert {:.0} %, other {:.0} %, render {:.0} % of {:.2} s; {} lookups ({} misses)</li>", esc(text(r, "setting")), 100.0 * parts[0] / tot, 100.0 * parts[1] / tot, 100.0 * parts[2] / tot, 100.0 * parts[3] / tot, tot, fmt(num(bk, "lookups"), 0), fmt(num(bk, "misses"), 0)))
        })
        .collect();
    if !bd.is_empty() {
        let _ = writeln!(
            b,
            "<details><summary>Time breakdown of the IC runs (§3.9)</summary><ul>{}</ul></details>",
            bd.join("")
        );
    }
    let figs: Vec<String> = v
        .get("files")
        .and_then(Value::as_array)
        .map(|fs| fs.iter().filter_map(Value::as_str).filter(|f| f.starts_with("fig") && f.ends_with(".png") && dir.join(f).is_file()).map(|f| format!("<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a><figcaption>{1}</figcaption></figure>", href(f), esc(f))).collect())
        .unwrap_or_default();
    if !figs.is_empty() {
        let _ = writeln!(b, "<details><summary>The paper's figures (Fig. 3 equal-time crops, Fig. 4 ×16 difference, Fig. 5 record positions)</summary><div class=\"figs\">{}</div></details>", figs.join(""));
    }
    let _ = writeln!(b, "</section>");
    json!({
        "name": s.name,
        "slug": s.slug,
        "width": s.width,
        "height": s.height,
        "reference": s.reference,
        "referenceLabel": format!("Reference ({} spp)", fmt(num(v, "reference_spp"), 0)),
        "runs": s.runs.iter().zip(&runs_v).map(|(r, rv)| json!({
            "method": r.method, "label": method_label(&r.method), "setting": r.setting,
            "seconds": r.seconds, "psnr": num(rv, "psnr_linear"), "flip": num(rv, "flip"),
            "img": r.img, "diff": r.diff, "flipMap": r.flip,
        })).collect::<Vec<_>>(),
        "equalTime": s.equal_time,
    })
}

/// The scene's runs table (`runs_v`: its runs in report.json): a row per run, linked to its images and shown in the
/// viewer `si` when clicked.
fn runs_table(b: &mut String, si: usize, s: &SceneView, runs_v: &[Value]) {
    let _ = writeln!(b, "<table class=\"runs\"><thead><tr><th>method</th><th>setting</th><th>time s</th><th>PSNR lin dB</th><th>PSNR lin dB, ref. noise removed</th><th>PSNR png dB</th><th>FLIP</th><th>relMSE</th><th>spp</th><th>records</th><th>baseline s to same PSNR</th><th>acceleration</th><th>baseline s to same FLIP</th><th>acceleration by FLIP</th><th title=\"the rung's place in the audit's interleaved schedule\">ran</th><th title=\"the share of the machine's CPU time the hypervisor stole during the run\">steal</th><th>files</th></tr></thead><tbody>");
    for (i, (r, rv)) in s.runs.iter().zip(runs_v).enumerate() {
        let id = run_id(&s.slug, i);
        let eq = s.equal_time.get(&r.method) == Some(&i);
        let cls = match (r.img.is_some(), eq) {
            (true, true) => " class=\"link eq\"",
            (true, false) => " class=\"link\"",
            _ => " class=\"noimg\"",
        };
        let base = num(rv, "baseline_seconds_same_psnr").map_or(String::new(), |t| {
            format!(
                "{}{}",
                fmt(Some(t), 2),
                if rv.get("baseline_extrapolated").and_then(Value::as_bool) == Some(true) {
                    " (extrapolated)"
                } else {
                    ""
                }
            )
        });
        let acc = num(rv, "acceleration").map_or(String::new(), |a| format!("{}×", fmt(Some(a), 2)));
        // FLIP columns: empty cells for audits from before them (neither field); an IC row whose FLIP lies
        // outside the baseline's ladder (the fields null) says so, as report.md does
        let outside = r.method.starts_with("ic") && rv.get("acceleration_flip").is_some_and(Value::is_null);
        let base_f = num(rv, "baseline_seconds_same_flip")
            .map_or(if outside { "outside the ladder".to_string() } else { String::new() }, |t| fmt(Some(t), 2));
        let acc_f = num(rv, "acceleration_flip").map_or(String::new(), |a| format!("{}×", fmt(Some(a), 2)));
        // the run's place in the interleaved schedule and the steal meanwhile (empty for audits from before them)
        let ran = rv.get("order").and_then(Value::as_u64).map_or(String::new(), |o| (o + 1).to_string());
        let steal = num(rv, "steal").map_or(String::new(), |x| format!("{:.1} %", 100.0 * x));
        let mut files = String::new();
        for (f, l) in [(&r.img, "image"), (&r.diff, "×16"), (&r.flip, "ꟻLIP")] {
            if let Some(f) = f {
                let _ = write!(files, "<a href=\"{}\">{l}</a> ", href(f));
            }
        }
        let name = if r.img.is_some() {
            format!("<a href=\"#{id}\">{}</a>", esc(method_label(&r.method)))
        } else {
            esc(method_label(&r.method))
        };
        let _ = writeln!(
            b,
            "<tr id=\"{id}\"{cls} data-scene=\"{si}\" data-run=\"{i}\"><td>{name}{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{base}</td><td>{acc}</td><td>{base_f}</td><td>{acc_f}</td><td>{ran}</td><td>{steal}</td><td>{}</td></tr>",
            if eq { " <span class=\"tag\" title=\"shown at equal time\">=t</span>" } else { "" },
            esc(&r.setting),
            fmt(r.seconds, 3),
            fmt(num(rv, "psnr_linear"), 2),
            fmt(num(rv, "psnr_linear_corrected"), 2),
            fmt(num(rv, "psnr_srgb8"), 2),
            fmt(num(rv, "flip"), 4),
            fmt(num(rv, "rel_mse"), 5),
            fmt(num(rv, "spp_mean"), 1),
            rv.get("records").and_then(Value::as_u64).map_or(String::new(), |n| n.to_string()),
            files.trim_end()
        );
    }
    let _ = writeln!(b, "</tbody></table>");
}
