//! The command line end to end: the no-argument render, compare and bench rays.
mod common;
use std::process::Command;

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

#[test]
fn render_compare_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let (a, b) = (d.join("a.exr"), d.join("b.exr"));
    let st = d.join("a.json");
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "32", "--spp", "8", "--seed", "1", "-q", "--stats"])
        .arg(&st)
        .arg("-o")
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(a.exists() && d.join("a.png").exists(), "EXR and PNG beside it");
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    assert_eq!(stats["scene"], "cornell-box");
    assert_eq!(stats["triangles"], 32);
    assert!(stats["pt"]["rays_total"].as_u64().unwrap() > 32 * 32 * 8);
    assert!(stats["pt"]["rays_per_second"].as_f64().unwrap() > 0.0);
    assert!(stats["machine"]["cpu"].is_string());
    let o = irrcache()
        .args([
            "render",
            "--method",
            "pt",
            common::fixture("cornell-box/cornell-box.gltf").to_str().unwrap(),
            "--width",
            "32",
            "--spp",
            "8",
            "--seed",
            "2",
            "-q",
            "--set",
            "pt.caster=obvhs",
            "-o",
        ])
        .arg(&b)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (diff, flip) = (d.join("diff.png"), d.join("flip.png"));
    let o = irrcache()
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .arg("--json")
        .arg("--diff")
        .arg(&diff)
        .arg("--flip")
        .arg(&flip)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let psnr = c["psnr_linear"].as_f64().unwrap();
    // two 8-spp renders of the same scene with different seeds: similar, not identical
    assert!(psnr > 20.0 && psnr < 60.0, "psnr {psnr}");
    assert!(c["psnr_srgb8"].as_f64().unwrap() > 15.0);
    assert!(c["flip"].as_f64().unwrap() > 0.0 && c["flip"].as_f64().unwrap() < 0.5);
    assert!(diff.exists());
    // the ꟻLIP map: the image's size, and brighter than the map of an image against itself (magma's black)
    let bright = |p: &std::path::Path| {
        let m = image::open(p).unwrap().to_rgb8();
        assert_eq!(m.dimensions(), (32, 32), "{}", p.display());
        m.pixels().map(|q| q.0.iter().map(|&v| v as u64).sum::<u64>()).sum::<u64>()
    };
    let same = d.join("flip-same.png");
    let o = irrcache().arg("compare").arg(&a).arg(&a).arg("--json").arg("--flip").arg(&same).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        bright(&flip) > 2 * bright(&same),
        "a map of two different renders must show error: {} vs {}",
        bright(&flip),
        bright(&same)
    );
    // an image against itself
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(c["rmse"].as_f64().unwrap(), 0.0);
    assert!(
        c["psnr_linear"].is_null() || c["psnr_linear"].as_f64().is_none_or(|p| p.is_infinite()),
        "identical images: infinite PSNR, got {}",
        c["psnr_linear"]
    );
}

