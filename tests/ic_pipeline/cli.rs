//! `render --method ic` from the command line: its stats, --dump, --ic-save and --ic-load.
use super::*;

#[test]
fn cli_ic_stats_dump_save_and_load() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let bin = env!("CARGO_BIN_EXE_irrcache");
    let cache = d.join("c.icache");
    let o = Command::new(bin)
        .args([
            "render",
            "--method",
            "ic",
            "--width",
            "32",
            "--spp",
            "4",
            "-q",
            "--set",
            "build.max_passes=3",
            "--set",
            "ic.initial_rays=256",
            "--set",
            "ic.max_round_rays=1024",
        ])
        .arg("-o")
        .arg(d.join("a.exr"))
        .arg("--stats")
        .arg(d.join("a.json"))
        .arg("--dump")
        .arg(d.join("dump"))
        .arg("--ic-save")
        .arg(&cache)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let st: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("a.json")).unwrap()).unwrap();
    let ic = &st["ic"];
    assert!(ic["records"].as_u64().unwrap() > 0);
    for k in
        ["seconds_build", "seconds_render", "lookups", "misses", "mean_samples_per_record", "mean_samples_per_pixel"]
    {
        assert!(ic[k].is_number(), "stats lack ic.{k}");
    }
    let b = &ic["build"];
    for k in ["seconds_evaluate", "seconds_insert", "seconds_other"] {
        assert!(b[k].as_f64().unwrap() >= 0.0, "stats lack build.{k}");
    }
    let p0 = &b["passes"][0];
    assert!(p0["screen_records"].as_u64().unwrap() > 0 && b["passes"][1]["world_candidates"].is_number());
    for f in [
        "gbuffer_normals.png",
        "geometry_disc_level0.png",
        "geometry_disc_blended.png",
        "dither_pass0.png",
        "records_pass0.png",
        "irradiance_disc_pass1_level0.png",
        "dither_pass1.png",
    ] {
        assert!(d.join("dump").join(f).exists(), "dump lacks {f}");
    }
    // load the cache: same records, no build
    let o = Command::new(bin)
        .args(["render", "--method", "ic", "--width", "32", "--spp", "4", "-q", "--ic-load"])
        .arg(&cache)
        .arg("-o")
        .arg(d.join("b.exr"))
        .arg("--stats")
        .arg(d.join("b.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let st2: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("b.json")).unwrap()).unwrap();
    assert_eq!(st2["ic"]["records"], ic["records"]);
    assert!(st2["ic"]["build"].is_null());
    let a = Image::read_exr(&d.join("a.exr")).unwrap();
    let b2 = Image::read_exr(&d.join("b.exr")).unwrap();
    assert_eq!(a, b2, "a loaded cache renders the same image");
    // another scene: refused, named
    let o = Command::new(bin)
        .args([
            "render",
            common::fixture("analytic/furnace.gltf").to_str().unwrap(),
            "--method",
            "ic",
            "--width",
            "8",
            "--spp",
            "1",
            "-q",
            "--ic-load",
        ])
        .arg(&cache)
        .arg("-o")
        .arg(d.join("c.exr"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("another scene") && err.contains("c.icache"), "{err}");
    assert!(!d.join("c.exr").exists());
    // garbage: refused
    std::fs::write(d.join("junk.icache"), b"not a cache").unwrap();
    let o = Command::new(bin)
        .args(["render", "--method", "ic", "--width", "8", "--spp", "1", "-q", "--ic-load"])
        .arg(d.join("junk.icache"))
        .arg("-o")
        .arg(d.join("c.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an irrcache cache"));
}
