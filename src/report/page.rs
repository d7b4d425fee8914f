//! The page: report.json's values and the images beside it as HTML, section by section (the header, the charts,
//! Table 1, Table 2, each scene's viewer and tables, the preload list), filled into the template with the viewer's
//! style, script and data, under a Content-Security-Policy that runs only that script.
use super::escape::{esc, fmt, href, jtext, ladder, num, text, METHODS};
use super::scene::{scene_view, SceneView};
use super::section::{run_id, scene_section};
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

const TEMPLATE: &str = include_str!("template.html");
const CSS: &str = include_str!("viewer.css");
const JS: &str = include_str!("viewer.js");

/// The page for the audit `report` (its `report.json`, parsed) whose files are in `dir`.
pub fn page(report: &Value, dir: &Path) -> Result<String> {
    let scenes_v =
        report.get("scenes").and_then(Value::as_array).context("report.json has no \"scenes\": not an audit report")?;
    let scenes: Vec<SceneView> = scenes_v.iter().map(|s| scene_view(s, dir)).collect::<Result<_>>()?;
    let mut slugs = std::collections::HashSet::new();
    for s in &scenes {
        if !slugs.insert(s.slug.clone()) {
            bail!("two scenes named {} in report.json", s.name);
        }
    }
    let mut b = String::new();
    header(&mut b, report, &scenes);
    charts(&mut b, dir);
    table1(&mut b, &scenes, scenes_v);
    table2(&mut b, &scenes, scenes_v);

    // per scene: the viewer, the runs table, the breakdown, the figures
    let _ = writeln!(b, "<p class=\"keys\">Viewer keys (on the highlighted viewer): <kbd>1</kbd>–<kbd>7</kbd> reference, PT, PT + OIDN, IC, IC + OIDN, ×16 difference, ꟻLIP map; <kbd>Shift</kbd>+<kbd>1</kbd>–<kbd>7</kbd> the image right of the split; <kbd>←</kbd> <kbd>→</kbd> move the split; <kbd>[</kbd> <kbd>]</kbd> exposure −/+ ½ stop, <kbd>E</kbd> exposure 0; <kbd>M</kbd> right pane: ×16 difference / ꟻLIP; <kbd>0</kbd> fit. Wheel zooms, drag pans, both panes together; a table row shows its run.</p>");
    let mut data_scenes = Vec::new();
    for (si, (s, v)) in scenes.iter().zip(scenes_v).enumerate() {
        data_scenes.push(scene_section(&mut b, si, s, v, dir));
    }
    let _ = writeln!(b, "<footer>Written by <code>irrcache audit</code> (rebuild with <code>irrcache report DIR</code>). Images are 8-bit sRGB at exposure 0; the exposure control scales their linear values (clipped highlights stay clipped).</footer>");
    preload(&mut b, &scenes);
    let data = serde_json::to_string(
        &json!({ "scenes": data_scenes, "methods": METHODS.iter().map(|(k, l)| json!([k, l])).collect::<Vec<_>>() }),
    )?;
    // inside <script>: no "</" may close the element early
    let data = data.replace("</", "<\\/").replace("<!--", "<\\!--");
    let title = format!("irrcache audit: {}", scenes.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "));
    Ok(fill(
        TEMPLATE,
        &[
            ("TITLE", &esc(&title)),
            ("CSS", CSS),
            ("DATA", &data),
            ("BODY", &b),
            ("JS", JS),
            ("SCRIPT_HASH", &script_hash(JS)),
        ],
    ))
}

/// The page's header: the machine, the settings, the contents.
fn header(b: &mut String, report: &Value, scenes: &[SceneView]) {
    let machine = report.get("machine").cloned().unwrap_or(Value::Null);
    let params = report.get("params").cloned().unwrap_or(Value::Null);
    let _ = writeln!(b, "<header><h1>irrcache audit</h1>");
    let _ = writeln!(
        b,
        "<p>Machine: {} ({} logical CPUs, {} threads), {}. Device: {}. Backend: {}.</p>",
        esc(text(&machine, "cpu")),
        jtext(machine.get("logical_cpus")),
        jtext(machine.get("threads")),
        esc(text(&machine, "os")),
        esc(text(report, "device")),
        esc(&report.get("backend").map_or(String::new(), |v| v.as_str().map_or(v.to_string(), str::to_string)))
    );
    let _ = writeln!(
        b,
        "<p>Settings: width {} px, reference {} spp, PT ladder {} spp, IC ladder (record accuracy:final spp) {}. {}</p>",
        jtext(params.get("width")),
        jtext(params.get("ref_spp")),
        esc(&ladder(params.get("pt_ladder"))),
        esc(&ladder(params.get("ic_ladder"))),
        esc(text(report, "denoiser"))
    );
    let _ = write!(b, "<nav>Contents: <a href=\"#charts\">charts</a> · <a href=\"#table1\">Table 1</a> · <a href=\"#table2\">Table 2</a>");
    for s in scenes {
        let _ = write!(b, " · <a href=\"#scene-{}\">{}</a>", esc(&s.slug), esc(&s.name));
    }
    let _ =
        writeln!(b, " · <a href=\"report.md\">report.md</a> · <a href=\"report.json\">report.json</a></nav></header>");
}

/// The charts, as SVG where the folder has them, else PNG.
fn charts(b: &mut String, dir: &Path) {
    let _ = writeln!(b, "<section id=\"charts\"><h2>Speed against accuracy</h2><div class=\"charts\">");
    let mut any_chart = false;
    for (f, alt) in [("psnr-vs-time", "PSNR against time"), ("flip-vs-time", "mean FLIP against time")] {
        let svg = format!("{f}.svg");
        let png = format!("{f}.png");
        let src = if dir.join(&svg).is_file() {
            Some(svg)
        } else if dir.join(&png).is_file() {
            Some(png)
        } else {
            None
        };
        if let Some(src) = src {
            any_chart = true;
            let _ = writeln!(b, "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\" width=\"1000\" height=\"520\"></a><figcaption>{1} (time on a log axis)</figcaption></figure>", href(&src), esc(alt));
        }
    }
    if !any_chart {
        let _ =
            writeln!(b, "<p class=\"note\">No charts in this folder (the audit found no font to draw them with).</p>");
    }
    let _ = writeln!(b, "</div></section>");
}

/// Table 1: each scene's lookup benchmark.
fn table1(b: &mut String, scenes: &[SceneView], scenes_v: &[Value]) {
    let _ = writeln!(b, "<section id=\"table1\"><h2>Table 1: lookups, validity-radius clamping off vs on (neighbour clamping on in both)</h2>");
    let t1: Vec<(&SceneView, &Value)> = scenes
        .iter()
        .zip(scenes_v)
        .filter_map(|(s, v)| v.get("table1").filter(|t| !t.is_null()).map(|t| (s, t)))
        .collect();
    if t1.is_empty() {
        let _ = writeln!(b, "<p class=\"note\">Not measured in this audit (<code>--lookups 0</code>).</p>");
    } else {
        let _ = writeln!(b, "<table><thead><tr><th>scene</th><th>records</th><th>off ns/lookup</th><th>on ns/lookup</th><th>acceleration</th><th>visited off / on</th><th>PSNR cost dB</th></tr></thead><tbody>");
        for (s, t) in t1 {
            let r = t.get("runs").and_then(Value::as_array).cloned().unwrap_or_default();
            let g = |i: usize, k: &str| r.get(i).and_then(|x| num(x, k));
            let _ = writeln!(
                b,
                "<tr class=\"link\" data-href=\"#scene-{0}\"><td><a href=\"#scene-{0}\">{1}</a></td><td>{2}</td><td>{3}</td><td>{4}</td><td>{5}×</td><td>{6} / {7}</td><td>{8}</td></tr>",
                esc(&s.slug),
                esc(&s.name),
                fmt(g(0, "records"), 0),
                fmt(g(0, "ns_per_lookup"), 0),
                fmt(g(1, "ns_per_lookup"), 0),
                fmt(num(t, "speedup"), 1),
                fmt(g(0, "visited_per_lookup"), 0),
                fmt(g(1, "visited_per_lookup"), 0),
                fmt(num(t, "psnr_cost_db"), 2)
            );
        }
        let _ = writeln!(b, "</tbody></table>");
    }
    let _ = writeln!(b, "</section>");
}

/// Table 2: each scene's best IC run against PT, its row linked to that run in the scene's viewer.
fn table2(b: &mut String, scenes: &[SceneView], scenes_v: &[Value]) {
    let _ = writeln!(
        b,
        "<section id=\"table2\"><h2>Table 2: IC against PT (the IC run with the highest acceleration)</h2>"
    );
    let _ = writeln!(b, "<p class=\"note\">A row opens its scene's viewer on that IC run.</p>");
    let _ = writeln!(b, "<table><thead><tr><th>scene</th><th>triangles</th><th>PT Mrays/s / M samples/s</th><th>IC records</th><th>IC time s</th><th>render s</th><th>total s</th><th>PT time to same PSNR s</th><th>acceleration</th><th>sq. error hdr×1e4 / png</th><th>PSNR (png) dB</th><th>PT spp for that PSNR</th><th>samples per record</th><th>CPU share (insertion)</th></tr></thead><tbody>");
    for (s, v) in scenes.iter().zip(scenes_v) {
        let Some(t) = v.get("table2").filter(|t| !t.is_null()) else { continue };
        let target = s.best_ic.map_or(format!("scene-{}", s.slug), |i| run_id(&s.slug, i));
        let extra = if t.get("pt_same_psnr_extrapolated").and_then(Value::as_bool) == Some(true) {
            " (extrapolated)"
        } else {
            ""
        };
        let _ = writeln!(
            b,
            "<tr class=\"link\" data-href=\"#{0}\"><td><a href=\"#{0}\">{1}</a></td><td>{2}</td><td>{3} / {4}</td><td>{5}</td><td>{6}</td><td>{7}</td><td>{8}</td><td>{9}{10}</td><td>{11}×</td><td>{12} / {13}</td><td>{14}</td><td>{15}</td><td>{16}</td><td>{17} %</td></tr>",
            esc(&target),
            esc(&s.name),
            fmt(num(t, "triangles"), 0),
            fmt(num(t, "rays_per_second").map(|x| x / 1e6), 2),
            fmt(num(t, "samples_per_second").map(|x| x / 1e6), 2),
            fmt(num(t, "ic_records"), 0),
            fmt(num(t, "ic_seconds"), 2),
            fmt(num(t, "render_seconds"), 2),
            fmt(num(t, "total_seconds"), 2),
            fmt(num(t, "pt_seconds_same_psnr"), 2),
            extra,
            fmt(num(t, "acceleration"), 2),
            fmt(num(t, "sq_error_hdr"), 2),
            fmt(num(t, "sq_error_png"), 2),
            fmt(num(t, "psnr_srgb8"), 2),
            fmt(num(t, "pt_spp_same_psnr"), 0),
            fmt(num(t, "samples_per_record"), 0),
            fmt(num(t, "cpu_share").map(|x| 100.0 * x), 1)
        );
    }
    let _ = writeln!(b, "</tbody></table></section>");
}

/// Every image once, so that switching is instant (and the browser test can check each decodes).
fn preload(b: &mut String, scenes: &[SceneView]) {
    let mut all: Vec<&String> = Vec::new();
    for s in scenes {
        all.extend(s.reference.iter());
        for r in &s.runs {
            all.extend([&r.img, &r.diff, &r.flip].into_iter().flatten());
        }
    }
    let _ = write!(b, "<div class=\"preload\" hidden>");
    for f in all {
        let _ = write!(b, "<img src=\"{}\" alt=\"\">", href(f));
    }
    let _ = writeln!(b, "</div>");
}

/// The template with each `{{KEY}}` replaced once, in one pass: text put in (a scene name such as "{{JS}}")
/// is never itself searched for placeholders.
pub(super) fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len() + values.iter().map(|(_, v)| v.len()).sum::<usize>());
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        match after.find("}}").and_then(|j| values.iter().find(|(k, _)| *k == &after[..j]).map(|(_, v)| (j, v))) {
            Some((j, v)) => {
                out.push_str(v);
                rest = &after[j + 2..];
            }
            None => {
                out.push_str("{{");
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// The Content-Security-Policy source of the page's own script (its SHA-256): the browser runs that script and no
/// other, so neither an injected `<script>` nor an inline handler (`onerror=`) can run, whatever report.json held.
pub fn script_hash(js: &str) -> String {
    use base64::Engine;
    use sha2::Digest;
    format!("sha256-{}", base64::engine::general_purpose::STANDARD.encode(sha2::Sha256::digest(js.as_bytes())))
}
