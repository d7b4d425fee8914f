//! Tiles for a batch scheduler: `render --crop` renders a window of the frame, `irrcache merge`
//! assembles the tiles, and 4 merged tiles equal the full render bit for bit, for PT and for IC with a loaded cache.
use irrcache::reference::image::Image;
use std::path::{Path, PathBuf};
use std::process::Command;

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

fn ok(c: &mut Command) -> String {
    let o = c.output().unwrap();
    assert!(o.status.success(), "{:?}: {}", c, String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fails(c: &mut Command, msg: &str) {
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{:?} must fail: {err}", c);
    assert!(err.contains(msg), "{:?}: expected {msg:?} in: {err}", c);
}

const W: u32 = 40;
const H: u32 = 40;
/// 4 tiles, off the 16-pixel grid of the renderer's work split, of unequal sizes
const TILES: [[u32; 4]; 4] = [[0, 0, 23, 17], [23, 0, 40, 17], [0, 17, 23, 40], [23, 17, 40, 40]];

fn render_tiles(dir: &Path, tag: &str, extra: &[&str]) -> (PathBuf, Vec<PathBuf>) {
    let base = ["render", "--method", "pt", "--width", "40", "--height", "40", "--spp", "6", "--seed", "3", "-q"];
    let full = dir.join(format!("{tag}-full.exr"));
    ok(irrcache().args(base).args(extra).arg("-o").arg(&full));
    let mut tiles = Vec::new();
    for (k, t) in TILES.iter().enumerate() {
        let p = dir.join(format!("{tag}-tile{k}.exr"));
        let crop = format!("{},{},{},{}", t[0], t[1], t[2], t[3]);
        // the tiles run at other thread counts than the full frame: the pixels must not care
        ok(irrcache()
            .args(base)
            .args(extra)
            .args(["--crop", &crop, "--threads", if k % 2 == 0 { "1" } else { "2" }])
            .arg("-o")
            .arg(&p));
        let (img, info) = Image::read_exr_tile(&p).unwrap();
        let info = info.expect("a tile carries its place in the frame");
        assert_eq!(
            (img.width, img.height, info.x0, info.y0, info.frame_width, info.frame_height),
            (t[2] - t[0], t[3] - t[1], t[0], t[1], W, H)
        );
        tiles.push(p);
    }
    (full, tiles)
}

fn assert_merge_is_the_full_render(dir: &Path, tag: &str, full: &Path, tiles: &[PathBuf]) {
    let merged = dir.join(format!("{tag}-merged.exr"));
    ok(irrcache().arg("merge").args(tiles).arg("-o").arg(&merged));
    assert!(merged.with_extension("png").exists());
    let (a, b) = (Image::read_exr(&merged).unwrap(), Image::read_exr(full).unwrap());
    assert_eq!((a.width, a.height), (W, H));
    let differ = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| x.to_array().map(f32::to_bits) != y.to_array().map(f32::to_bits))
        .count();
    assert_eq!(differ, 0, "{tag}: {differ} pixels of the merged tiles differ from the full render");
    assert!(a.mean().x > 0.0);
}

#[test]
fn four_merged_tiles_equal_the_full_pt_render() {
    let d = tempfile::tempdir().unwrap();
    let (full, tiles) = render_tiles(d.path(), "pt", &[]);
    assert_merge_is_the_full_render(d.path(), "pt", &full, &tiles);

    // merge refuses a hole, an overlap, foreign settings and non-tiles
    fails(irrcache().arg("merge").args(&tiles[..3]).arg("-o").arg(d.path().join("x.exr")), "uncovered");
    fails(irrcache().arg("merge").args(&tiles).arg(&tiles[0]).arg("-o").arg(d.path().join("x.exr")), "overlap");
    let other = d.path().join("other.exr");
    ok(irrcache()
        .args([
            "render",
            "--method",
            "pt",
            "--width",
            "40",
            "--height",
            "40",
            "--spp",
            "7",
            "--seed",
            "3",
            "-q",
            "--crop",
            "0,0,23,17",
            "-o",
        ])
        .arg(&other));
    fails(
        irrcache().arg("merge").arg(&other).args(&tiles[1..]).arg("-o").arg(d.path().join("x.exr")),
        "other settings",
    );
    fails(irrcache().arg("merge").args(&tiles[1..]).arg(&full).arg("-o").arg(d.path().join("x.exr")), "not a tile");
    assert!(!d.path().join("x.exr").exists(), "no output from a failed merge");
    // crops that cannot be the frame's pixels are refused before rendering
    let r = ["render", "--method", "pt", "--width", "40", "--height", "40", "-q", "-o"];
    fails(irrcache().args(r).arg(d.path().join("y.exr")).args(["--crop", "0,0,41,10"]), "--crop");
    fails(irrcache().args(r).arg(d.path().join("y.exr")).args(["--crop", "5,5,5,10"]), "empty");
    fails(irrcache().args(r).arg(d.path().join("y.exr")).args(["--crop", "0,0,10"]), "four pixel coordinates");
    fails(
        irrcache().args(r).arg(d.path().join("y.exr")).args(["--crop", "0,0,10,10", "--time", "1"]),
        "--spp or --accuracy",
    );
    fails(irrcache().args(r).arg(d.path().join("y.exr")).args(["--crop", "0,0,10,10", "--method", "ic"]), "--ic-load");
}

#[test]
fn four_merged_tiles_equal_the_full_ic_render_with_a_loaded_cache() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("frame.irc");
    // the cache is built once, for the full frame, before the tiles
    ok(irrcache()
        .args(["render", "--width", "40", "--height", "40", "--spp", "1", "--method", "ic", "-q", "--ic-save"])
        .arg(&cache)
        .arg("-o")
        .arg(d.path().join("build.exr")));
    let load = ["--method", "ic", "--ic-load", cache.to_str().unwrap()];
    let (full, tiles) = render_tiles(d.path(), "ic", &load);
    assert_merge_is_the_full_render(d.path(), "ic", &full, &tiles);
    // a tile from another cache does not merge
    let cache2 = d.path().join("other.irc");
    ok(irrcache()
        .args([
            "render",
            "--width",
            "40",
            "--height",
            "40",
            "--spp",
            "1",
            "--method",
            "ic",
            "--seed",
            "9",
            "-q",
            "--ic-save",
        ])
        .arg(&cache2)
        .arg("-o")
        .arg(d.path().join("build2.exr")));
    let t0 = d.path().join("ic-tile0-other.exr");
    ok(irrcache()
        .args([
            "render",
            "--width",
            "40",
            "--height",
            "40",
            "--spp",
            "6",
            "--seed",
            "3",
            "-q",
            "--method",
            "ic",
            "--crop",
            "0,0,23,17",
            "--ic-load",
        ])
        .arg(&cache2)
        .arg("-o")
        .arg(&t0));
    fails(irrcache().arg("merge").arg(&t0).args(&tiles[1..]).arg("-o").arg(d.path().join("x.exr")), "other settings");
}
