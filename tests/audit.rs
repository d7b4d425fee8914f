//! `irrcache audit` in CI-sized settings: the report, tables and charts are written, the figures are finite, and
//! they are ordered as they must be (PSNR rises with the PT budget and with the IC budget).
use std::process::Command;

#[test]
fn audit_smoke() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
        .args([
            "audit",
            "--width",
            "24",
            "--ref-spp",
            "512",
            "--pt-spp",
            "4,16,64",
            "--ic",
            "0.4:4,0.2:64",
            "--lookups",
            "5000",
            "-q",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "report.md",
        "report.json",
        "psnr-vs-time.svg",
        "psnr-vs-time.png",
        "flip-vs-time.svg",
        "flip-vs-time.png",
        "fig3-equal-time-cornell-box.png",
        "fig4-diff16-cornell-box.png",
        "fig5-records-cornell-box.png",
    ] {
        let p = d.join(f);
        assert!(p.exists() && std::fs::metadata(&p).unwrap().len() > 100, "missing or empty: {f}");
    }
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("report.json")).unwrap()).unwrap();
    let scenes = r["scenes"].as_array().unwrap();
    assert_eq!(scenes.len(), 2, "the default audit covers the fixture scenes");
    for sc in scenes {
        let runs = sc["runs"].as_array().unwrap();
        let psnr = |m: &str| -> Vec<f64> {
            runs.iter().filter(|x| x["method"] == m).map(|x| x["psnr_linear"].as_f64().unwrap()).collect()
        };
        for m in ["pt", "pt+oidn", "ic", "ic+oidn"] {
            let v = psnr(m);
            assert!(v.len() >= 2 && v.iter().all(|x| x.is_finite() && *x > 10.0), "{m}: {v:?}");
            assert!(v.windows(2).all(|w| w[1] > w[0]), "{} {m}: PSNR must rise with the budget: {v:?}", sc["scene"]);
        }
        for run in runs {
            for k in ["seconds", "flip", "rel_mse", "psnr_srgb8"] {
                assert!(run[k].as_f64().is_some_and(f64::is_finite), "{k} not finite in {run}");
            }
        }
        // every IC run is scored against its baseline ladder (IC: PT; IC + OIDN: PT + OIDN)
        for run in runs.iter().filter(|x| x["method"] == "ic" || x["method"] == "ic+oidn") {
            assert!(run["acceleration"].as_f64().is_some_and(|a| a.is_finite() && a > 0.0), "no acceleration in {run}");
            // by FLIP too: read off the same ladder where the run's FLIP lies within it, else null (never made up)
            let base = if run["method"] == "ic" { "pt" } else { "pt+oidn" };
            let flips: Vec<(f64, f64)> = runs
                .iter()
                .filter(|x| x["method"] == base)
                .map(|x| (x["seconds"].as_f64().unwrap(), x["flip"].as_f64().unwrap()))
                .collect();
            let f = run["flip"].as_f64().unwrap();
            let (lo, hi) = flips.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
            match run["acceleration_flip"].as_f64() {
                Some(a) => {
                    assert!(
                        a.is_finite() && a > 0.0 && (lo..=hi).contains(&f),
                        "FLIP acceleration {a} for FLIP {f} in [{lo}, {hi}]: {run}"
                    );
                    let t = run["baseline_seconds_same_flip"].as_f64().unwrap();
                    assert!((t / run["seconds"].as_f64().unwrap() - a).abs() < 1e-6 * a);
                }
                None => assert!(
                    run["acceleration_flip"].is_null() && !(lo < f && f < hi),
                    "FLIP {f} inside [{lo}, {hi}] but not scored: {run}"
                ),
            }
        }
        // the rungs ran interleaved (PT 4, IC 0.4:4, PT 16, IC 0.2:64, PT 64), each + OIDN twin at its run's place,
        // and every run has its process CPU time and the steal meanwhile (Linux /proc)
        let order = |m: &str| -> Vec<u64> {
            runs.iter().filter(|x| x["method"] == m).map(|x| x["order"].as_u64().unwrap()).collect()
        };
        assert_eq!(order("pt"), [0, 2, 4], "PT rungs at the schedule's even places");
        assert_eq!(order("ic"), [1, 3], "IC rungs between them");
        assert_eq!(order("pt+oidn"), order("pt"));
        assert_eq!(order("ic+oidn"), order("ic"));
        for run in runs {
            let (cpu, steal) = (run["cpu_seconds"].as_f64().unwrap(), run["steal"].as_f64().unwrap());
            assert!(cpu >= 0.0 && cpu.is_finite() && (0.0..=1.0).contains(&steal), "{run}");
        }
        // the reference's own noise, from its two halves, and the PSNRs with it taken out (never lower)
        let noise = sc["reference_noise_psnr"].as_f64().unwrap();
        assert!(noise.is_finite() && noise > 20.0, "reference noise {noise}");
        assert!(runs
            .iter()
            .all(|x| x["psnr_linear_corrected"].as_f64().unwrap() >= x["psnr_linear"].as_f64().unwrap()));
        let t2 = &sc["table2"];
        assert!(
            t2["ic_records"].as_u64().unwrap() > 0
                && t2["pt_seconds_same_psnr"].as_f64().unwrap() > 0.0
                && t2["acceleration"].as_f64().unwrap() > 0.0
        );
        // the lookup cost, by count rather than by time (timed assertions flake on shared machines)
        let t1 = &sc["table1"]["runs"];
        let (off, on) = (t1[0]["visited_per_lookup"].as_f64().unwrap(), t1[1]["visited_per_lookup"].as_f64().unwrap());
        assert!(on < off, "validity-radius clamping must cut the records visited per lookup: {off} -> {on}");
    }
    // the denoiser helps at low spp (what users expect of it)
    let sc = &scenes[0]["runs"];
    let first =
        |m: &str| sc.as_array().unwrap().iter().find(|x| x["method"] == m).unwrap()["psnr_linear"].as_f64().unwrap();
    assert!(first("pt+oidn") > first("pt"), "OIDN must improve the 4-spp image");
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("Table 1") && md.contains("Table 2") && md.contains("Machine:"));
    assert!(
        md.contains("| order | method | setting | time s | CPU s | CPU / time | steal |")
            && md.contains("| 2 | ic | accuracy 0.4, 4 spp |"),
        "the run-order table"
    );
    // the reference is cached: a second run reuses it; a rung may set the first round's rays (ACC:SPP:RAYS), the
    // build's resolution scale (ACC:SPP:RAYS:SCALE) and the records' κ (ACC:SPP:RAYS:SCALE:KAPPA), any of them empty;
    // and one progressive render (pT) gives a run per image it delivered
    let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
        .args([
            "audit",
            "--width",
            "24",
            "--ref-spp",
            "512",
            "--pt-spp",
            "4,16",
            "--ic",
            "0.4:4,0.4:4:1000,0.4:4::0.5,0.4:4:::3,p2",
            "--lookups",
            "0",
            "-q",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["scenes"][0]["reference_cached"], true);
    // a damaged cached half is rendered again and replaced (the audit's own file, though it read its header)
    let half = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.file_name().unwrap().to_string_lossy().ends_with("half0.exr"))
        .expect("a cached reference half");
    let mut bytes = std::fs::read(&half).unwrap();
    bytes.truncate(bytes.len() / 2);
    let again = d.join("again");
    std::fs::create_dir(&again).unwrap();
    std::fs::write(again.join(half.file_name().unwrap()), &bytes).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
        .args([
            "audit",
            "--width",
            "24",
            "--ref-spp",
            "512",
            "--pt-spp",
            "4",
            "--ic",
            "0.4:4",
            "--lookups",
            "0",
            "-q",
            "--out",
        ])
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "a damaged cached reference is rendered again: {}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(again.join(half.file_name().unwrap())).unwrap().len() > bytes.len(), "and replaced");
    let runs = r["scenes"][0]["runs"].as_array().unwrap();
    let spr = |setting: &str| {
        runs.iter()
            .find(|x| x["method"] == "ic" && x["setting"] == setting)
            .unwrap_or_else(|| panic!("no IC run {setting}"))["samples_per_record"]
            .as_f64()
            .unwrap()
    };
    let (plain, more) = (spr("accuracy 0.4, 4 spp"), spr("accuracy 0.4, 4 spp, 1024 rays"));
    assert!(more >= 1024.0 && more > plain, "a 1024-ray first round: {more} samples per record against {plain}");
    assert_eq!(
        r["params"]["ic_ladder"][1],
        serde_json::json!([0.4, 4, 1024]),
        "report.json writes the rung with its rays"
    );
    assert_eq!(
        r["params"]["ic_ladder"][2],
        serde_json::json!([0.4, 4, null, 0.5]),
        "report.json writes the rung with its build scale"
    );
    let records = |setting: &str| {
        runs.iter()
            .find(|x| x["method"] == "ic" && x["setting"] == setting)
            .unwrap_or_else(|| panic!("no IC run {setting}"))["records"]
            .as_u64()
            .unwrap()
    };
    let (full, half) = (records("accuracy 0.4, 4 spp"), records("accuracy 0.4, 4 spp, built at 0.5×"));
    assert!(half < full, "a build at half the resolution places fewer records: {half} against {full}");
    assert_eq!(
        r["params"]["ic_ladder"][3],
        serde_json::json!([0.4, 4, null, null, 3.0]),
        "report.json writes the rung with its κ"
    );
    // (at 24 px the first pass places every record, whatever κ; the lookups' narrower supports change the image)
    let psnr = |setting: &str| {
        runs.iter()
            .find(|x| x["method"] == "ic" && x["setting"] == setting)
            .unwrap_or_else(|| panic!("no IC run {setting}"))["psnr_linear"]
            .as_f64()
            .unwrap()
    };
    let (plain, narrow) = (psnr("accuracy 0.4, 4 spp"), psnr("accuracy 0.4, 4 spp, κ 3"));
    assert!((plain - narrow).abs() > 0.05, "κ 3 must reach the build and the lookups: {narrow} dB against {plain} dB");
    assert!(
        std::fs::read_to_string(d.join("report.md")).unwrap().contains("0.4:4:::3"),
        "the settings line names the rung as --ic takes it"
    );
    assert_eq!(r["params"]["ic_ladder"][4], "p2", "report.json writes the progressive rung as --ic takes it");
    for sc in r["scenes"].as_array().unwrap() {
        let images: Vec<&serde_json::Value> = sc["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|x| x["method"] == "ic" && x["progressive"].is_object())
            .collect();
        assert!(images.len() >= 2, "{}: one progressive run, several images: {images:?}", sc["scene"]);
        let n = images.len() as u64;
        for (k, x) in images.iter().enumerate() {
            let k = k as u64 + 1;
            assert_eq!(x["progressive"], serde_json::json!({"run": 1, "image": k, "images": n}), "{x}");
            assert_eq!(x["setting"], format!("progressive 2 s, image {k} of {n}"));
            assert_eq!(x["order"], 6, "one rung of the schedule (PT 4, IC, PT 16, IC, IC, IC, then p2)");
            assert!(x["acceleration"].as_f64().is_some_and(|a| a.is_finite() && a > 0.0), "scored against PT: {x}");
        }
        let (secs, spp): (Vec<f64>, Vec<f64>) =
            images.iter().map(|x| (x["seconds"].as_f64().unwrap(), x["spp_mean"].as_f64().unwrap())).unzip();
        assert!(secs.windows(2).all(|w| w[1] > w[0]) && secs[0] > 0.0, "times rise along the render: {secs:?}");
        assert!(spp.windows(2).all(|w| w[1] > w[0]), "and samples: {spp:?}");
        let runs = sc["runs"].as_array().unwrap();
        let denoised = runs.iter().filter(|x| x["method"] == "ic+oidn" && x["progressive"].is_object()).count();
        let oidn = runs.iter().any(|x| x["method"] == "pt+oidn");
        assert_eq!(denoised, if oidn { images.len() } else { 0 }, "IC + OIDN per image where the build has OIDN");
        assert!(
            sc["runs"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|x| x["progressive"].is_null())
                .all(|x| x.get("progressive").is_none()),
            "every other run keeps report.json's old shape"
        );
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("| ic | progressive 2 s, image 1 of ") && md.contains(", image 2 of "), "report.md names them");
    for bad in [
        "0.2",
        "0.2:16:64:1:1:1",
        "0.2:16:x",
        "0.2:16:64:2",
        "0.2:16::0",
        "0.2:16:::0",
        "0.2:16:::x",
        "0.2:16:::101",
        "p0",
        "pNaN",
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args(["audit", "--ic", bad, "-q", "--out"])
            .arg(&d)
            .output()
            .unwrap();
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--ic"),
            "--ic {bad} must be refused"
        );
    }
}

