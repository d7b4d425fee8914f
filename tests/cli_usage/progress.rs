//! What a run prints: the device it chose, progress a log can read, the audit's steps, the summary line.
use super::*;

#[test]
fn backend_auto_never_picks_a_software_adapter_unasked() {
    let d = tempfile::tempdir().unwrap();
    let st = d.path().join("s.json");
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "16", "--spp", "1", "--backend", "auto", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(d.path().join("a.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let first = err.lines().next().unwrap_or("");
    assert!(first.starts_with("device: "), "the first line names the device: {err}");
    let gpus = irrcache_gpu::context::adapter_names();
    let hardware = gpus
        .iter()
        .any(|n| !["llvmpipe", "lavapipe", "swiftshader", "warp"].iter().any(|s| n.to_lowercase().contains(s)));
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    if !hardware {
        // CI: lavapipe is the only adapter, and auto must not take it
        assert!(first.starts_with("device: CPU"), "{first}");
        assert_eq!(stats["backend"], "Cpu");
        // nor may --backend gpu: an error naming the software adapter and --adapter, not a run 10× slower
        let o = irrcache()
            .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "--backend", "gpu", "-q", "-o"])
            .arg(d.path().join("g.exr"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.code() == Some(1) && e.contains("no hardware GPU") && e.contains("--adapter"), "{e}");
        assert!(!d.path().join("g.exr").exists());
    }
    // named, a software adapter is used (this is how the CI "GPU" runs)
    if std::env::var_os("CI").is_some() || gpus.iter().any(|n| n.to_lowercase().contains("llvmpipe")) {
        let o = irrcache()
            .args([
                "render",
                "--method",
                "pt",
                "--width",
                "16",
                "--spp",
                "1",
                "--backend",
                "auto",
                "--adapter",
                "llvmpipe",
                "-o",
            ])
            .arg(d.path().join("b.exr"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.lines().next().unwrap_or("").starts_with("device: GPU llvmpipe"), "{err}");
    }
    // --backend cpu says so too
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-o"])
        .arg(d.path().join("c.exr"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).starts_with("device: CPU"), "{}", text(&o));
}

#[test]
fn progress_is_readable_in_a_log() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("c.irc");
    // stderr is a pipe here: plain lines, one per update with the interval at 0
    let o = irrcache()
        .env("IRRCACHE_PROGRESS_INTERVAL", "0")
        .args(["render", "--width", "48", "--spp", "8", "--method", "ic", "--ic-save"])
        .arg(&cache)
        .arg("-o")
        .arg(d.path().join("a.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("ic final render: started") && err.contains("ic final render: done in"),
        "the IC final render named as such:\n{err}"
    );
    let line = err
        .lines()
        .find(|l| l.starts_with("ic final render: ") && l.contains("% (") && l.contains("eta"))
        .unwrap_or_else(|| panic!("a percent/ETA line:\n{err}"));
    assert!(line.contains("elapsed"), "{line}");
    assert!(!err.contains("\r") && !err.contains("\x1b["), "no terminal control characters in a log");
    // a loaded cache is named as such, not a 0-second build
    let o = irrcache()
        .env("IRRCACHE_PROGRESS_INTERVAL", "0")
        .args(["render", "--width", "48", "--spp", "2", "--method", "ic", "--ic-load"])
        .arg(&cache)
        .arg("-o")
        .arg(d.path().join("b.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("ic: loading the cache: started") && err.contains("loaded from"), "{err}");
    assert!(!err.contains("build 0.00 s"), "{err}");
    assert!(!err.contains("lookups missed"), "the same view: no warning about a foreign cache\n{err}");
    // a cache built for another camera of the same scene (one that looks out of the box): most lookups of this
    // view miss, and the render says so
    let scene = d.path().join("two.gltf");
    let mut g: serde_json::Value =
        serde_json::from_slice(&std::fs::read(common::fixture("cornell-box/cornell-box.gltf")).unwrap()).unwrap();
    g["nodes"].as_array_mut().unwrap().push(
        serde_json::json!({ "name": "out", "camera": 0, "translation": [0.05, 0.5, 0.05], "rotation": [0.0, 0.0, 0.0, 1.0] }),
    );
    let n = g["nodes"].as_array().unwrap().len() - 1;
    g["scenes"][0]["nodes"].as_array_mut().unwrap().push(serde_json::json!(n));
    std::fs::write(&scene, g.to_string()).unwrap();
    std::fs::copy(common::fixture("cornell-box/cornell-box.bin"), d.path().join("cornell-box.bin")).unwrap();
    let other = d.path().join("out.irc");
    let run = |extra: &[&str], out: &str| {
        irrcache()
            .arg("render")
            .arg(&scene)
            .args(["--width", "32", "--spp", "1", "--method", "ic"])
            .args(extra)
            .arg("-o")
            .arg(d.path().join(out))
            .output()
            .unwrap()
    };
    assert!(run(&["--camera", "out", "-q", "--ic-save", other.to_str().unwrap()], "o.exr").status.success());
    let o = run(&["--ic-load", other.to_str().unwrap()], "m.exr");
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("lookups missed") && err.contains("another camera"), "{err}");
}

#[test]
fn audit_progress_names_each_scene_method_and_setting() {
    let d = tempfile::tempdir().unwrap();
    let scene = common::fixture("cornell-box/cornell-box.gltf");
    let o = irrcache()
        .arg("audit")
        .arg(&scene)
        .args(["--width", "16", "--ref-spp", "8", "--pt-spp", "1,2", "--ic", "0.4:1", "--lookups", "0", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    // 2 reference halves, then the PT and IC rungs interleaved (PT 1, IC 1, PT 2)
    for (k, what) in
        ["reference half 1", "reference half 2", "PT 1 spp", "IC accuracy 0.4, 1 spp", "PT 2 spp"].iter().enumerate()
    {
        let line = err
            .lines()
            .find(|l| l.starts_with(&format!("[{}/5]", k + 1)))
            .unwrap_or_else(|| panic!("no step {} line:\n{err}", k + 1));
        assert!(line.contains(what) && line.contains("eta"), "step {}: {line}", k + 1);
    }
    assert!(err.contains("[5/5] all done"), "{err}");
}

#[test]
fn the_ic_summary_line_gives_the_whole_time_and_its_parts() {
    let t = tempfile::tempdir().unwrap();
    let o = irrcache()
        .args(["render", "--method", "ic", "--width", "24", "--time", "1.5", "-o"])
        .arg(t.path().join("ic.exr"))
        .output()
        .unwrap();
    let e = text(&o);
    assert!(o.status.success(), "{e}");
    let line = e.lines().find(|l| l.starts_with("cornell-box: 24x24")).unwrap_or_else(|| panic!("{e}"));
    // "T s (build B s, refinement R s, final render F s)": T = B + R + F (to the printed rounding)
    let num = |key: &str| -> f64 {
        let rest = line.split(key).nth(1).unwrap_or_else(|| panic!("{key:?} in {line}"));
        rest.trim_start().split(' ').next().unwrap().parse().unwrap()
    };
    let total: f64 =
        line.split(", ").find(|p| p.contains(" s (build")).unwrap().split(' ').next().unwrap().parse().unwrap();
    let parts = num("(build ") + num("refinement ") + num("final render ");
    assert!((total - parts).abs() <= 0.02, "{line}");
    assert!(total >= 1.0, "the whole --time 1.5 run, not its final render alone: {line}");
}
