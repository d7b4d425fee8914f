//! The command line as its users meet it: help on every flag, `--backend auto` never choosing a
//! software adapter unasked, progress a log can read, and budgets and flag rules that mean what they say.
mod common;
use clap::CommandFactory;
use std::process::{Command, Output};

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Every argument of every subcommand, by path, without help text.
fn missing_help(cmd: &clap::Command, path: &str, out: &mut Vec<String>) {
    for a in cmd.get_arguments() {
        let id = a.get_id().as_str();
        if id == "help" || id == "version" {
            continue;
        }
        if a.get_help().is_none_or(|h| h.to_string().trim().is_empty()) {
            out.push(format!("{path} {id}"));
        }
    }
    for s in cmd.get_subcommands() {
        if s.get_about().is_none() {
            out.push(format!("{path} {} (the subcommand itself)", s.get_name()));
        }
        missing_help(s, &format!("{path} {}", s.get_name()), out);
    }
}

#[test]
fn every_flag_and_argument_has_help() {
    let cmd = irrcache::cli::Cli::command();
    cmd.clone().debug_assert();
    let mut missing = Vec::new();
    missing_help(&cmd, "irrcache", &mut missing);
    assert!(missing.is_empty(), "arguments without help text: {missing:#?}");
    // `render --help` lists what a user needs, at most 30 flags, under headings; the parameters are keys of one
    // config (docs/parameters.md), reached through --preset, --config and --set
    let o = irrcache().args(["render", "--help"]).output().unwrap();
    assert!(o.status.success());
    let h = String::from_utf8_lossy(&o.stdout);
    let flags = h.lines().filter(|l| l.trim_start().starts_with("--") || l.trim_start().starts_with("-h")).count()
        + h.lines().filter(|l| l.trim_start().starts_with("-q") || l.trim_start().starts_with("-o")).count();
    assert!((20..=30).contains(&flags), "render --help lists {flags} flags:\n{h}");
    for heading in ["Irradiance cache (--method ic):", "Parameters (every one: docs/parameters.md"] {
        assert!(h.contains(heading), "no heading {heading:?} in render --help:\n{h}");
    }
    let p = h.find("Parameters (every one").unwrap();
    assert!(h[p..].contains("--set <KEY=VALUE>") && !h[..p].contains("--set"), "--set under its heading:\n{h}");
    assert!(!h.contains("--ic-accuracy") && !h.contains("--max-depth"), "no parameter has a flag of its own:\n{h}");
    assert!(h.contains("[default: 512]"), "defaults are shown:\n{h}");
}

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
    for ic in ["0:0", "NaN:1", "0.1:0"] {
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
fn the_default_config_is_the_library_defaults_with_two_exceptions() {
    // `render --method ic` with no parameter builds with BuildParams::default() and renders with
    // FinalParams::default(), but for path reuse and the brightness weighting of the record density: the library's
    // are 0, the paper's plain evaluation and relative criteria (what the closed-form and stage tests are written
    // for), and the config's are record::REUSE_GROUP and record::BRIGHTNESS on both backends
    use clap::Parser;
    use irrcache::cli::{Cli, Cmd};
    use irrcache::reference::ic::{build::BuildParams, primary::FinalParams, record, refine};
    let options = |args: &[&str]| {
        let cli = Cli::try_parse_from(["irrcache", "render", "--method", "ic"].iter().chain(args)).unwrap();
        let Cmd::Render(r) = cli.cmd else { panic!("not a render") };
        r.ic.options(&r.config.resolve().unwrap(), 0)
    };
    // the cache is the default method
    let cli = Cli::try_parse_from(["irrcache", "render"]).unwrap();
    let Cmd::Render(r) = cli.cmd else { panic!("not a render") };
    assert_eq!(r.method, irrcache::render::Method::Ic);
    let o = options(&[]);
    let mut want = BuildParams::default();
    want.ic.reuse_group = record::REUSE_GROUP;
    want.ic.brightness = record::BRIGHTNESS;
    assert_eq!(o.build, want);
    assert!(want.ic.reuse_group > 1 && BuildParams::default().ic.reuse_group == 0);
    assert!(want.ic.brightness > 0.0 && BuildParams::default().ic.brightness == 0.0);
    assert_eq!(format!("{:?}", o.final_params), format!("{:?}", FinalParams::default()));
    assert_eq!(
        (o.refine_share, o.densify_share, o.translational_scale),
        (refine::REFINE_SHARE, refine::DENSIFY_SHARE, None)
    );
    // the gather preset: 128-ray records, no refinement
    let g = options(&["--preset", "gather"]);
    assert_eq!((g.build.ic.gather, g.build.ic.initial_rays, g.refine_share), (1, record::GATHER_FIRST_ROUND_RAYS, 0.0));
    assert_eq!(BuildParams { ic: want.ic, ..g.build.clone() }, want, "the gather preset changes only the records");
}

#[test]
fn the_parameter_reference_is_generated_from_the_definitions() {
    // docs/parameters.md is `irrcache config --markdown`; every key is in it, with its default
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/parameters.md")).unwrap();
    let generated = irrcache::reference::config::Config::reference_table();
    assert_eq!(
        committed.trim_end(),
        generated.trim_end(),
        "docs/parameters.md is stale: irrcache config --markdown > docs/parameters.md"
    );
    let d = irrcache::reference::config::Config::default();
    for p in irrcache::reference::config::PARAMS {
        let row = committed
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.key)))
            .unwrap_or_else(|| panic!("{} missing", p.key));
        assert!(row.contains(&format!("| {} |", d.value_text(p.key).unwrap())), "{row}");
    }
}

