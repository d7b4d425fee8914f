//! Budgets and flag rules that mean what they say: counts, --time, --dump, --ic-load, the translational
//! scale, config files.
use super::*;

#[test]
fn budget_rules_hold() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let out = |n: &str| p.join(n);
    // zero counts are refused (one rule: a count of samples, passes, threads or pixels must be >= 1)
    for args in [
        &["--spp", "0"][..],
        &["--set", "budget.max_spp=0", "--time", "1"],
        &["--set", "budget.min_spp=8", "--set", "budget.max_spp=4", "--accuracy", "0.1"],
        &["--threads", "0", "--spp", "1"],
        &["--width", "0"],
        &["--set", "ic.initial_rays=0", "--method", "ic"],
    ] {
        let o = irrcache().args(["render", "--method", "pt"]).args(args).arg("-o").arg(out("z.exr")).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?} must be refused: {}", text(&o));
        assert!(text(&o).contains("out of range"), "{args:?}: {}", text(&o));
        assert!(!out("z.exr").exists());
    }
    // --dump without --method ic, and a dump path that is a file
    let o = irrcache()
        .args(["render", "--method", "pt", "--spp", "1", "--width", "8", "--dump"])
        .arg(out("dump"))
        .arg("-o")
        .arg(out("y.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--dump") && text(&o).contains("--method ic"), "{}", text(&o));
    std::fs::write(out("file"), b"x").unwrap();
    let o = irrcache()
        .args(["render", "--spp", "1", "--width", "8", "--method", "ic", "--dump"])
        .arg(out("file"))
        .arg("-o")
        .arg(out("y.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("not a folder"), "{}", text(&o));
    assert!(!out("y.exr").exists());
    // the audit refuses what render refuses
    for ic in ["0:0", "NaN:1", "0.1:0", "p0", "pNaN"] {
        let o = irrcache().args(["audit", "--width", "8", "--ic", ic, "--out"]).arg(out("audit")).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "--ic {ic}: {}", text(&o));
    }
    let o = irrcache().args(["audit", "--width", "4", "--out"]).arg(out("audit")).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    // --time with --method ic covers the build and the final render
    let st = out("t.json");
    let o = irrcache()
        .args(["render", "--width", "32", "--method", "ic", "--time", "3", "-q", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(out("t.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    let (build, render) = (s["ic"]["seconds_build"].as_f64().unwrap(), s["ic"]["seconds_render"].as_f64().unwrap());
    assert!(build > 0.0 && render > 0.0);
    // the final render stops once the time the build left is spent (one progressive pass may overshoot)
    assert!(build + render < 3.0 * 1.5 + 0.5, "build {build} s + final render {render} s against --time 3");
    // the progressive render (anytime.progressive, the default): one image per cycle, each later and with more
    // samples and better records than the one before, the last one the image written
    let images = s["ic"]["improve"]["images"].as_array().expect("the progressive render's images");
    let field = |i: &serde_json::Value, k: &str| i[k].as_f64().unwrap();
    assert!(images.len() >= 2, "{images:?}");
    for p in images.windows(2) {
        assert!(
            field(&p[1], "seconds") > field(&p[0], "seconds") && field(&p[1], "spp") > field(&p[0], "spp"),
            "{p:?}"
        );
        assert!(field(&p[1], "rays_per_record") >= field(&p[0], "rays_per_record"), "{p:?}");
    }
    let last = images.last().unwrap();
    assert_eq!(field(last, "spp"), s["pt"]["spp_min"].as_f64().unwrap());
    assert!(field(last, "rays_per_record") > field(&images[0], "rays_per_record"), "the records were refined");
    assert!(field(last, "current_share") > 0.8, "ic/primary serves most cached vertices: {last}");
    // anytime.progressive=false: refinement, then the final render (no images on the way)
    let o = irrcache()
        .args(["render", "--width", "32", "--time", "3", "-q", "--set", "anytime.progressive=false", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(out("t.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    assert_eq!(s["ic"]["improve"]["images"].as_array().map(Vec::len), Some(0), "{}", s["ic"]["improve"]);
    assert!(!s["ic"]["improve"]["refine"]["generations"].as_array().unwrap().is_empty());
    // a build that cannot fit: an error naming the budget, and no output
    let o = irrcache()
        .args(["render", "--width", "32", "--method", "ic", "--time", "0.001", "-q", "-o"])
        .arg(out("u.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--time"), "{}", text(&o));
    assert!(!out("u.exr").exists());
    // --ic-load with build flags: warned, and the stats report the loaded cache's own parameters
    let cache = out("c.irc");
    let o = irrcache()
        .args([
            "render",
            "--width",
            "32",
            "--spp",
            "1",
            "--method",
            "ic",
            "--set",
            "ic.accuracy=0.3",
            "-q",
            "--ic-save",
        ])
        .arg(&cache)
        .arg("-o")
        .arg(out("c.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let st = out("l.json");
    let o = irrcache()
        .args([
            "render",
            "--width",
            "32",
            "--spp",
            "1",
            "--method",
            "ic",
            "--set",
            "ic.accuracy=0.05",
            "--set",
            "ic.initial_rays=256",
            "--stats",
        ])
        .arg(&st)
        .arg("--ic-load")
        .arg(&cache)
        .arg("-o")
        .arg(out("l.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning: --ic-load: ic.accuracy, ic.initial_rays ignored"), "{err}");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    assert!(s["ic"]["params"].is_null(), "no build settings for a loaded cache: {}", s["ic"]);
    assert!(
        (s["ic"]["cache_params"]["accuracy"].as_f64().unwrap() - 0.3).abs() < 1e-6,
        "the file's accuracy: {}",
        s["ic"]["cache_params"]
    );
    // without build flags, no warning
    let o = irrcache()
        .args(["render", "--width", "32", "--spp", "1", "--method", "ic", "--ic-load"])
        .arg(&cache)
        .arg("-o")
        .arg(out("m.exr"))
        .output()
        .unwrap();
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("ignored"), "{}", text(&o));
    // the translational scale: fitted by a build, fixed by ic.translational_scale (which, being a lookup-time
    // factor, also overrides a loaded cache's), printed in the summary, range-checked, and exclusive of the flags
    // that turn the extrapolation off
    let st = out("fit.json");
    let o = irrcache()
        .args(["render", "--width", "32", "--spp", "1", "--method", "ic", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(out("f.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    assert!(
        s["ic"]["build"]["gradient_fit_pairs"].as_u64().unwrap() > 0
            && s["ic"]["cache_params"]["translational_fit"] == true,
        "{}",
        s["ic"]
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("record pairs)"), "{}", text(&o));
    for (extra, want) in [
        (&["--set", "ic.translational_scale=0.25"][..], 0.25),
        (&["--set", "ic.translational_scale=0.4", "--ic-load", cache.to_str().unwrap()][..], 0.4),
    ] {
        let o = irrcache()
            .args(["render", "--width", "32", "--spp", "1", "--method", "ic", "--stats"])
            .arg(&st)
            .args(extra)
            .arg("-o")
            .arg(out("g.exr"))
            .output()
            .unwrap();
        assert!(
            o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("ignored"),
            "{extra:?}: {}",
            text(&o)
        );
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
        let cp = &s["ic"]["cache_params"];
        assert!(
            (cp["translational_scale"].as_f64().unwrap() - want).abs() < 1e-6 && cp["translational_fit"] == false,
            "{extra:?}: {cp}"
        );
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(&format!("translational scale {want:.2},")),
            "{extra:?}: {}",
            text(&o)
        );
    }
    for (extra, want) in [
        (&["--set", "ic.translational_scale=1.5"][..], "ic.translational_scale=1.5 is out of range"),
        (&["--set", "ic.translational_scale=0.5", "--set", "ic.gradients=false"][..], "needs ic.gradients=true"),
    ] {
        let o = irrcache()
            .args(["render", "--width", "32", "--spp", "1", "--method", "ic", "-q"])
            .args(extra)
            .arg("-o")
            .arg(out("h.exr"))
            .output()
            .unwrap();
        assert!(!o.status.success() && text(&o).contains(want), "{extra:?}: {}", text(&o));
        assert!(!out("h.exr").exists());
    }
    // a config file: read, each key checked (a misspelt one is named), and --set wins over it
    std::fs::write(out("c.toml"), "[ic]\nkappa = 1.5\n[final_render]\nlight_samples = 3\n").unwrap();
    let st = out("cf.json");
    let o = irrcache()
        .args(["render", "--width", "16", "--spp", "1", "--method", "ic", "-q", "--preset", "paper", "--config"])
        .arg(out("c.toml"))
        .args(["--set", "ic.kappa=2", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(out("cf.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    let c = &s["config"];
    assert_eq!((c["ic"]["kappa"].as_f64(), c["final_render"]["light_samples"].as_u64()), (Some(2.0), Some(3)), "{c}");
    assert_eq!(c["ic"]["initial_rays"].as_u64(), Some(1024), "the paper preset under the file: {c}");
    assert!((s["ic"]["params"]["ic"]["kappa"].as_f64().unwrap() - 2.0).abs() < 1e-6, "the build took it: {}", s["ic"]);
    std::fs::write(out("bad.toml"), "[ic]\nkapa = 1.5\n").unwrap();
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "-q", "--config"])
        .arg(out("bad.toml"))
        .arg("-o")
        .arg(out("b.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("unknown parameter \"ic.kapa\" (did you mean ic.kappa?"), "{}", text(&o));
    assert!(!out("b.exr").exists());
    // `irrcache config` prints a file that --config reads back to the same parameters
    let o = irrcache().args(["config", "--preset", "gather", "--set", "ic.kappa=3"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(out("g.toml"), &o.stdout).unwrap();
    let o2 = irrcache().args(["config", "--config"]).arg(out("g.toml")).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&o2.stdout), String::from_utf8_lossy(&o.stdout), "{}", text(&o2));
}