#[test]
fn bench_rays_reports_rates() {
    let o = irrcache().args(["bench", "rays", "--width", "32", "--pt-spp", "1", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rates = v["rates"].as_array().unwrap();
    assert!(!rates.is_empty());
    for r in rates {
        assert!(r["primary_mrays_per_s"].as_f64().unwrap() > 0.0);
        assert!(r["diffuse_mrays_per_s"].as_f64().unwrap() > 0.0);
    }
    // the share outside ray queries is 1 − (the rays replayed alone) / (the whole render): both timed, positive, and
    // the share their ratio (at 32 px timer noise may take it a little below 0, never to 1)
    let pt = &v["pt_share"][0];
    let (secs, rays, share) = (
        pt["pt_seconds"].as_f64().unwrap(),
        pt["ray_seconds"].as_f64().unwrap(),
        pt["share_outside_rays"].as_f64().unwrap(),
    );
    assert!(secs > 0.0 && rays > 0.0 && (share - (1.0 - rays / secs)).abs() < 1e-9 && share < 1.0, "{pt}");
    // the record evaluation's figure: every hemisphere ray is at least one query of the replay
    let e = &v["eval_share"][0];
    let (records, per, queries) =
        (e["records"].as_u64().unwrap(), e["rays_per_record"].as_u64().unwrap(), e["rays"].as_u64().unwrap());
    assert!(records > 0 && per >= 64 && queries >= records * per, "{e}");
    assert!(e["hemisphere_rays_per_second"].as_f64().unwrap() > 0.0);
    let (secs, rays, share) = (
        e["eval_seconds"].as_f64().unwrap(),
        e["ray_seconds"].as_f64().unwrap(),
        e["share_outside_rays"].as_f64().unwrap(),
    );
    assert!(secs > 0.0 && rays > 0.0 && (share - (1.0 - rays / secs)).abs() < 1e-9 && share < 1.0, "{e}");
}

#[test]
fn denoise_runs_oidn_on_the_final_image_of_pt_and_ic() {
    // PT + OIDN and IC + OIDN from `render`: against the converged Mitsuba reference, the denoised 4-spp PT image
    // is better than the noisy one, and the stats time the denoiser
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let scene = common::fixture("cornell-box/cornell-box.gltf");
    let reference = common::fixture("cornell-box/reference/mitsuba-64-mean.exr");
    let psnr = |img: &std::path::Path| -> f64 {
        let o = irrcache().arg("compare").arg(img).arg(&reference).arg("--json").output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["psnr_linear"].as_f64().unwrap()
    };
    let run = |name: &str, extra: &[&str]| -> (std::path::PathBuf, serde_json::Value) {
        let (exr, st) = (d.join(format!("{name}.exr")), d.join(format!("{name}.json")));
        let o = irrcache()
            .args(["render", "--method", "pt"])
            .arg(&scene)
            .args(["--width", "64", "--spp", "4", "-q"])
            .args(extra)
            .arg("--stats")
            .arg(&st)
            .arg("-o")
            .arg(&exr)
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        (exr, serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap())
    };
    let (noisy, s0) = run("pt", &[]);
    let (denoised, s1) = run("pt-oidn", &["--denoise"]);
    let (ic, s2) = run("ic-oidn", &["--denoise", "--method", "ic", "--set", "build.max_passes=1"]);
    assert_eq!(s0["seconds_denoise"].as_f64().unwrap(), 0.0);
    assert!(s1["seconds_denoise"].as_f64().unwrap() > 0.0 && s2["seconds_denoise"].as_f64().unwrap() > 0.0);
    let (p0, p1, p2) = (psnr(&noisy), psnr(&denoised), psnr(&ic));
    eprintln!("4 spp vs Mitsuba: PT {p0:.2} dB, PT + OIDN {p1:.2} dB, IC + OIDN {p2:.2} dB");
    assert!(p1 > p0 + 3.0, "OIDN must improve the 4-spp PT image: {p0:.2} -> {p1:.2} dB");
    assert!(p2 > 25.0, "IC + OIDN: {p2:.2} dB");
}

#[test]
fn the_first_pass_dithering_flags_reach_the_build() {
    // build.geometry_dither.density / build.geometry_dither.thresholds set BuildParams::geometry_dither: without F2 and with F1 on the
    // 16-pixel grid only, the first pass places fewer records than the default, and the stats echo the settings
    let tmp = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let st = tmp.path().join("s.json");
        let o = irrcache()
            .args([
                "render",
                "--method",
                "ic",
                "--width",
                "48",
                "--spp",
                "1",
                "--set",
                "ic.initial_rays=64",
                "--set",
                "ic.max_round_rays=64",
                "-q",
                "--stats",
            ])
            .arg(&st)
            .arg("-o")
            .arg(tmp.path().join("x.exr"))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
        v["ic"]["build"]["first_pass_records"].as_u64().unwrap()
    };
    let default = run(&[]);
    let sparse =
        run(&["--set", "build.geometry_dither.density=0", "--set", "build.geometry_dither.thresholds=2,2,2,2,0"]);
    assert!(sparse > 0 && sparse < default, "first pass: {sparse} records sparse, {default} by default");
    // the 48 × 48 grid of 16-pixel blocks has 9 centres; the Cornell box's visible ones all get a record
    assert!(sparse <= 9, "{sparse}");
}
