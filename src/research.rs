//! The research subcommands: `bench rays`, `bench lookups`, `audit` and `report`, their arguments to the drivers
//! (`bench`, `audit`, `report`) and the tables they print.
use crate::cli::{AuditArgs, BenchCmd, ReportArgs};
use crate::reference::accel::CasterKind;
use crate::render;
use anyhow::Result;
use std::path::PathBuf;

/// `irrcache bench rays` and `irrcache bench lookups`.
pub fn bench(cmd: BenchCmd) -> Result<()> {
    match cmd {
        BenchCmd::Rays { scene, backend, width, height, camera, pt_spp, adapter, gpu_only, unchecked, json } => {
            let resolved = crate::backend::resolve(backend, adapter.as_deref(), json)?;
            let scene = render::load_scene(scene.as_deref())?;
            let cam = scene.camera(camera.as_deref())?;
            let (_, h) = cam.resolution(width, height).map_err(anyhow::Error::msg)?;
            let gpu = match resolved {
                crate::backend::Resolved::Gpu(mut c) => {
                    // the shaders render and audit run (checked), unless asked for the unchecked ones' speed
                    c.trusted = unchecked;
                    Some(crate::bench::gpu_rates(&c, &scene, &cam, width, h, pt_spp)?)
                }
                crate::backend::Resolved::Cpu => None,
            };
            let mut kinds = if gpu_only { vec![] } else { vec![CasterKind::Obvhs] };
            if cfg!(feature = "embree") && !gpu_only {
                kinds.insert(0, CasterKind::Embree);
            }
            let rates = crate::bench::ray_rates(&scene, &cam, width, h, &kinds)?;
            let shares: Vec<_> = kinds
                .iter()
                .map(|&k| {
                    crate::bench::pt_share(&scene, &cam, width.min(256), (h * width.min(256) / width).max(1), pt_spp, k)
                })
                .collect::<Result<_>>()?;
            let (ew, eh) = (width.min(256), (h * width.min(256) / width).max(1));
            let evals: Vec<_> =
                kinds.iter().map(|&k| crate::bench::eval_share(&scene, &cam, ew, eh, 256, k)).collect::<Result<_>>()?;
            let report = serde_json::json!({ "scene": scene.name, "triangles": scene.triangles.len(), "width": width, "height": h,
                "rates": rates, "pt_share": shares, "eval_share": evals, "gpu": gpu, "machine": crate::machine::describe() });
            if json {
                outln!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                outln!(
                    "{} ({} triangles), {}x{}, {} threads",
                    scene.name,
                    scene.triangles.len(),
                    width,
                    h,
                    rayon::current_num_threads()
                );
                outln!(
                    "{:<8} {:>10} {:>12} {:>12} {:>12}",
                    "caster",
                    "build s",
                    "primary M/s",
                    "diffuse M/s",
                    "shadow M/s"
                );
                for r in &rates {
                    outln!(
                        "{:<8} {:>10.3} {:>12.2} {:>12.2} {:>12.2}",
                        r.caster,
                        r.build_seconds,
                        r.primary_mrays_per_s,
                        r.diffuse_mrays_per_s,
                        r.shadow_mrays_per_s
                    );
                    outln!(
                        "{:<8} {:>10} {:>12.2} {:>12.2} {:>12.2}",
                        "  x8",
                        "packets",
                        r.primary_packet_mrays_per_s,
                        r.diffuse_packet_mrays_per_s,
                        r.shadow_packet_mrays_per_s
                    );
                }
                if rates.len() == 2 {
                    outln!(
                        "embree/obvhs: primary {:.2}x, diffuse {:.2}x",
                        rates[0].primary_mrays_per_s / rates[1].primary_mrays_per_s,
                        rates[0].diffuse_mrays_per_s / rates[1].diffuse_mrays_per_s
                    );
                }
                for s in &shares {
                    outln!("PT ({}, 1 thread, {}x{} @ {} spp): {:.3} s, rays alone {:.3} s -> {:.0}% of PT time outside ray queries, {:.0} samples/s",
                        s.caster, s.width, s.height, s.spp, s.pt_seconds, s.ray_seconds, 100.0 * s.share_outside_rays, s.samples_per_second);
                }
                for e in &evals {
                    outln!("IC evaluate ({}, 1 thread, {} records x {} rays): {:.3} s, rays alone {:.3} s -> {:.0}% outside ray queries, {:.2} M hemisphere rays/s",
                        e.caster, e.records, e.rays_per_record, e.eval_seconds, e.ray_seconds, 100.0 * e.share_outside_rays, e.hemisphere_rays_per_second / 1e6);
                }
                if let Some(g) = &gpu {
                    outln!("gpu {}: primary {:.1} M/s, diffuse {:.1} M/s, shadow {:.1} M/s; PT {}x{} @ {} spp: {:.2} M samples/s, {:.1} Mrays/s",
                        g.device, g.primary_mrays_per_s, g.diffuse_mrays_per_s, g.shadow_mrays_per_s, g.pt_width, g.pt_height, g.pt_spp, g.pt_samples_per_s / 1e6, g.pt_mrays_per_s);
                    if let Some(e) = rates.first() {
                        outln!(
                            "gpu/{}: primary {:.2}x, diffuse {:.2}x",
                            e.caster,
                            g.primary_mrays_per_s / e.primary_mrays_per_s,
                            g.diffuse_mrays_per_s / e.diffuse_mrays_per_s
                        );
                    }
                }
            }
            Ok(())
        }
        BenchCmd::Lookups { scene, backend, adapter, width, height, camera, stride, lookups, rays, json } => {
            let resolved = crate::backend::resolve(backend, adapter.as_deref(), json)?;
            let gctx = match &resolved {
                crate::backend::Resolved::Gpu(c) => Some(c.as_ref()),
                crate::backend::Resolved::Cpu => None,
            };
            let scene = render::load_scene(scene.as_deref())?;
            let cam = scene.camera(camera.as_deref())?;
            let (_, h) = cam.resolution(width, height).map_err(anyhow::Error::msg)?;
            let setup = crate::bench::LookupSetup {
                width,
                height: h,
                stride: stride.max(1),
                lookups,
                rays: crate::reference::ic::record::first_round_rays(rays),
                caster: CasterKind::default_kind(),
            };
            let b = crate::bench::lookups(&scene, &cam, &setup, gctx)?;
            if json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(
                        &serde_json::json!({ "bench": b, "machine": crate::machine::describe() })
                    )?
                );
            } else {
                outln!(
                    "{} {}x{}, a record every {} px, {} threads",
                    b.scene,
                    b.width,
                    b.height,
                    b.record_stride,
                    rayon::current_num_threads()
                );
                outln!(
                    "{:<10} {:>8} {:>9} {:>10} {:>10} {:>9} {:>9} {:>7} {:>9}",
                    "clamping",
                    "records",
                    "lookups",
                    "time ms",
                    "ns/lookup",
                    "visited",
                    "used",
                    "hits",
                    "PSNR dB"
                );
                for r in &b.runs {
                    outln!(
                        "{:<10} {:>8} {:>9} {:>10.1} {:>10.0} {:>9.1} {:>9.1} {:>6.1}% {:>9.2}",
                        if r.validity_clamping { "on" } else { "off" },
                        r.records,
                        r.lookups,
                        r.seconds * 1e3,
                        r.ns_per_lookup,
                        r.visited_per_lookup,
                        r.used_per_lookup,
                        100.0 * r.hit_rate,
                        r.psnr_indirect
                    );
                }
                outln!(
                    "lookup acceleration {:.2}x, PSNR cost {:.2} dB (indirect radiance vs direct evaluation)",
                    b.speedup,
                    b.psnr_cost_db
                );
                if let (Some(a), Some(c)) = (b.runs[0].gpu_ns_per_lookup, b.runs[1].gpu_ns_per_lookup) {
                    outln!("GPU: off {a:.1} ns/lookup, on {c:.1} ns/lookup: {:.2}x (max relative difference to the CPU {:.1e} / {:.1e})", a / c, b.runs[0].gpu_max_rel_diff.unwrap_or(0.0), b.runs[1].gpu_max_rel_diff.unwrap_or(0.0));
                }
            }
            Ok(())
        }
    }
}

