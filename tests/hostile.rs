//! Hostile input, second probe: an output never replaces an input and a planted file never redirects one; an
//! interrupted write leaves the old output and no temporary; decoders are bounded before they allocate; flags,
//! environment values and scene content that used to panic end in one line; text from inputs reaches the
//! terminal with its control characters escaped. (The report page's script injection: tests/report_html.rs.)
mod common;
use common::hand::{self, json, with};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 1, one line on standard error, no panic, every needle in it.
fn refused(o: &Output, needles: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "not one line: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{e} lacks {n:?}");
    }
    e
}

/// A scene folder holding the hand-built quad as `name.gltf` with its buffer in `name.bin` and a 2×2 base-colour
/// texture `texture` (a PNG).
fn textured_scene(dir: &Path, name: &str, texture: &str) -> PathBuf {
    std::fs::write(dir.join(format!("{name}.bin")), hand::buffer()).unwrap();
    image::save_buffer(
        dir.join(texture),
        &[200u8, 10, 10, 10, 200, 10, 10, 10, 200, 200, 200, 200],
        2,
        2,
        image::ColorType::Rgb8,
    )
    .unwrap();
    let d = with(|d| {
        d["buffers"][0]["uri"] = json!(format!("{name}.bin"));
        d["images"] = json!([{ "uri": texture }]);
        d["textures"] = json!([{ "source": 0 }]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorTexture": { "index": 0 } });
    });
    let p = dir.join(format!("{name}.gltf"));
    std::fs::write(&p, d.to_string()).unwrap();
    p
}

fn render_in(dir: &Path, args: &[&str]) -> Output {
    irrcache()
        .current_dir(dir)
        .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-q"])
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn an_output_never_replaces_an_input() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path();
    textured_scene(dir, "model", "model.png");
    let texture = std::fs::read(dir.join("model.png")).unwrap();
    let buffer = std::fs::read(dir.join("model.bin")).unwrap();
    // the default PNG name is the scene's own texture: refused at the texture's read, before any rendering
    refused(&render_in(dir, &["model.gltf"]), &["model.png", "input"]);
    assert!(!dir.join("model.exr").exists(), "nothing rendered");
    // --stats over the scene's buffer, directly and through a hard link and a symlink
    std::fs::hard_link(dir.join("model.bin"), dir.join("hard.json")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(dir.join("model.bin"), dir.join("soft.json")).unwrap();
    for stats in ["model.bin", "hard.json", "soft.json"] {
        refused(&render_in(dir, &["model.gltf", "-o", "x.exr", "--png", "x.png", "--stats", stats]), &[stats]);
    }
    assert!(!dir.join("x.exr").exists() && !dir.join("x.png").exists());
    // --dump into the scene folder, whose texture has a dump image's name: the build's write is refused
    textured_scene(dir, "dumped", "gbuffer_normals.png");
    let normals = std::fs::read(dir.join("gbuffer_normals.png")).unwrap();
    let o = render_in(dir, &["dumped.gltf", "--method", "ic", "--dump", ".", "-o", "d.exr", "--png", "d.png"]);
    refused(&o, &["gbuffer_normals.png", "input"]);
    assert_eq!(std::fs::read(dir.join("gbuffer_normals.png")).unwrap(), normals, "the texture is intact");
    assert_eq!(std::fs::read(dir.join("model.png")).unwrap(), texture);
    assert_eq!(std::fs::read(dir.join("model.bin")).unwrap(), buffer);
    // the same scene with outputs of their own renders
    let o = render_in(dir, &["model.gltf", "-o", "out.exr"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("out.exr").is_file() && dir.join("out.png").is_file());
}

#[test]
fn planted_files_never_redirect_an_output() {
    use irrcache::reference::files::atomic_write;
    let t = tempfile::tempdir().unwrap();
    let dir = t.path();
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    #[cfg(unix)]
    for name in [".out.svg.tmp", ".psnr-vs-time.svg.tmp", ".irrcache-probe", ".irrcache-write-test-1"] {
        std::os::unix::fs::symlink(&victim, dir.join(name)).unwrap();
    }
    // temporaries are unpredictable (a fresh name each time) and never the planted ones
    let mut names = Vec::new();
    for k in 0..3 {
        atomic_write(&dir.join("out.svg"), |tmp| {
            names.push(tmp.file_name().unwrap().to_string_lossy().into_owned());
            std::fs::write(tmp, format!("chart {k}")).map_err(|e| e.to_string())
        })
        .unwrap();
    }
    assert!(
        names[0] != names[1] && names[1] != names[2] && names.iter().all(|n| n.len() >= ".out.svg.tmp-".len() + 16),
        "{names:?}"
    );
    assert_eq!(std::fs::read_to_string(dir.join("out.svg")).unwrap(), "chart 2");
    irrcache::cli::check_dump_dir(dir).unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious", "a planted link was followed");
    // a failed write leaves no temporary behind
    assert!(atomic_write(&dir.join("out.svg"), |_| Err("no".into())).is_err());
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
}

/// `irrcache render` under strace, SIGTERM delivered at the first `syscalls` call: the old output stays whole and
/// no temporary is left, and the process ends by that signal.
#[cfg(unix)]
fn interrupted_at(syscalls: &str) {
    use std::os::unix::process::ExitStatusExt;
    let t = tempfile::tempdir().unwrap();
    let dir = t.path();
    std::fs::write(dir.join("out.exr"), "OLD").unwrap();
    std::fs::write(dir.join("out.png"), "OLD").unwrap();
    let scene = common::fixture("cornell-box/cornell-box.gltf");
    let o = Command::new("strace")
        .args([
            "-f",
            "-o",
            "/dev/null",
            "-e",
            &format!("inject={syscalls}:signal=SIGTERM:error=EINTR:when=1"),
            env!("CARGO_BIN_EXE_irrcache"),
            "render",
            "--method",
            "pt",
        ])
        .arg(&scene)
        .args(["--width", "16", "--spp", "1", "-q", "-o"])
        .arg(dir.join("out.exr"))
        .output()
        .expect("strace runs (scripts/setup.sh installs it)");
    assert!(
        o.status.code() == Some(143) || o.status.signal() == Some(15),
        "{syscalls}: ended {:?}: {}",
        o.status,
        stderr(&o)
    );
    assert_eq!(std::fs::read(dir.join("out.exr")).unwrap(), b"OLD", "{syscalls}: the old output changed");
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), b"OLD");
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "out.exr" && n != "out.png")
        .collect();
    assert!(left.is_empty(), "{syscalls}: left behind {left:?}");
}

