//! `report.html` from a tiny audit, in a real headless browser: `irrcache audit` writes the page and every viewer
//! image, `irrcache report DIR` rebuilds the same page from report.json, and tests/browser/report.test.mjs drives
//! Debian's chromium over it through playwright-core (no console error, every image decodes, keys and buttons
//! switch the image, the slider moves the split, zoom and pan stay in sync, exposure, table rows; see that file).
//! The screenshots stay in `target/tmp/report-html/`. Under CI (env CI) a missing node, chromium or playwright-core
//! (scripts/setup.sh installs them) fails the test; elsewhere it prints SKIP and returns after the Rust-side checks.
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn on_path(exe: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|p| std::env::split_paths(&p).map(|d| d.join(exe)).find(|f| f.is_file()))
}

fn missing(what: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("CI needs {what} for the report.html browser test (bash scripts/setup.sh installs it)");
    }
    eprintln!("SKIP report.html browser test: {what} not found (bash scripts/setup.sh installs it)");
}

fn irrcache(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_irrcache")).args(args).arg(dir).output().unwrap()
}

#[test]
fn report_html_in_chromium() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-html");
    let _ = std::fs::remove_dir_all(&out);
    let audit = out.join("audit");
    let scene = root.join("fixtures/cornell-box/cornell-box.gltf");
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
        .args([
            "audit",
            "--width",
            "16",
            "--ref-spp",
            "64",
            "--pt-spp",
            "2,8,32",
            "--ic",
            "0.4:2,0.3:8",
            "--lookups",
            "0",
            "-q",
            "--out",
        ])
        .arg(&audit)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "audit: {}", String::from_utf8_lossy(&o.stderr));
    eprintln!("tiny audit: {:.1} s", t.elapsed().as_secs_f64());
    let html = audit.join("report.html");
    let page = std::fs::read_to_string(&html).expect("audit writes report.html");
    // every run's image, ×16 difference and FLIP map beside the page, each referenced by it
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(audit.join("report.json")).unwrap()).unwrap();
    let sc = &r["scenes"][0];
    let name = sc["scene"].as_str().unwrap();
    let runs = sc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 10, "PT, PT + OIDN × 3 and IC, IC + OIDN × 2");
    let mut files = vec![irrcache::report::reference_file(name)];
    for run in runs {
        for k in
            [irrcache::report::ViewKind::Image, irrcache::report::ViewKind::Diff16, irrcache::report::ViewKind::Flip]
        {
            files.push(irrcache::report::view_file(
                name,
                run["method"].as_str().unwrap(),
                run["setting"].as_str().unwrap(),
                k,
            ));
        }
    }
    for f in &files {
        let img = image::open(audit.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(
            (img.width(), img.height()),
            (sc["width"].as_u64().unwrap() as u32, sc["height"].as_u64().unwrap() as u32),
            "{f}"
        );
        assert!(page.contains(&format!("src=\"{f}\"")), "report.html does not show {f}");
    }
    // the FLIP map of a 2-spp image is not black
    let flip = image::open(audit.join(&files[3])).unwrap().to_rgb8();
    assert!(flip.pixels().any(|p| p.0.iter().any(|&c| c > 64)), "a 2-spp FLIP map shows error");
    for remote in ["src=\"http", "href=\"http", "url(http", "src=\"//", "href=\"//", "fetch(", "XMLHttpRequest"] {
        assert!(!page.contains(remote), "the page must not reach the network: {remote}");
    }
    assert!(std::fs::read_to_string(audit.join("report.md")).unwrap().contains("[report.html](report.html)"));
    // `irrcache report DIR` rebuilds the same page without rendering
    std::fs::remove_file(&html).unwrap();
    let o = irrcache(&["report"], &audit);
    assert!(o.status.success(), "report: {}", String::from_utf8_lossy(&o.stderr));
    let again = std::fs::read_to_string(&html).unwrap();
    if let Some(i) = again
        .bytes()
        .zip(page.bytes())
        .position(|(a, b)| a != b)
        .or((again.len() != page.len()).then_some(again.len().min(page.len())))
    {
        let near = |s: &str| s.get(i.saturating_sub(80)..(i + 80).min(s.len())).unwrap_or("").to_string();
        panic!(
            "irrcache report must rebuild the audit's page: they differ at byte {i}:\n{}\n---\n{}",
            near(&page),
            near(&again)
        );
    }
    let o = irrcache(&["report"], &out.join("nothing-here"));
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("report.json"),
        "a folder without report.json is an error"
    );

    // the browser
    let Some(node) = on_path("node") else { return missing("node") };
    let chromium =
        std::env::var_os("CHROMIUM").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if !chromium.is_file() {
        return missing("chromium (apt-get install chromium)");
    }
    let browser = root.join("tests/browser");
    if !browser.join("node_modules/playwright-core/package.json").is_file() {
        return missing("playwright-core (npm ci --prefix tests/browser)");
    }
    let shots = out.join("screenshots");
    let t = Instant::now();
    let mut child = Command::new(node)
        .arg(browser.join("report.test.mjs"))
        .arg(&html)
        .arg(&shots)
        .env("CHROMIUM", &chromium)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(180);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "the browser test ran past 180 s: {}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let o = child.wait_with_output().unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    eprintln!("browser test: {:.1} s\n{log}", t.elapsed().as_secs_f64());
    assert!(status.success(), "the browser test failed:\n{log}");
    for f in ["report.png", "viewer.png"] {
        let img = image::open(shots.join(f)).unwrap_or_else(|e| panic!("screenshot {f}: {e}"));
        assert!(img.width() >= 400 && img.height() >= 200, "{f}: {}×{}", img.width(), img.height());
    }

    // the same page rebuilt from a hostile report.json: no injected script may run, the page's own must
    let hostile = hostile_copy(&audit, &out.join("hostile"));
    let node = on_path("node").unwrap();
    let o = Command::new(node)
        .arg(browser.join("hostile.test.mjs"))
        .arg(hostile.join("report.html"))
        .env("CHROMIUM", &chromium)
        .output()
        .unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    eprintln!("hostile page: {log}");
    assert!(o.status.success(), "the hostile page test failed:\n{log}");
}