#[test]
fn version_names_the_commit_the_features_and_the_libraries() {
    let o = irrcache().arg("--version").output().unwrap();
    assert!(o.status.success());
    let v = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(v.starts_with(&format!("irrcache {} (commit ", env!("CARGO_PKG_VERSION"))), "{v}");
    // the checkout's commit (CI builds a clone), as git names it
    let head = Command::new("git").args(["rev-parse", "--short=10", "HEAD"]).output().unwrap();
    let head = String::from_utf8_lossy(&head.stdout).trim().to_string();
    assert!(head.is_empty() || v.contains(&format!("commit {head};")), "{v} (HEAD {head})");
    // the default build's features and the versions of what it links, read from the libraries themselves
    assert!(v.contains("features embree, denoise"), "{v}");
    let version_of = |lib: &str| -> Vec<u32> {
        let rest = v.split(&format!("{lib} ")).nth(1).unwrap_or_else(|| panic!("{lib} missing: {v}"));
        rest.split([',', ')']).next().unwrap().split('.').map(|x| x.trim().parse().unwrap()).collect()
    };
    assert_eq!(version_of("Embree")[0], 4, "{v}");
    assert_eq!(version_of("OpenImageDenoise")[0], 2, "{v}");
    assert_eq!(text(&irrcache().arg("-V").output().unwrap()), v, "-V is --version");
}

#[test]
fn lookat_and_fov_move_the_camera_and_bad_ones_are_named() {
    use irrcache::reference::image::Image;
    let t = tempfile::tempdir().unwrap();
    let render = |name: &str, extra: &[&str]| {
        let o = irrcache()
            .args(["render", "--method", "pt", "--width", "24", "--spp", "4", "-q"])
            .args(extra)
            .arg("-o")
            .arg(t.path().join(name))
            .arg("--stats")
            .arg(t.path().join(format!("{name}.json")))
            .output()
            .unwrap();
        (o.status.code(), text(&o))
    };
    // the built-in Cornell box's own camera, and the same view given by --lookat: the same image
    let cam = irrcache::reference::scene::Scene::cornell_box().camera(None).unwrap();
    let (p, f) = (cam.position, cam.position + cam.forward);
    let same = format!("{},{},{},{},{},{},{},{},{}", p.x, p.y, p.z, f.x, f.y, f.z, cam.up.x, cam.up.y, cam.up.z);
    assert_eq!(render("a.exr", &[]).0, Some(0));
    assert_eq!(render("b.exr", &["--lookat", &same]).0, Some(0));
    let (a, b) = (Image::read_exr(&t.path().join("a.exr")).unwrap(), Image::read_exr(&t.path().join("b.exr")).unwrap());
    let psnr = irrcache::reference::metrics::psnr_linear(&a, &b);
    assert!(psnr > 60.0, "the scene's view through --lookat: {psnr:.1} dB");
    // another view, and a narrower field of view: other images, named in the stats
    assert_eq!(
        render("c.exr", &["--lookat", &format!("{},{},{},{},{},{}", p.x + 0.3, p.y, p.z, f.x, f.y, f.z)]).0,
        Some(0)
    );
    assert_eq!(render("d.exr", &["--fov", "20"]).0, Some(0));
    for n in ["c.exr", "d.exr"] {
        let c = Image::read_exr(&t.path().join(n)).unwrap();
        assert!(irrcache::reference::metrics::psnr_linear(&a, &c) < 30.0, "{n} is another view");
    }
    let st: serde_json::Value = serde_json::from_slice(&std::fs::read(t.path().join("d.exr.json")).unwrap()).unwrap();
    assert!(st["camera"].as_str().unwrap().ends_with("fov 20"), "{}", st["camera"]);
    // bad ones: one line naming the flag
    for (args, needle) in [
        (vec!["--lookat", "1,2,3"], "expected 6 or 9 numbers"),
        (vec!["--lookat", "1,1,1,1,1,1"], "same point"),
        (vec!["--lookat", "0,0,0,0,1,0"], "along the view"),
        (vec!["--lookat", "0,0,NaN,0,0,1"], "finite"),
        (vec!["--fov", "180"], "--fov 180"),
    ] {
        let (code, e) = render("bad.exr", &args);
        assert_eq!(code, Some(1), "{args:?}: {e}");
        assert!(e.contains(needle) && e.trim().lines().count() == 1, "{args:?}: {e}");
    }
    assert!(!t.path().join("bad.exr").exists());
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

#[test]
fn ctrl_c_during_the_render_writes_the_image_so_far_flagged_and_exits_130() {
    let t = tempfile::tempdir().unwrap();
    let (exr, stats) = (t.path().join("i.exr"), t.path().join("i.json"));
    let child = irrcache()
        .args(["render", "--method", "pt", "--width", "32", "--spp", "1000000", "-q", "-o"])
        .arg(&exr)
        .arg("--stats")
        .arg(&stats)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("wrote the image so far"), "{e}");
    let note = irrcache::reference::image::Image::read_exr_note(&exr, irrcache::render::INTERRUPTED_NOTE).unwrap();
    assert!(note.is_some_and(|n| n.starts_with("stopped by SIGINT")), "the EXR says it was cut short");
    let img = irrcache::reference::image::Image::read_exr(&exr).unwrap();
    assert!(img.data.iter().all(|v| v.is_finite()) && img.mean().max_element() > 0.0);
    let st: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(st["interrupted"], true);
    assert!(st["pt"]["spp_min"].as_u64().unwrap() >= 1, "every pixel has a sample: {}", st["pt"]);
    assert!(st["pt"]["spp_mean"].as_f64().unwrap() < 1e6, "cut short");
    // a finished render is not flagged
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "--spp", "2", "-q", "-o"])
        .arg(&exr)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        irrcache::reference::image::Image::read_exr_note(&exr, irrcache::render::INTERRUPTED_NOTE).unwrap(),
        None
    );
}