#[cfg(unix)]
#[test]
fn a_signal_during_a_write_leaves_the_old_output_and_no_temporary() {
    // while the temporary is being synced (written whole, not yet renamed) and at the rename itself
    interrupted_at("fsync");
    interrupted_at("rename,renameat,renameat2");
}

/// A PNG whose header claims `w`×`h` pixels of `color` (0 grey, 2 RGB) over a tiny, empty image stream.
fn png_claiming(w: u32, h: u32, color: u8) -> Vec<u8> {
    fn crc(data: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let chunk = |out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]| {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc(&body).to_be_bytes());
    };
    let mut p = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, color, 0, 0, 0]);
    chunk(&mut p, b"IHDR", &ihdr);
    chunk(&mut p, b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(&mut p, b"IEND", &[]);
    p
}

#[test]
fn decoders_are_bounded_before_they_allocate() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path();
    let scene = textured_scene(dir, "bomb", "tex.png");
    // the scene rendered under a memory limit
    let render = |mem: &str| {
        irrcache()
            .args(["--max-memory", mem, "render", "--method", "pt"])
            .arg(&scene)
            .args(["--width", "8", "--spp", "1", "-q", "-o"])
            .arg(dir.join("a.exr"))
            .output()
            .unwrap()
    };
    // a texture declaring 23,170² grey pixels, and one of 12,000² RGB under --max-memory 256M
    std::fs::write(dir.join("tex.png"), png_claiming(23_170, 23_170, 0)).unwrap();
    refused(&render("256M"), &["tex.png", "23170x23170", "16384"]);
    std::fs::write(dir.join("tex.png"), png_claiming(12_000, 12_000, 2)).unwrap();
    refused(&render("256M"), &["tex.png", "12000x12000", "memory limit"]);
    // a buffer file far larger than its byteLength (sparse): only the declared bytes are read
    image::save_buffer(dir.join("tex.png"), &[9u8; 12], 2, 2, image::ColorType::Rgb8).unwrap();
    std::fs::OpenOptions::new().write(true).open(dir.join("bomb.bin")).unwrap().set_len(2 << 30).unwrap();
    let o = render("64M");
    assert!(o.status.success(), "{}", stderr(&o));
    // a tile whose frame claims 100,000² pixels
    let img = irrcache::reference::image::Image::new(1, 1);
    let tile = irrcache::reference::image::TileInfo {
        x0: 0,
        y0: 0,
        frame_width: 100_000,
        frame_height: 100_000,
        settings: "{}".into(),
    };
    img.write_exr_tile(&dir.join("tile.exr"), &tile).unwrap();
    refused(
        &irrcache().args(["merge", "-q", "-o"]).arg(dir.join("m.exr")).arg(dir.join("tile.exr")).output().unwrap(),
        &["100000x100000"],
    );
}

