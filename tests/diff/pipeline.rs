//! The whole GPU pipeline (src/pipeline.rs, gpu/src/ic/build.rs): every fixture renders; the CLI picks the GPU and
//! falls back to the CPU without an adapter; a scene too big is a named error; GPU IC end to end ≥ 50 dB from the
//! CPU IC and ≥ 30 dB from the Mitsuba reference, with every stage timed on the GPU.
use super::*;

#[test]
fn every_fixture_scene_renders_on_the_gpu() {
    let Some(ctx) = gpu() else { return };
    for f in [
        "cornell-box/cornell-box.gltf",
        "teapot/cornell-box-teapot.gltf",
        "teapot/utah-teapot.gltf",
        "analytic/sky-plane.gltf",
        "analytic/sun-plane.gltf",
        "analytic/point-plane.gltf",
        "analytic/furnace.gltf",
        "analytic/quad-light.gltf",
    ] {
        let s = common::load(f);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let cam = s.camera(None).unwrap();
        let cpu = common::render(
            &s,
            12,
            12,
            Budget::Spp(32),
            PtParams { seed: 5, ..Default::default() },
            CasterKind::default_kind(),
        );
        let gpu = stages::pt(&ctx, &gs, View::new(&cam, 12, 12), &PtParams { seed: 6, ..Default::default() }, 32, None)
            .unwrap();
        let pass = metrics::z_test_pass_fraction(&cpu.image, &cpu.variance, &gpu.image, &gpu.variance, 4.0);
        assert!(gpu.image.data.iter().all(|v| v.is_finite()), "{f}: non-finite pixels");
        assert!(pass >= 0.99, "{f}: z-test pass {pass}");
    }
}

#[test]
fn cli_renders_on_the_gpu_and_auto_picks_it() {
    let Some(ctx) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    // gpu and auto take a software adapter (the CI's lavapipe) only when it is named
    let named = irrcache_gpu::context::is_software(&ctx.info).then(|| ctx.info.name.clone());
    for b in ["gpu", "auto"] {
        let st = d.join(format!("{b}.json"));
        let adapter: Vec<String> = named.iter().flat_map(|n| ["--adapter".to_string(), n.clone()]).collect();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .args(["render", "--method", "pt", "--backend", b, "--width", "16", "--spp", "4", "-q"])
            .args(&adapter)
            .arg("-o")
            .arg(d.join(format!("{b}.exr")))
            .arg("--stats")
            .arg(&st)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
        assert_eq!(v["backend"], "Gpu");
        assert!(v["gpu"]["device"].is_string() && v["pt"]["rays_per_second"].as_f64().unwrap() > 0.0);
        assert!(v["gpu"]["stage_seconds"]["pt"].as_f64().unwrap() > 0.0, "per-stage GPU time: {}", v["gpu"]);
    }
}

#[test]
fn auto_falls_back_to_the_cpu_without_an_adapter() {
    // hide every Vulkan driver from the loader: no adapter at all
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    let run = |backend: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .args(["render", "--method", "pt", "--backend", backend, "--width", "8", "--spp", "1", "-o"])
            .arg(d.join(format!("{backend}.exr")))
            .output()
            .unwrap()
    };
    let o = run("auto");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.starts_with("device: CPU") && e.contains("backend auto: no GPU adapter"), "{e}");
    assert!(d.join("auto.exr").exists());
    let o = run("gpu");
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("no GPU adapter"), "{e}");
    assert!(!d.join("gpu.exr").exists());
}

#[test]
fn a_scene_too_big_for_the_device_is_a_named_error() {
    let Some(mut ctx) = gpu() else { return };
    ctx.limits.max_storage_buffer_binding_size = 1024; // pretend a tiny device
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let e = GpuScene::upload(&ctx, &s).err().expect("must not fit");
    let msg = e.to_string();
    assert!(msg.contains("too big") && msg.contains("1024") && msg.contains("bytes"), "{msg}");
}