#[test]
fn aov_layers_go_into_the_exr_beside_the_image() {
    let t = tempfile::tempdir().unwrap();
    let render = |name: &str, extra: &[&str]| {
        irrcache()
            .args(["render", "--method", "pt", "--width", "16", "--spp", "4", "-q"])
            .args(extra)
            .arg("-o")
            .arg(t.path().join(name))
            .output()
            .unwrap()
    };
    assert!(render("plain.exr", &[]).status.success());
    let o = render("aov.exr", &["--aov", "albedo,normal,depth"]);
    assert!(o.status.success(), "{}", text(&o));
    // the beauty image is the first layer, the same pixels as without AOVs
    let read = |n: &str| irrcache::reference::image::Image::read_exr(&t.path().join(n)).unwrap();
    assert_eq!(read("plain.exr").data, read("aov.exr").data);
    let img = exr::prelude::read_all_flat_layers_from_file(t.path().join("aov.exr")).unwrap();
    let names: Vec<String> = img
        .layer_data
        .iter()
        .map(|l| l.attributes.layer_name.as_ref().map_or(String::new(), |n| n.to_string()))
        .collect();
    assert_eq!(names, ["beauty", "albedo", "normal", "depth"], "{names:?}");
    let chan = |layer: usize, name: &str| -> Vec<f32> {
        let c = img.layer_data[layer].channel_data.list.iter().find(|c| c.name.to_string() == name).unwrap();
        c.sample_data.values_as_f32().collect()
    };
    // inside the closed Cornell box every centre ray hits: unit normals, positive depths, albedos in [0, 1]
    let (nx, ny, nz) = (chan(2, "X"), chan(2, "Y"), chan(2, "Z"));
    assert!(nx.iter().zip(&ny).zip(&nz).all(|((x, y), z)| ((x * x + y * y + z * z).sqrt() - 1.0).abs() < 1e-3));
    assert!(chan(3, "Z").iter().all(|&d| d > 0.1 && d < 3.0), "depths in metres");
    assert!(chan(1, "R").iter().all(|&a| (0.0..=1.0).contains(&a)) && chan(1, "G").iter().any(|&a| a > 0.4));
    // what it cannot write, named
    let o = render("bad.exr", &["--aov", "direct"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("--aov \"direct\"") && text(&o).contains("albedo, normal, depth"), "{}", text(&o));
    let o = render("bad.exr", &["--aov", "depth", "--crop", "0,0,8,8"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
}
