//! Render flags and outputs: --lookat and --fov, Ctrl-C's image so far, AOV layers in the EXR.
use super::*;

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
