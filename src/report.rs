//! `report.html`: the audit as one self-contained page — the charts, the tables and, per scene, an image viewer
//! (reference, PT, PT + OIDN, IC, IC + OIDN at equal time; their ×16 differences and ꟻLIP maps) switched by keys and
//! buttons, with a split slider, synchronised zoom and pan over two panes, an exposure control, and every table row
//! linked to its image. The page is a function of the audit's output folder: `report.json` plus the image files
//! beside it (`view/<scene>/…`, written by [`write_views`] during the audit), so `irrcache report DIR` rebuilds it
//! without rendering. Its script and style are inline and its images relative: it works opened straight from disk,
//! with no server and no network. Pixel maths happens here, in Rust (diff and ꟻLIP maps as PNGs); the browser only
//! shows images (a canvas would be tainted by `file://` images) and applies exposure through an SVG filter in
//! linear RGB. Audits written before the viewer images existed still get a page: it shows what their folder holds
//! (the reference, the best IC run and its ×16 difference) and greys out the rest.
use anyhow::{bail, Context, Result};
use irrcache_reference::{
    image::{atomic_write, write_file_atomic, Image},
    metrics,
};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("report/template.html");
const CSS: &str = include_str!("report/viewer.css");
const JS: &str = include_str!("report/viewer.js");

/// The audit's methods in the viewer's order (after the reference), with their labels.
pub const METHODS: [(&str, &str); 4] = [("pt", "PT"), ("pt+oidn", "PT + OIDN"), ("ic", "IC"), ("ic+oidn", "IC + OIDN")];