/// `irrcache report`: the page again from an audit's report.json.
pub fn report(a: ReportArgs) -> Result<()> {
    let p = crate::report::write_html(&a.dir)?;
    eprintln!("report: wrote {}", p.display());
    Ok(())
}

/// `irrcache audit`.
pub fn audit(a: AuditArgs) -> Result<()> {
    let ic = crate::cli::parse_ic_ladder(&a.ic)?;
    let params = crate::audit::AuditParams {
        width: a.width,
        ref_spp: a.ref_spp,
        pt_ladder: a.pt_spp.clone(),
        ic_ladder: ic,
        lookups: a.lookups,
        seed: a.seed,
        config: a.config.resolve()?,
        resolutions: a.resolutions.clone(),
        reference_on_gpu: a.ref_backend == crate::cli::RefBackend::Gpu,
    };
    let scenes: Vec<Option<PathBuf>> = if a.scenes.is_empty() {
        let fx = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/teapot/cornell-box-teapot.gltf");
        let mut v = vec![None];
        if fx.exists() {
            v.push(Some(fx));
        }
        v
    } else {
        a.scenes.iter().cloned().map(Some).collect()
    };
    let progress = crate::progress::Reporter::new(a.quiet);
    let r = crate::audit::audit(&scenes, &a.out, &params, a.backend, a.adapter.as_deref(), &progress, a.quiet)?;
    if !a.quiet {
        for sc in &r.scenes {
            // the verdict against the strongest baseline first (PT + OIDN, where this build has OIDN)
            if let Some(v) = crate::audit::vs_denoised_verdict(&crate::audit::vs_denoised_rows(&sc.runs)) {
                eprintln!("{}: {}", sc.scene, v.replace("**", ""));
            }
            if let Some(t) = &sc.table2 {
                eprintln!(
                    "{}: against plain PT: IC {:.2} s at {:.2} dB (png), PT needs {:.2} s for that: {:.2}x",
                    sc.scene, t.total_seconds, t.psnr_srgb8, t.pt_seconds_same_psnr, t.acceleration
                );
            }
        }
        eprintln!("audit: wrote {}", a.out.join("report.md").display());
    }
    Ok(())
}
