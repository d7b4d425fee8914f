//! Inputs of the command line: compare's images (headers read before allocating) and cache files.
use super::*;

/// A tiny EXR whose header claims `w` × `h` pixels (data and display window patched).
fn exr_claiming(dir: &std::path::Path, w: i32, h: i32) -> std::path::PathBuf {
    let p = dir.join(format!("claims-{w}x{h}.exr"));
    irrcache::reference::image::Image::new(4, 4).write_exr(&p).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = b.windows(name.len()).position(|x| x == name).expect("window attribute") + name.len() + 4;
        b[at + 8..at + 12].copy_from_slice(&(w - 1).to_le_bytes());
        b[at + 12..at + 16].copy_from_slice(&(h - 1).to_le_bytes());
    }
    std::fs::write(&p, b).unwrap();
    p
}

#[test]
fn compare_reads_headers_before_allocating() {
    let t = tempfile::tempdir().unwrap();
    let small = t.path().join("small.exr");
    irrcache::reference::image::Image::new(4, 4).write_exr(&small).unwrap();
    let huge = exr_claiming(t.path(), 100_000, 100_000);
    cli_refuses(&["compare", huge.to_str().unwrap(), small.to_str().unwrap()], &["100000x100000", "16384"]);
    let big = exr_claiming(t.path(), 16384, 16384);
    cli_refuses(
        &["--max-memory", "2G", "compare", big.to_str().unwrap(), big.to_str().unwrap()],
        &["memory limit", "16384x16384"],
    );
    cli_refuses(&["compare", big.to_str().unwrap(), small.to_str().unwrap()], &["sizes differ"]);
    // a FIFO or a directory as an input
    cli_refuses(&["compare", t.path().to_str().unwrap(), small.to_str().unwrap()], &["not a regular file"]);
    // --diff or --flip onto an input (an EXR: refused by its name before it could be overwritten)
    cli_refuses(
        &["compare", small.to_str().unwrap(), small.to_str().unwrap(), "--diff", small.to_str().unwrap()],
        &["--diff", "must end in .png"],
    );
    cli_refuses(
        &["compare", small.to_str().unwrap(), small.to_str().unwrap(), "--flip", small.to_str().unwrap()],
        &["--flip", "must end in .png"],
    );
}

#[test]
fn corrupt_or_foreign_cache_files_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let cache = t.path().join("c.icache");
    let base = [
        "render",
        "--method",
        "ic",
        "--width",
        "16",
        "--spp",
        "1",
        "-q",
        "--set",
        "build.max_passes=1",
        "--set",
        "ic.initial_rays=64",
        "--set",
        "ic.max_round_rays=64",
    ];
    let o = irrcache().args(base).arg("--ic-save").arg(&cache).arg("-o").arg(t.path().join("a.exr")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let good = std::fs::read(&cache).unwrap();
    let load = |bytes: &[u8]| {
        let p = t.path().join("x.icache");
        std::fs::write(&p, bytes).unwrap();
        let out = t.path().join("b.exr");
        let e = cli_refuses(
            &[
                "render",
                "--method",
                "ic",
                "--width",
                "16",
                "--spp",
                "1",
                "-q",
                "--ic-load",
                p.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
            &["x.icache"],
        );
        assert!(!out.exists());
        e
    };
    // a flipped byte in the records, the header, the parameters
    for at in [good.len() - 100, good.len() / 2, 30, 12] {
        let mut b = good.clone();
        b[at] ^= 0x40;
        let e = load(&b);
        assert!(e.contains("checksum") || e.contains("another scene"), "byte {at}: {e}");
    }
    assert!(load(&good[..good.len() - 1]).contains("checksum"));
    assert!(load(b"IRRCACHE\x01\0\0\0").contains("version 1"));
    assert!(load(b"not a cache").contains("bad magic"));
}
