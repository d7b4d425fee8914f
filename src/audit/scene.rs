//! One scene's audit, step by step: the reference, the rungs interleaved (`schedule`), the baselines' times to each
//! IC run's PSNR and FLIP, Table 2 and the figures of the IC run that pays most, and Table 1.
use super::figures;
use super::ladder::{schedule, Rung};
use super::run::{Reference, SceneRuns};
use super::score;
use super::types::{AuditContext, Run, SceneAudit};
use crate::bench;
use crate::pipeline::Device;
use anyhow::Result;
use irrcache_reference::{
    accel::{self, CasterKind},
    image::Image,
    lights::Lights,
    pt::PtContext,
    scene::Scene,
};
use std::path::Path;

pub(super) fn audit_scene(scene: &Scene, path: Option<&Path>, a: &AuditContext) -> Result<SceneAudit> {
    let AuditContext { out, p, gpu, progress, steps, quiet } = *a;
    let cam = scene.camera(None)?;
    let (w, h) = cam.resolution(p.width, None).map_err(anyhow::Error::msg)?;
    let caster = accel::build(scene, CasterKind::default_kind())?;
    let lights = Lights::new(scene);
    let params = p.config.pt_params(p.seed);
    let ctx = PtContext { scene, lights: &lights, caster: caster.as_ref(), params, cache: None };
    let name = crate::report::scene_slug(&scene.name);

    // the scene on the GPU once (its BVH build is not part of any run's time, as the CPU caster's is not)
    let gpu_scene = match gpu {
        Some(g) => Some(irrcache_gpu::GpuScene::upload(g, scene)?),
        None => None,
    };
    let dev = match (gpu, gpu_scene.as_ref()) {
        (Some(g), Some(gs)) => Device::Gpu { ctx: g, scene: gs },
        _ => Device::Cpu,
    };
    let s = SceneRuns { scene, name: &name, out, p, gpu, dev, ctx, cam: &cam, w, h, progress, steps, quiet };
    // the reference, cached by scene and settings: two independent halves (seeds), averaged; their difference
    // estimates the reference's own noise
    let Reference { image: reference, noise_psnr: reference_noise_psnr, seconds: reference_seconds, cached, mut files } =
        s.reference()?;
    // the viewer's images (report.html): the reference, and every run's image, ×16 difference and FLIP map
    crate::report::write_reference_view(out, &scene.name, &reference)?;
    // each ladder's runs in ladder order
    let mut pt_runs: Vec<Run> = Vec::new();
    let mut runs: Vec<Run> = Vec::new();
    let mut images: Vec<(String, f64, Image)> = Vec::new();

    // PT rungs (and PT + OIDN on the same images) and IC rungs, interleaved (`schedule`): this machine's speed
    // drifts over minutes, and one ladder run after the other would carry that drift into every ratio between them
    let aovs = crate::denoise::aovs(scene, caster.as_ref(), &cam, w, h);
    let mut ic_runs: Vec<(usize, Image, f32)> = Vec::new();
    // the progressive rungs so far (each one's images are marked as its run)
    let mut progressive = 0;
    for (order, job) in schedule(&p.pt_ladder, &p.ic_ladder).into_iter().enumerate() {
        match job {
            Rung::Pt(spp) => {
                let (baselines, img, secs) = s.pt_rung(order, spp, &reference, &aovs)?;
                pt_runs.extend(baselines);
                images.push((format!("pt {spp} spp"), secs, img));
            }
            Rung::Ic(rung) => {
                let acc = rung.accuracy;
                progressive += usize::from(rung.progressive);
                let ic = s.ic_rung((order, progressive), rung, &reference, &aovs)?;
                let idx = runs.len() + ic.main;
                runs.extend(ic.runs);
                ic_runs.push((idx, ic.image.clone(), acc));
                images.push((format!("ic {acc}"), ic.seconds, ic.image));
            }
        }
    }
    // the report lists PT's rungs first, then IC's, as before the interleaving
    let offset = pt_runs.len();
    pt_runs.append(&mut runs);
    let mut runs = pt_runs;
    let ic_runs: Vec<(usize, Image, f32)> = ic_runs.into_iter().map(|(i, img, a)| (i + offset, img, a)).collect();
    // Table 2 from the best IC run
    let pt_pts = score::against_baselines(&mut runs, reference_noise_psnr);
    let best_ic = score::best_ic(&runs, ic_runs);
    let table2 = best_ic.as_ref().map(|(i, _, _)| score::table2(&runs, *i, &pt_pts, scene.triangles.len()));
    // figures: equal-time crops (Fig. 3), ×16 difference (Fig. 4), record positions (Fig. 5)
    if let Some((i, ic_img, acc)) = &best_ic {
        files.extend(figures::write_figures(out, &name, &reference, (ic_img, *acc, runs[*i].seconds), &images)?);
    }
    if p.lookups > 0 {
        steps.next(format!("{}: Table 1, {} lookups", scene.name, p.lookups));
    }
    let table1 = if p.lookups > 0 {
        let setup = bench::LookupSetup {
            width: w.max(64),
            height: (h * w.max(64) / w).max(1),
            stride: 2,
            lookups: p.lookups,
            rays: 128,
            caster: CasterKind::default_kind(),
        };
        Some(bench::lookups(scene, &cam, &setup, None)?)
    } else {
        None
    };
    Ok(SceneAudit {
        scene: scene.name.clone(),
        path: path.map(|p| p.display().to_string()),
        triangles: scene.triangles.len(),
        width: w,
        height: h,
        reference_spp: p.ref_spp,
        reference_seconds,
        reference_cached: cached,
        reference_noise_psnr,
        runs,
        table1,
        table2,
        files,
    })
}