#[test]
fn ic_end_to_end_on_the_gpu_matches_the_cpu_and_the_reference() {
    let Some(ctx) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_path_buf();
    // (a software adapter, the CI's lavapipe, only when named)
    let named: Vec<String> = irrcache_gpu::context::is_software(&ctx.info)
        .then(|| ["--adapter".to_string(), ctx.info.name.clone()])
        .into_iter()
        .flatten()
        .collect();
    let run = |b: &str| {
        let adapter: &[String] = if b == "gpu" { &named } else { &[] };
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            // (path reuse on, as by default: the GPU keeps its paths on the device)
            .args([
                "render",
                "--method",
                "ic",
                "--backend",
                b,
                "--width",
                "32",
                "--spp",
                "64",
                "-q",
                "--set",
                "ic.initial_rays=512",
                "--set",
                "ic.max_round_rays=2048",
                "--set",
                "ic.reuse_group=8",
                "--set",
                "ic.reuse_min_error=0",
            ])
            .args(adapter)
            .arg("-o")
            .arg(d.join(format!("{b}.exr")))
            .arg("--stats")
            .arg(d.join(format!("{b}.json")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        if b == "gpu" {
            // every stage of the chain ran on the GPU (timestamped), not on a CPU fallback
            let v: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("gpu.json")).unwrap()).unwrap();
            for stage in
                ["ic/discontinuity", "ic/dither", "ic/interpolate", "ic/world", "ic/evaluate", "ic/reuse", "pt"]
            {
                assert!(
                    v["gpu"]["stage_seconds"][stage].as_f64().is_some_and(|s| s > 0.0),
                    "{stage} did not run on the GPU: {}",
                    v["gpu"]["stage_seconds"]
                );
            }
            assert!(
                v["ic"]["build"]["passes"].as_array().unwrap().iter().any(|p| p["world_records"].as_u64().unwrap() > 0),
                "the world-space stage added no records"
            );
            // the resident cache: one whole upload, then deltas, together less than a whole upload per sync
            let b = &v["ic"]["build"];
            let writes: Vec<u64> = b["device_cache_bytes"]
                .as_array()
                .expect("device_cache_bytes")
                .iter()
                .map(|x| x.as_u64().unwrap())
                .collect();
            let full = b["device_cache_full_bytes"].as_u64().expect("device_cache_full_bytes");
            assert!(writes.len() >= 2 && writes[0] > 0 && full > 0, "{writes:?}, full {full}");
            assert!(
                writes.iter().sum::<u64>() < writes.len() as u64 * full,
                "syncs wrote {writes:?}, a whole upload is {full} bytes"
            );
        }
        irrcache::reference::image::Image::read_exr(&d.join(format!("{b}.exr"))).unwrap()
    };
    let (g, c) = (run("gpu"), run("cpu"));
    let same = metrics::psnr_linear(&g, &c);
    // against the Mitsuba reference, downsampled 64 -> 32 by 2x2 means
    let m = irrcache::reference::image::Image::read_exr(&common::fixture("cornell-box/reference/mitsuba-64-mean.exr"))
        .unwrap();
    let mut r = irrcache::reference::image::Image::new(32, 32);
    for y in 0..32 {
        for x in 0..32 {
            r.data[(y * 32 + x) as usize] =
                (m.get(2 * x, 2 * y) + m.get(2 * x + 1, 2 * y) + m.get(2 * x, 2 * y + 1) + m.get(2 * x + 1, 2 * y + 1))
                    * 0.25;
        }
    }
    let vs_ref = metrics::psnr_linear(&g, &r);
    eprintln!("GPU IC vs CPU IC {same:.1} dB, GPU IC vs Mitsuba {vs_ref:.1} dB");
    if same < 50.0 {
        let px = |im: &irrcache::reference::image::Image| im.data.iter().map(|v| v.to_array()).collect::<Vec<_>>();
        common::compare("ic_end_to_end/image", &px(&c), &px(&g), |a, b| {
            (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-3 * a[k].abs().max(1e-2))
        });
    }
    assert!(same >= 50.0, "GPU and CPU IC differ: {same:.1} dB");
    // measured 33.0 dB (64 spp of direct-light noise at 32 px); the CPU IC reaches the same, see
    // ic_pipeline/render.rs for 1024 spp
    assert!(vs_ref >= 30.0, "GPU IC vs reference {vs_ref:.1} dB");
}

