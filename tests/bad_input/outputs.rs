//! Outputs: never a non-regular file replaced, every path checked before rendering, a closed standard output.
use super::*;

#[test]
fn outputs_that_are_not_regular_files_are_never_replaced() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let render = |out: &std::path::Path, extra: &[&str]| {
        let mut c = irrcache();
        c.args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-q"]).args(extra).arg("-o").arg(out);
        c.output().unwrap()
    };
    // a directory
    let sub = d.join("dir.exr");
    std::fs::create_dir(&sub).unwrap();
    let o = render(&sub, &["--png", d.join("a.png").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("directory"));
    assert!(sub.is_dir() && !d.join("a.png").exists());
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        // a FIFO
        let fifo = d.join("fifo.exr");
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let o = render(&fifo, &["--png", d.join("b.png").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("FIFO"));
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        // a symlink to a device: refused, the link and the device left alone
        let null = d.join("null.exr");
        std::os::unix::fs::symlink("/dev/null", &null).unwrap();
        let o = render(&null, &["--png", d.join("c.png").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("device"));
        assert!(std::fs::symlink_metadata(&null).unwrap().file_type().is_symlink());
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        // a symlink to a regular file: followed (the link stays, the file it names is written)
        let real = d.join("real.exr");
        std::fs::write(&real, "old").unwrap();
        let link = d.join("link.exr");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let o = render(&link, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert!(std::fs::metadata(&real).unwrap().len() > 100, "the target holds the EXR");
    }
    // -o x.png (an EXR under a PNG's name, where the default PNG would land too), -o x.jpg, -o without extension
    for name in ["x.png", "x.jpg", "x"] {
        let o = render(&d.join(name), &[]);
        assert_eq!(o.status.code(), Some(1));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("must end in .exr") && e.trim().lines().count() == 1, "{e}");
        assert!(!d.join(name).exists());
    }
    // --png x.webp; and two outputs that are one file
    let o = render(&d.join("y.exr"), &["--png", d.join("y.webp").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("must end in .png"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = render(&d.join("z.exr"), &["--stats", d.join("z.exr").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("same file"), "{e}");
    assert!(!d.join("y.exr").exists() && !d.join("z.exr").exists());
    // no temporary files left behind
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn output_paths_are_checked_before_rendering() {
    let t = tempfile::tempdir().unwrap();
    let exr = t.path().join("a.exr");
    let missing = t.path().join("missing");
    for extra in [
        vec!["--png".to_string(), missing.join("a.png").display().to_string()],
        vec!["--stats".to_string(), missing.join("a.json").display().to_string()],
        vec!["--method".into(), "ic".into(), "--ic-save".into(), missing.join("c.icache").display().to_string()],
    ] {
        let t0 = std::time::Instant::now();
        let o = irrcache()
            .args(["render", "--method", "pt", "--width", "64", "--spp", "64", "-q", "-o"])
            .arg(&exr)
            .args(&extra)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {e}");
        assert!(e.contains("missing") && e.contains("does not exist"), "{extra:?}: {e}");
        assert!(!exr.exists(), "{extra:?}: the EXR was written before the failure");
        assert!(t0.elapsed().as_secs_f64() < 5.0, "{extra:?}: not before rendering");
    }
    // an output that is the scene
    let scene = t.path().join("s.gltf");
    std::fs::copy(common::fixture("cornell-box/cornell-box.glb"), &scene).unwrap();
    cli_refuses(
        &[
            "render",
            "--method",
            "pt",
            scene.to_str().unwrap(),
            "-q",
            "-o",
            exr.to_str().unwrap(),
            "--stats",
            scene.to_str().unwrap(),
        ],
        &["overwrite the scene"],
    );
}

#[test]
fn a_closed_standard_output_ends_quietly() {
    let t = tempfile::tempdir().unwrap();
    let a = t.path().join("a.exr");
    irrcache::reference::image::Image::new(64, 64).write_exr(&a).unwrap();
    for json in [false, true] {
        let mut c = irrcache();
        c.arg("compare").arg(&a).arg(&a).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
        if json {
            c.arg("--json");
        }
        let mut child = c.spawn().unwrap();
        drop(child.stdout.take()); // `| true`: the reader is gone before anything is written
        let o = child.wait_with_output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!e.contains("panicked") && e.trim().is_empty(), "{e}");
        assert_eq!(o.status.code(), Some(0), "{e}");
    }
}