/// The audit's scene slug (file names of its figures), e.g. `cornell-box`.
pub fn scene_slug(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// A file-name-safe form of a method or setting: ASCII letters, digits and '.' kept, every other run of characters
/// one '-' (`accuracy 0.2, 16 spp` → `accuracy-0.2-16-spp`, `pt+oidn` → `pt-oidn`); never contains '_'.
fn part(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '.' {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

/// What one run's view files show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewKind {
    Image,
    Diff16,
    Flip,
}

/// The path, relative to the audit folder, of one run's viewer image.
pub fn view_file(scene: &str, method: &str, setting: &str, kind: ViewKind) -> String {
    let suffix = match kind {
        ViewKind::Image => "",
        ViewKind::Diff16 => "-diff16",
        ViewKind::Flip => "-flip",
    };
    format!("view/{}/{}_{}{suffix}.png", scene_slug(scene), part(method), part(setting))
}

/// The path, relative to the audit folder, of a scene's reference as the viewer shows it.
pub fn reference_file(scene: &str) -> String {
    format!("view/{}/reference.png", scene_slug(scene))
}

pub fn write_rgb8_png(path: &Path, bytes: &[u8], w: u32, h: u32) -> Result<()> {
    atomic_write(path, |tmp| {
        image::save_buffer_with_format(tmp, bytes, w, h, image::ColorType::Rgb8, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
    .map_err(anyhow::Error::msg)
    .with_context(|| format!("writing {}", path.display()))
}

fn ensure_parent(path: &Path) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    Ok(())
}

/// Write one run's viewer images into `out`: the image (8-bit sRGB, exposure 0), |image − reference| × 16, and the
/// ꟻLIP map (magma).
pub fn write_views(out: &Path, scene: &str, method: &str, setting: &str, img: &Image, reference: &Image) -> Result<()> {
    let p = out.join(view_file(scene, method, setting, ViewKind::Image));
    ensure_parent(&p)?;
    img.write_png(&p, 0.0)?;
    metrics::difference(img, reference, 16.0)?
        .write_png(&out.join(view_file(scene, method, setting, ViewKind::Diff16)), 0.0)?;
    let map = metrics::flip_map_rgb8(img, reference)?;
    write_rgb8_png(&out.join(view_file(scene, method, setting, ViewKind::Flip)), &map, img.width, img.height)
}

/// Write a scene's reference as the viewer shows it.
pub fn write_reference_view(out: &Path, scene: &str, reference: &Image) -> Result<()> {
    let p = out.join(reference_file(scene));
    ensure_parent(&p)?;
    Ok(reference.write_png(&p, 0.0)?)
}

// ---- the page ---------------------------------------------------------------------------------------------------

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A relative file name as an attribute value (path segments percent-encoded where not plain).
fn href(rel: &str) -> String {
    let mut o = String::new();
    for b in rel.bytes() {
        if b.is_ascii_alphanumeric() || b"-_./+".contains(&b) {
            o.push(b as char);
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

/// A value from report.json as page text, escaped (a number as written, a string as its text, "?" if absent):
/// the file may come from anyone.
fn jtext(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "?".into(),
        Some(Value::String(s)) => esc(s),
        Some(x) => esc(&x.to_string()),
    }
}

fn num(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

fn fmt(x: Option<f64>, d: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.d$}"),
        _ => "—".into(),
    }
}

/// A number as a person writes it: at most 4 decimals, no trailing zeros (an f32 0.4 read back as 0.4000000059…
/// is 0.4).
fn short(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    s.to_string()
}

/// The audit's ladders: `[4, 16]` → `4, 16`; `[[0.4, 4], [0.2, 16]]` → `0.4:4, 0.2:16`.
fn ladder(v: Option<&Value>) -> String {
    let Some(a) = v.and_then(Value::as_array) else { return "?".into() };
    let one = |x: &Value| match x {
        Value::Array(p) => {
            p.iter().map(|y| y.as_f64().map_or_else(|| y.to_string(), short)).collect::<Vec<_>>().join(":")
        }
        _ => x.as_f64().map_or_else(|| x.to_string(), short),
    };
    a.iter().map(one).collect::<Vec<_>>().join(", ")
}

fn text<'a>(v: &'a Value, k: &str) -> &'a str {
    v.get(k).and_then(Value::as_str).unwrap_or("")
}

fn method_label(m: &str) -> &str {
    METHODS.iter().find(|(k, _)| *k == m).map_or(m, |(_, l)| l)
}

struct RunView {
    method: String,
    setting: String,
    seconds: Option<f64>,
    img: Option<String>,
    diff: Option<String>,
    flip: Option<String>,
}

struct SceneView {
    name: String,
    slug: String,
    width: u64,
    height: u64,
    reference: Option<String>,
    runs: Vec<RunView>,
    /// method → the run shown at equal time
    equal_time: BTreeMap<String, usize>,
    best_ic: Option<usize>,
    /// no per-run viewer images: an audit written before them
    legacy: bool,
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

fn scene_view(sc: &Value, dir: &Path) -> Result<SceneView> {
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

fn run_id(slug: &str, i: usize) -> String {
    format!("run-{slug}-{i}")
}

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
    for s in &scenes {
        let _ = write!(b, " · <a href=\"#scene-{}\">{}</a>", esc(&s.slug), esc(&s.name));
    }
    let _ =
        writeln!(b, " · <a href=\"report.md\">report.md</a> · <a href=\"report.json\">report.json</a></nav></header>");

    // charts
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
            let _ = writeln!(b, "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\" width=\"800\" height=\"520\"></a><figcaption>{1} (time on a log axis)</figcaption></figure>", href(&src), esc(alt));
        }
    }
    if !any_chart {
        let _ =
            writeln!(b, "<p class=\"note\">No charts in this folder (the audit found no font to draw them with).</p>");
    }
    let _ = writeln!(b, "</div></section>");

    // Table 1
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

    // Table 2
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

    // per scene: the viewer, the runs table, the breakdown, the figures
    let _ = writeln!(b, "<p class=\"keys\">Viewer keys (on the highlighted viewer): <kbd>1</kbd>–<kbd>7</kbd> reference, PT, PT + OIDN, IC, IC + OIDN, ×16 difference, ꟻLIP map; <kbd>Shift</kbd>+<kbd>1</kbd>–<kbd>7</kbd> the image right of the split; <kbd>←</kbd> <kbd>→</kbd> move the split; <kbd>[</kbd> <kbd>]</kbd> exposure −/+ ½ stop, <kbd>E</kbd> exposure 0; <kbd>M</kbd> right pane: ×16 difference / ꟻLIP; <kbd>0</kbd> fit. Wheel zooms, drag pans, both panes together; a table row shows its run.</p>");
    let mut data_scenes = Vec::new();
    for (si, (s, v)) in scenes.iter().zip(scenes_v).enumerate() {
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
        let _ = writeln!(b, "<table class=\"runs\"><thead><tr><th>method</th><th>setting</th><th>time s</th><th>PSNR lin dB</th><th>PSNR lin dB, ref. noise removed</th><th>PSNR png dB</th><th>FLIP</th><th>relMSE</th><th>spp</th><th>records</th><th>baseline s to same PSNR</th><th>acceleration</th><th>baseline s to same FLIP</th><th>acceleration by FLIP</th><th title=\"the rung's place in the audit's interleaved schedule\">ran</th><th title=\"the share of the machine's CPU time the hypervisor stole during the run\">steal</th><th>files</th></tr></thead><tbody>");
        let runs_v = v.get("runs").and_then(Value::as_array).cloned().unwrap_or_default();
        for (i, (r, rv)) in s.runs.iter().zip(&runs_v).enumerate() {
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
        data_scenes.push(json!({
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
        }));
    }
    let _ = writeln!(b, "<footer>Written by <code>irrcache audit</code> (rebuild with <code>irrcache report DIR</code>). Images are 8-bit sRGB at exposure 0; the exposure control scales their linear values (clipped highlights stay clipped).</footer>");
    // every image once, so that switching is instant (and the browser test can check each decodes)
    let mut all: Vec<&String> = Vec::new();
    for s in &scenes {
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

/// The template with each `{{KEY}}` replaced once, in one pass: text put in (a scene name such as "{{JS}}")
/// is never itself searched for placeholders.
fn fill(template: &str, values: &[(&str, &str)]) -> String {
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

/// Write `dir/report.html` for the audit `report` (the value `report.json` holds) whose files are in `dir`.
pub fn write_html_for(report: &Value, dir: &Path) -> Result<PathBuf> {
    let html = page(report, dir)?;
    let p = dir.join("report.html");
    write_file_atomic(&p, html.as_bytes())?;
    Ok(p)
}

/// The largest report.json `irrcache report` reads (an audit of many scenes writes well under 1 MB).
const MAX_REPORT_BYTES: u64 = 64 << 20;

/// Rebuild `dir/report.html` from `dir/report.json` and the images beside it (`irrcache report DIR`).
pub fn write_html(dir: &Path) -> Result<PathBuf> {
    let j = dir.join("report.json");
    // a regular file of bounded size: a FIFO or /dev/zero named report.json is refused, not read forever
    let bytes = irrcache_reference::files::read_regular(&j, MAX_REPORT_BYTES)
        .map_err(|e| anyhow::anyhow!("{}: {e}", j.display()))?;
    let v: Value = serde_json::from_slice(&bytes).with_context(|| format!("{}: not JSON", j.display()))?;
    write_html_for(&v, dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_is_filled_in_one_pass() {
        // a value that looks like a placeholder stays text
        assert_eq!(fill("<t>{{A}}</t><b>{{B}}</b>{{C}}", &[("A", "{{B}}"), ("B", "x")]), "<t>{{B}}</t><b>x</b>{{C}}");
        assert_eq!(fill("{{", &[]), "{{");
        assert_eq!(jtext(Some(&json!("<img src=x onerror=alert(1)>"))), "&lt;img src=x onerror=alert(1)&gt;");
        assert_eq!(jtext(Some(&json!(12))), "12");
        assert_eq!(jtext(None), "?");
        // the CSP names the script by its SHA-256 (base64): the known digest of "abc"
        assert_eq!(script_hash("abc"), "sha256-ungWv48Bz+pBQUDeXa4iI7ADYaOWF3qctBD/YfIAFa0=");
    }

    #[test]
    fn file_names_are_plain() {
        assert_eq!(
            view_file("cornell-box", "pt+oidn", "16 spp", ViewKind::Image),
            "view/cornell-box/pt-oidn_16-spp.png"
        );
        assert_eq!(
            view_file("cornell box", "ic", "accuracy 0.2, 16 spp", ViewKind::Flip),
            "view/cornell_box/ic_accuracy-0.2-16-spp-flip.png"
        );
        assert_eq!(href("a b/ü.png"), "a%20b/%C3%BC.png");
        assert_eq!(ladder(Some(&json!([[0.4000000059604645, 4], [0.1, 64]]))), "0.4:4, 0.1:64");
        assert_eq!(ladder(Some(&json!([16, 1024]))), "16, 1024");
        assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }

    fn report(dir: &Path, with_views: bool) -> Value {
        let runs = json!([
            { "method": "pt", "setting": "4 spp", "seconds": 0.1, "psnr_linear": 20.0, "flip": 0.3, "order": 0, "steal": 0.125 },
            { "method": "pt", "setting": "64 spp", "seconds": 1.0, "psnr_linear": 30.0, "flip": 0.1 },
            { "method": "pt", "setting": "1024 spp", "seconds": 16.0, "psnr_linear": 42.0, "flip": 0.02 },
            { "method": "ic", "setting": "accuracy 0.2, 4 spp", "seconds": 0.4, "psnr_linear": 31.0, "acceleration": 2.5 },
            { "method": "ic", "setting": "accuracy 0.2, 64 spp", "seconds": 1.2, "psnr_linear": 33.0, "acceleration": 1.5, "baseline_seconds_same_flip": null, "acceleration_flip": null },
            { "method": "ic+oidn", "setting": "accuracy 0.2, 4 spp", "seconds": 0.45, "psnr_linear": 34.0 },
            { "method": "ic+oidn", "setting": "accuracy 0.2, 64 spp", "seconds": 1.25, "psnr_linear": 35.0 }
        ]);
        let r = json!({ "scenes": [{ "scene": "box </script>", "width": 4, "height": 4, "runs": runs, "table2": { "total_seconds": 0.4 }, "files": [] }] });
        if with_views {
            let img = Image::new(4, 4);
            write_reference_view(dir, "box </script>", &img).unwrap();
            for x in r["scenes"][0]["runs"].as_array().unwrap() {
                write_views(
                    dir,
                    "box </script>",
                    x["method"].as_str().unwrap(),
                    x["setting"].as_str().unwrap(),
                    &img,
                    &img,
                )
                .unwrap();
            }
        }
        r
    }

    #[test]
    fn equal_time_picks_nearest_in_log_time() {
        let d = tempfile::tempdir().unwrap();
        let r = report(d.path(), true);
        let s = scene_view(&r["scenes"][0], d.path()).unwrap();
        assert!(!s.legacy);
        // Table 2's run (0.4 s) is the IC shown; PT nearest to 0.4 s in log time is 64 spp (1 s: ×2.5 vs 4 spp's ×4)
        assert_eq!(s.best_ic, Some(3));
        assert_eq!(s.equal_time["ic"], 3);
        assert_eq!(s.equal_time["pt"], 1);
        assert_eq!(s.equal_time["ic+oidn"], 5, "IC + OIDN: the best IC run's setting");
        assert!(!s.equal_time.contains_key("pt+oidn"), "no PT + OIDN runs, no PT + OIDN view");
        assert!(d.path().join("view/box___script_/ic_accuracy-0.2-4-spp-flip.png").is_file());
    }

    #[test]
    fn page_escapes_and_lists_every_image() {
        let d = tempfile::tempdir().unwrap();
        let r = report(d.path(), true);
        let html = page(&r, d.path()).unwrap();
        assert!(!html.contains("box </script>"), "a scene name must not close the script or break the markup");
        assert!(html.contains("box &lt;/script&gt;"));
        // the IC run with null FLIP fields lies outside the ladder; the one without them (an older audit) is blank
        assert_eq!(html.matches("outside the ladder").count(), 1, "{html}");
        // 1 reference + 7 runs × 3 images, each in the preload list
        let pre = &html[html.find("class=\"preload\"").unwrap()..];
        assert_eq!(pre.matches("<img ").count(), 22);
        for tag in ["{{", "}}"] {
            assert!(!html.contains(tag), "a template placeholder was left: {tag}");
        }
        assert!(html.contains("id=\"run-box___script_-3\" class=\"link eq\""));
        // a run's place in the schedule and its steal (from 1, in %), blank where the audit has neither
        assert!(html.contains("<td>1</td><td>12.5 %</td>"), "{html}");
        assert_eq!(html.matches("<td></td><td></td><td><a href").count(), 6, "{html}");
    }

    #[test]
    fn legacy_audit_shows_what_it_has() {
        let d = tempfile::tempdir().unwrap();
        let r = report(d.path(), false);
        let img = Image::new(4, 4);
        img.write_png(&d.path().join("ic-box___script_.png"), 0.0).unwrap();
        img.write_png(&d.path().join("reference-box___script_.png"), 0.0).unwrap();
        let s = scene_view(&r["scenes"][0], d.path()).unwrap();
        assert!(s.legacy);
        assert_eq!(s.reference.as_deref(), Some("reference-box___script_.png"));
        assert_eq!(s.runs[3].img.as_deref(), Some("ic-box___script_.png"));
        assert!(s.runs[3].diff.is_none() && s.runs[0].img.is_none());
        assert_eq!(s.equal_time.keys().collect::<Vec<_>>(), ["ic"]);
        let html = page(&r, d.path()).unwrap();
        assert!(html.contains("predates the viewer"));
    }

    #[test]
    fn not_an_audit_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        assert!(page(&json!({ "x": 1 }), d.path()).is_err());
        assert!(write_html(d.path()).is_err(), "no report.json");
    }
}