#[test]
fn caches_that_would_cover_everything_or_exhaust_memory_are_refused() {
    use irrcache::reference::ic::{file as ic_file, IcParams, IcRecord, IrradianceCache};
    let t = tempfile::tempdir().unwrap();
    let scene_path = common::fixture("cornell-box/cornell-box.gltf");
    let scene = common::load("cornell-box/cornell-box.gltf");
    let record = |radius: f32, r_max: f32| {
        let mut r = IcRecord::new(glam::Vec3::new(0.0, 1.0, 0.0), glam::Vec3::Y, radius * 0.5, r_max);
        r.e = [0.5; 3];
        r.radius = radius;
        r.r_unclamped = radius;
        r.samples = 64;
        r
    };
    let write = |name: &str, records: Vec<IcRecord>| {
        let c = IrradianceCache { records, params: IcParams::default(), ..Default::default() };
        let p = t.path().join(name);
        ic_file::save(&p, &c, scene.hash).unwrap();
        p
    };
    let run = |cache: &Path, mem: &str| {
        irrcache()
            .args(["--max-memory", mem, "render"])
            .arg(&scene_path)
            .args(["--method", "ic", "--width", "8", "--spp", "1", "-q", "--ic-load"])
            .arg(cache)
            .arg("-o")
            .arg(t.path().join("x.exr"))
            .output()
            .unwrap()
    };
    refused(&run(&write("inf.irc", vec![record(1e30, f32::INFINITY)]), "1G"), &["r_max"]);
    refused(&run(&write("huge.irc", vec![record(1e30, 1e30)]), "1G"), &["larger than the scene"]);
    refused(&run(&write("many.irc", vec![record(0.01, 0.02); 300_000]), "64M"), &["300000 records", "memory limit"]);
    assert!(run(&write("fine.irc", vec![record(0.3, 0.6); 4]), "1G").status.success());
}

#[test]
fn flags_environment_and_content_that_used_to_panic_end_in_one_line() {
    let t = tempfile::tempdir().unwrap();
    let o = |name: &str| t.path().join(name);
    // a progress interval no Duration can hold: the default interval instead
    let r = irrcache()
        .env("IRRCACHE_PROGRESS_INTERVAL", "1e20")
        .args(["render", "--method", "pt", "--width", "8", "--spp", "1", "-o"])
        .arg(o("p.exr"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", stderr(&r));
    // more threads than the address space holds: an error naming --threads
    let sh = format!(
        "ulimit -v 4000000; exec {} --threads 4096 render --width 8 --spp 1 -q -o {}",
        env!("CARGO_BIN_EXE_irrcache"),
        o("t.exr").display()
    );
    refused(&Command::new("bash").args(["-c", &sh]).output().unwrap(), &["--threads"]);
    // argument errors: one line, exit 1
    refused(&irrcache().args(["render", "--method", "pt", "--widht", "8"]).output().unwrap(), &["--widht"]);
    // budget.min_spp bounds --accuracy only: a long --time with budget.max_spp=1 renders
    let r = irrcache()
        .args(["render", "--method", "pt", "--width", "8", "--time", "1e7", "--set", "budget.max_spp=1", "-q", "-o"])
        .arg(o("m.exr"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", stderr(&r));
    // a percent escape whose second digit starts a UTF-8 character
    let d = with(|d| d["buffers"][0]["uri"] = json!("x%aé.bin"));
    std::fs::write(o("pct.gltf"), d.to_string()).unwrap();
    refused(
        &irrcache()
            .args(["render", "--method", "pt"])
            .arg(o("pct.gltf"))
            .args(["--width", "8", "--spp", "1", "-q", "-o"])
            .arg(o("q.exr"))
            .output()
            .unwrap(),
        &["x%a"],
    );
}

#[test]
fn text_from_inputs_reaches_the_terminal_escaped() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path();
    let no_control = |e: &str| {
        assert!(!e.trim_end().chars().any(|c| c.is_control()), "a control character reached the terminal: {e:?}")
    };
    // the scene argument
    let r = irrcache()
        .args(["render", "--method", "pt", "\u{1b}]0;pwned\u{7}.gltf", "--width", "8", "-q", "-o"])
        .arg(dir.join("a.exr"))
        .output()
        .unwrap();
    no_control(&refused(&r, &["pwned"]));
    // a URI that decodes to an escape sequence and a newline
    let d = with(|d| d["buffers"][0]["uri"] = json!("%1b[31mred%0airrcache: forged.bin"));
    std::fs::write(dir.join("uri.gltf"), d.to_string()).unwrap();
    let r = irrcache()
        .args(["render", "--method", "pt"])
        .arg(dir.join("uri.gltf"))
        .args(["--width", "8", "-q", "-o"])
        .arg(dir.join("b.exr"))
        .output()
        .unwrap();
    no_control(&refused(&r, &["red"]));
    // camera names, listed when the asked one is missing
    let d = with(|d| d["nodes"][1]["name"] = json!("cam\u{1b}[2K\rirrcache: forged"));
    std::fs::write(dir.join("cam.gltf"), d.to_string()).unwrap();
    let r = irrcache()
        .args(["render", "--method", "pt"])
        .arg(dir.join("cam.gltf"))
        .args(["--camera", "nope", "--width", "8", "-q", "-o"])
        .arg(dir.join("c.exr"))
        .output()
        .unwrap();
    no_control(&refused(&r, &["nope"]));
}