#[test]
fn audit_resolution_table() {
    // the ladders again at further widths, each into OUT/width-W/, and one table of how the cache grows with pixels
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/cornell-box/cornell-box.gltf");
    let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
        .args([
            "audit",
            scene,
            "--width",
            "24",
            "--resolutions",
            "16,32,24",
            "--ref-spp",
            "256",
            "--pt-spp",
            "4,16",
            "--ic",
            "0.4:4",
            "--lookups",
            "0",
            "-q",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("report.json")).unwrap()).unwrap();
    let widths: Vec<u64> = r["resolutions"].as_array().unwrap().iter().map(|a| a["width"].as_u64().unwrap()).collect();
    assert_eq!(widths, vec![16, 32], "the main width is not run twice");
    for (w, a) in [16, 32].iter().zip(r["resolutions"].as_array().unwrap()) {
        assert!(a["table2"]["ic_records"].as_u64().unwrap() > 0 && a["table1"].is_null());
        let refs = std::fs::read_dir(d.join(format!("width-{w}")))
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("reference-"))
            .count();
        assert!(refs >= 2, "width-{w}/ holds its own reference halves");
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    let table = md.split("## Resolution table").nth(1).expect("report.md has the resolution table");
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| cornell")).collect();
    assert_eq!(rows.len(), 3, "one row per width: {rows:?}");
    let sizes: Vec<&str> = rows.iter().map(|l| l.split('|').nth(2).unwrap().trim()).collect();
    assert_eq!(sizes, vec!["16×16", "24×24", "32×32"], "rows by width");
    // a wider image needs more records (the cache's cost grows with pixels)
    let records: Vec<u64> = rows.iter().map(|l| l.split('|').nth(5).unwrap().trim().parse().unwrap()).collect();
    assert!(records[2] > records[0], "records at 32 px {} vs 16 px {}", records[2], records[0]);
}

