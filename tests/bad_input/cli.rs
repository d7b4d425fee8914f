//! The command line refuses bad scenes, flags and sizes in one line, before it allocates or writes.
use super::*;

#[test]
fn cli_errors_are_one_clear_line_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for (scene, needle) in [
        ("bad/no-such-scene.gltf", "not found"),
        ("bad/broken.gltf", "broken.gltf"),
        ("bad/bad-texture.gltf", "not-a-png.png"),
        ("bad/only-degenerate.gltf", "no triangles"),
    ] {
        let out_exr = dir.join("out.exr");
        let o = irrcache()
            .args([
                "render",
                "--method",
                "pt",
                common::fixture(scene).to_str().unwrap(),
                "--width",
                "8",
                "--spp",
                "1",
                "-q",
                "-o",
            ])
            .arg(&out_exr)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{scene}: {stderr}");
        assert!(stderr.contains(needle), "{scene}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{scene}: not one line: {stderr}");
        assert!(!stderr.contains("panicked"), "{scene}: {stderr}");
        assert!(!out_exr.exists(), "{scene}: an output was written");
    }
    // an output directory that does not exist: named, nothing written
    let o = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-q", "-o", "/nonexistent-dir/x.exr"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent-dir"));
    // adaptive sampling is CPU-only: a clear error on the GPU, not a silent CPU run
    let o = irrcache()
        .args(["render", "--method", "pt", "--accuracy", "0.05", "--backend", "gpu", "--width", "8", "-q", "-o"])
        .arg(dir.join("g.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("GPU") && e.trim().lines().count() == 1, "{e}");
    assert!(!dir.join("g.exr").exists());
    // an adapter that does not exist is named
    let o = irrcache()
        .args([
            "render",
            "--method",
            "pt",
            "--backend",
            "gpu",
            "--adapter",
            "no-such-gpu-9000",
            "--width",
            "8",
            "--spp",
            "1",
            "-q",
            "-o",
        ])
        .arg(dir.join("g.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no-such-gpu-9000") || e.contains("no GPU adapter"), "{e}");
    assert!(!dir.join("g.exr").exists());
}

#[test]
fn numeric_flags_are_range_checked() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("x.exr");
    let o = out.to_str().unwrap();
    for (flag, v) in [
        ("--set", "ic.initial_rays=4294967295"),
        ("--set", "ic.clamp_k=4294967295"),
        ("--set", "ic.max_round_rays=0"),
        ("--width", "0"),
        ("--width", "100000"),
        ("--height", "0"),
        ("--spp", "0"),
        ("--set", "pt.max_depth=0"),
        ("--exposure", "inf"),
        ("--set", "ic.kappa=nan"),
        ("--set", "build.world.paths_per_pixel=0"),
        ("--set", "build.resolution_scale=0"),
        ("--set", "build.resolution_scale=1.5"),
        ("--set", "build.resolution_scale=nan"),
        ("--set", "build.geometry_dither.density=1.5"),
        ("--set", "build.geometry_dither.density=nan"),
        ("--set", "build.geometry_dither.thresholds=2,-1,0"),
        ("--set", "build.geometry_dither.thresholds=0.5,inf"),
        ("--set", "ic.reuse_group=65"),
        ("--set", "ic.reuse_min_error=1.5"),
        ("--set", "ic.reuse_min_error=nan"),
        ("--set", "ic.brightness=2.5"),
        ("--set", "ic.brightness=nan"),
        ("--set", "anytime.refine_share=0.95"),
        // a gather as deep as the path tracer's bounces would add light the reference leaves out
        ("--set", "ic.gather=2"),
    ] {
        // (a parameter's error names its key)
        let needle = if flag == "--set" { v.split('=').next().unwrap() } else { flag };
        cli_refuses(&["render", "--method", "ic", flag, v, "-q", "-o", o], &[needle]);
    }
    cli_refuses(
        &["audit", "--set", "ic.brightness=inf", "--out", t.path().join("audit").to_str().unwrap()],
        &["ic.brightness=inf"],
    );
    cli_refuses(&["audit", "--ic", "t1:::2", "--out", t.path().join("audit").to_str().unwrap()], &["--ic gather"]);
    cli_refuses(&["--threads", "0", "render", "--method", "pt", "-q", "-o", o], &["--threads"]);
    cli_refuses(&["bench", "rays", "--width", "0"], &["--width 0"]);
    cli_refuses(&["bench", "rays", "--width", "100000", "--height", "100000"], &["--width 100000"]);
    cli_refuses(&["bench", "lookups", "--width", "100000", "--height", "100000"], &["--width 100000"]);
    cli_refuses(&["bench", "lookups", "--rays", "4294967295"], &["--rays"]);
    cli_refuses(&["--max-memory", "lots", "render", "--method", "pt", "-q", "-o", o], &["--max-memory"]);
    assert!(!out.exists());
}

#[test]
fn a_camera_aspect_that_derives_a_huge_height_is_refused_before_allocating() {
    let t = tempfile::tempdir().unwrap();
    let scene = t.path().join("tall.gltf");
    std::fs::write(&scene, with(|d| d["cameras"][0]["perspective"]["aspectRatio"] = json!(1e-4)).to_string()).unwrap();
    let out = t.path().join("x.exr");
    cli_refuses(
        &["render", "--method", "pt", scene.to_str().unwrap(), "--width", "512", "-q", "-o", out.to_str().unwrap()],
        &["5120000", "aspect ratio", "--height"],
    );
    // the same scene with an explicit height renders
    let o = irrcache()
        .args([
            "render",
            "--method",
            "pt",
            scene.to_str().unwrap(),
            "--width",
            "8",
            "--height",
            "8",
            "--spp",
            "1",
            "-q",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a render over the memory limit is refused before it starts
    cli_refuses(
        &["--max-memory", "16M", "render", "--method", "pt", "--width", "4096", "-q", "-o", out.to_str().unwrap()],
        &["memory limit", "4096x4096"],
    );
    // so is a scene whose buffers and triangles would not fit
    cli_refuses(
        &[
            "--max-memory",
            "1M",
            "render",
            "--method",
            "pt",
            common::fixture("teapot/cornell-box-teapot.gltf").to_str().unwrap(),
            "--width",
            "8",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ],
        &["too large", "memory limit"],
    );
}