/// Markup that runs a script if a page inlines it unescaped.
const INJECT: &str = "<img src=x onerror=\"window.__pwned=1;alert(1)\"><script>window.__pwned=2</script>{{JS}}";

/// A copy of the audit folder `from` whose report.json carries `INJECT` in every text and number field a page
/// shows, rebuilt by `irrcache report`; the page's text is checked here (nothing raw), the browser checks the rest.
fn hostile_copy(from: &Path, to: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to.join("view")).unwrap();
    fn copy_dir(a: &Path, b: &Path) {
        for e in std::fs::read_dir(a).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                std::fs::create_dir_all(b.join(e.file_name())).unwrap();
                copy_dir(&p, &b.join(e.file_name()));
            } else {
                std::fs::copy(&p, b.join(e.file_name())).unwrap();
            }
        }
    }
    copy_dir(from, to);
    let mut r: serde_json::Value = serde_json::from_slice(&std::fs::read(to.join("report.json")).unwrap()).unwrap();
    for k in ["cpu", "os", "logical_cpus", "threads"] {
        r["machine"][k] = serde_json::json!(INJECT);
    }
    for k in ["width", "ref_spp"] {
        r["params"][k] = serde_json::json!(INJECT);
    }
    r["device"] = serde_json::json!(INJECT);
    r["denoiser"] = serde_json::json!(INJECT);
    for run in r["scenes"][0]["runs"].as_array_mut().unwrap() {
        run["records"] = serde_json::json!(INJECT);
    }
    std::fs::write(to.join("report.json"), serde_json::to_vec(&r).unwrap()).unwrap();
    let o = irrcache(&["report"], to);
    assert!(o.status.success(), "report of the hostile copy: {}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(to.join("report.html")).unwrap();
    assert!(
        !page.contains("<img src=x") && !page.contains("<script>window.__pwned"),
        "a value from report.json reached the page as markup"
    );
    assert!(page.contains("&lt;img src=x"), "the hostile values are shown, escaped");
    assert_eq!(page.matches("<script>").count(), 1, "one script: the page's own (the other is type=application/json)");
    let csp = page
        .split("Content-Security-Policy\" content=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("a CSP meta tag");
    assert!(
        csp.contains(&irrcache::report::script_hash(include_str!("../src/report/viewer.js")))
            && !csp.split("script-src").nth(1).unwrap().contains("unsafe-inline"),
        "the CSP runs only the page's own script: {csp}"
    );
    to.to_path_buf()
}

/// Every committed audit page (`docs/*/report.html`) names only files that are committed beside it: an audit copied
/// into docs/ without its `view/` images must have its page rebuilt there (`irrcache report DIR`), which then links
/// what it has.
#[test]
fn committed_audit_pages_name_only_files_beside_them() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let mut pages = 0;
    for entry in std::fs::read_dir(&docs).unwrap().flatten() {
        let page = entry.path().join("report.html");
        let Ok(html) = std::fs::read_to_string(&page) else { continue };
        pages += 1;
        let mut missing = Vec::new();
        for attr in ["src=\"", "href=\""] {
            for piece in html.split(attr).skip(1) {
                let target = piece.split('"').next().unwrap();
                // local files only: not anchors, links out or data
                if target.is_empty() || target.starts_with('#') || target.contains(':') {
                    continue;
                }
                let path = entry.path().join(target.split('#').next().unwrap());
                if !path.is_file() {
                    missing.push(target.to_string());
                }
            }
        }
        assert!(
            missing.is_empty(),
            "{} names {} files that are not beside it (rebuild it with `irrcache report {}`): {:?}",
            page.display(),
            missing.len(),
            entry.path().display(),
            &missing[..missing.len().min(5)]
        );
    }
    assert!(pages >= 3, "the committed audits (docs/audit*) have their pages: {pages}");
}