#[test]
fn audit_seed_moves_the_runs_and_keeps_the_reference() {
    // --seed reseeds the PT and IC runs (one IC build's frozen noise is one draw); the reference keeps its own seeds
    let tmp = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/cornell-box/cornell-box.gltf");
    let run = |seed: &str| -> serde_json::Value {
        let d = tmp.path().join(seed);
        let o = Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args([
                "audit",
                scene,
                "--width",
                "16",
                "--ref-spp",
                "256",
                "--pt-spp",
                "4,16",
                "--ic",
                "0.4:4",
                "--lookups",
                "0",
                "--seed",
                seed,
                "-q",
                "--out",
            ])
            .arg(&d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            std::fs::read_to_string(d.join("report.md"))
                .unwrap()
                .contains(&format!("seed {seed}; parameters the default config")),
            "the settings line names the seed and the parameters"
        );
        serde_json::from_slice(&std::fs::read(d.join("report.json")).unwrap()).unwrap()
    };
    let (a, b) = (run("0"), run("7"));
    assert_eq!(b["params"]["seed"], 7);
    let (sa, sb) = (&a["scenes"][0], &b["scenes"][0]);
    assert_eq!(sa["reference_noise_psnr"], sb["reference_noise_psnr"], "the same reference");
    let psnr = |s: &serde_json::Value, m: &str| -> Vec<f64> {
        s["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|x| x["method"] == m)
            .map(|x| x["psnr_linear"].as_f64().unwrap())
            .collect()
    };
    for m in ["pt", "ic"] {
        assert_ne!(psnr(sa, m), psnr(sb, m), "{m}: another seed, other samples");
    }
}