#[test]
fn the_audit_reference_path_traced_on_the_gpu_equals_the_cpus() {
    // `audit --ref-backend gpu` (the device benchmark's: CPU time is scarce there) renders the same two halves,
    // sample for sample, as the CPU's reference; without the GPU backend it is refused
    let Some(ctx) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let named: Vec<String> = irrcache_gpu::context::is_software(&ctx.info)
        .then(|| ["--adapter".to_string(), ctx.info.name.clone()])
        .into_iter()
        .flatten()
        .collect();
    let scene = common::fixture("cornell-box/cornell-box.gltf");
    let audit = |dir: &str, extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_irrcache"))
            .arg("audit")
            .arg(&scene)
            .args(["--width", "16", "--ref-spp", "32", "--pt-spp", "2", "--ic", "0.4:2", "--lookups", "0", "-q"])
            .args(extra)
            .arg("--out")
            .arg(tmp.path().join(dir))
            .output()
            .unwrap()
    };
    let o = audit("cpu", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut gpu_args = vec!["--backend", "gpu", "--ref-backend", "gpu"];
    gpu_args.extend(named.iter().map(String::as_str));
    let o = audit("gpu", &gpu_args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("gpu/report.json")).unwrap()).unwrap();
    assert_eq!(v["params"]["reference_on_gpu"], true);
    let halves = |dir: &str| -> Vec<std::path::PathBuf> {
        let mut v: Vec<_> = std::fs::read_dir(tmp.path().join(dir))
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("reference-"))
            .filter(|p| p.extension().is_some_and(|x| x == "exr"))
            .collect();
        v.sort();
        v
    };
    let (c, g) = (halves("cpu"), halves("gpu"));
    assert_eq!(c.len(), 2, "{c:?}");
    assert_eq!(
        c.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
        g.iter().map(|p| p.file_name()).collect::<Vec<_>>()
    );
    for (a, b) in c.iter().zip(&g) {
        use irrcache::reference::image::Image;
        let (a, b) = (Image::read_exr(a).unwrap(), Image::read_exr(b).unwrap());
        // the same samples: only float rounding apart (lavapipe ~150 dB; an independent estimate at 16 spp is ~25)
        let psnr = metrics::psnr_linear(&a, &b);
        assert!(psnr >= 60.0, "GPU reference half vs CPU: {psnr:.1} dB");
    }
    let o = audit("refused", &["--ref-backend", "gpu"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("--ref-backend gpu") && e.contains("--backend gpu"), "{e}");
}

#[test]
fn an_error_no_stage_catches_is_returned_by_the_next_submit_not_a_panic() {
    // wgpu's default handler panics on an uncaught error (out of memory outside a scope, say); the context keeps
    // it and the next readback or submit returns it, named
    let Some(ctx) = gpu() else { return };
    assert!(ctx.check_faults().is_ok());
    // an invalid buffer, outside any error scope: mapped for reading and used as storage
    use irrcache_gpu::wgpu;
    let _bad = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid on purpose"),
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let e = ctx.check_faults().unwrap_err().to_string();
    assert!(e.contains("a GPU error no stage caught") && e.contains("invalid on purpose"), "{e}");
    let ok = irrcache_gpu::scene::storage(&ctx, "fine", &[1u32, 2, 3, 4], wgpu::BufferUsages::COPY_SRC).unwrap();
    let e = ctx.read::<u32>(&ok, 4).unwrap_err().to_string();
    assert!(e.contains("no stage caught"), "a readback after the fault names it: {e}");
}
