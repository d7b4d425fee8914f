//! Running one scene's rungs: its converged reference (two halves, cached in the output directory), a PT rung
//! (and PT + OIDN on the same image) and an IC rung (the build, the anytime cache's improvement, the final render;
//! and IC + OIDN), each timed with the process's CPU time and the steal meanwhile, scored against the reference
//! and written for the viewer.
use super::ladder::IcRung;
use super::score::{mean_bias, score};
use super::types::{AuditParams, Breakdown, Run, Steps};
use super::types::{ProgressiveRung, Shot};
use crate::machine::CpuClock;
use crate::pipeline::{self, Device};
use anyhow::Result;
use irrcache_reference::config::Config;
use irrcache_reference::ic::View;
use irrcache_reference::{
    ic::build::BuildParams,
    image::Image,
    metrics,
    pt::{self, Budget, Progress, PtContext, PtParams, Window},
    scene::{Camera, Scene},
};
use std::path::Path;
use std::time::Instant;

/// What every run of one scene's audit shares: the scene, its slug (`name`, in file names), the render context,
/// camera and size, the device, and where its files and progress go.
pub(super) struct SceneRuns<'a> {
    pub scene: &'a Scene,
    pub name: &'a str,
    pub out: &'a Path,
    pub p: &'a AuditParams,
    pub gpu: Option<&'a irrcache_gpu::GpuContext>,
    pub dev: Device<'a>,
    pub ctx: PtContext<'a>,
    pub cam: &'a Camera,
    pub w: u32,
    pub h: u32,
    pub progress: &'a dyn Progress,
    pub steps: &'a Steps<'a>,
    pub quiet: bool,
}

/// A scene's converged reference.
pub(super) struct Reference {
    pub image: Image,
    /// PSNR of the reference's own noise (`SceneAudit::reference_noise_psnr`)
    pub noise_psnr: f64,
    pub seconds: f64,
    /// both halves were read from the output directory
    pub cached: bool,
    /// the halves' file names
    pub files: Vec<String>,
}

/// An IC rung's runs (the IC run, then IC + OIDN where the build has the denoiser; a progressive rung's pair per
/// image), its image (the last), the index in `runs` of that image's IC run, and its time.
pub(super) struct IcRungRuns {
    pub runs: Vec<Run>,
    pub image: Image,
    pub main: usize,
    pub seconds: f64,
}

/// (process CPU seconds, steal share) from `clock` (a rung's start) to now
pub(super) fn used(clock: Option<CpuClock>) -> Option<(f64, f64)> {
    clock.zip(CpuClock::now()).map(|(a, b)| a.since(&b))
}

impl SceneRuns<'_> {
    /// The reference, cached by scene and settings: two independent halves (seeds), averaged; their difference
    /// estimates the reference's own noise.
    pub fn reference(&self) -> Result<Reference> {
        let SceneRuns { scene, name, out, p, dev, ctx, cam, w, h, progress, steps, quiet, .. } = *self;
        let params = ctx.params;
        let mut files = Vec::new();
        let t = Instant::now();
        let mut halves = Vec::new();
        let mut cached = true;
        for (k, seed) in [0xEEFu32, 0xEF0].into_iter().enumerate() {
            steps.next(format!("{}: reference half {} of {} spp", scene.name, k + 1, p.ref_spp));
            let ref_path = out.join(format!(
                "reference-{name}-{:016x}-{w}x{h}-{}spp-b{}-half{k}.exr",
                scene.hash, p.ref_spp, params.max_diffuse_bounces
            ));
            let img = match Image::read_exr(&ref_path) {
                Ok(img) if img.width == w && img.height == h => img,
                _ => {
                    if !quiet {
                        eprintln!("audit {}: reference {w}x{h}, half {} of {} spp", scene.name, k + 1, p.ref_spp);
                    }
                    // (a cached half that was unreadable is the audit's own file, to be written again, not an input)
                    irrcache_reference::files::forget_input(&ref_path);
                    cached = false;
                    let half_ctx = PtContext { params: PtParams { seed, ..params }, ..ctx };
                    let spp = Budget::Spp((p.ref_spp / 2).max(1));
                    let r = if p.reference_on_gpu {
                        let view = View::new(cam, w, h);
                        pipeline::final_render(dev, &half_ctx, None, view, Window::full(w, h), spp, progress)?.0.image
                    } else {
                        pt::render(&half_ctx, cam, w, h, spp, progress).image
                    };
                    r.write_exr(&ref_path)?;
                    r
                }
            };
            files.push(ref_path.file_name().unwrap().to_string_lossy().into_owned());
            halves.push(img);
        }
        let reference = Image {
            width: w,
            height: h,
            data: halves[0].data.iter().zip(&halves[1].data).map(|(a, b)| (*a + *b) * 0.5).collect(),
        };
        let reference_noise_psnr = metrics::psnr_linear(&halves[0], &halves[1]) + 10.0 * 4f64.log10();
        let reference_seconds = t.elapsed().as_secs_f64();
        Ok(Reference { image: reference, noise_psnr: reference_noise_psnr, seconds: reference_seconds, cached, files })
    }

    /// PT at `spp` (and PT + OIDN on the same image, denoised with the first-hit AOVs `aovs`, albedo and normal), the
    /// rung's place in the schedule `order`: its baseline runs, its image and its time.
    pub fn pt_rung(
        &self,
        order: usize,
        spp: u32,
        reference: &Image,
        aovs: &(Image, Image),
    ) -> Result<(Vec<Run>, Image, f64)> {
        let SceneRuns { scene, out, dev, ctx, cam, w, h, progress, steps, .. } = *self;
        let (aov_albedo, aov_normal) = aovs;
        let clock = CpuClock::now();
        let mut pt_runs = Vec::new();
        steps.next(format!("{}: PT {spp} spp", scene.name));
        let t = Instant::now();
        let (r, _) = pipeline::final_render(
            dev,
            &ctx,
            None,
            View::new(cam, w, h),
            Window::full(w, h),
            Budget::Spp(spp),
            progress,
        )?;
        let (img, rays_ps, sps) = (r.image, r.stats.rays_per_second, r.stats.samples_per_second);
        let secs = t.elapsed().as_secs_f64();
        let os_pt = used(clock);
        // a baseline rung (PT, or PT + OIDN on the same image): scored, viewed, no IC fields
        let mut baseline = |method: &str, image: &Image, seconds: f64, os: Option<(f64, f64)>| -> Result<()> {
            let (pl, ps, fl, rm, eh, ep) = score(image, reference)?;
            crate::report::write_views(out, &scene.name, method, &format!("{spp} spp"), image, reference)?;
            pt_runs.push(Run {
                method: method.into(),
                setting: format!("{spp} spp"),
                seconds,
                seconds_build: 0.0,
                seconds_render: seconds,
                spp_mean: spp as f64,
                psnr_linear: pl,
                psnr_linear_corrected: pl,
                psnr_srgb8: ps,
                flip: fl,
                rel_mse: rm,
                sq_error_hdr: eh,
                sq_error_png: ep,
                records: None,
                samples_per_record: None,
                rays_per_second: rays_ps,
                samples_per_second: sps,
                insert_share: None,
                breakdown: None,
                baseline_seconds_same_psnr: None,
                baseline_extrapolated: None,
                acceleration: None,
                baseline_seconds_same_flip: None,
                acceleration_flip: None,
                order,
                cpu_seconds: os.map(|o| o.0),
                steal: os.map(|o| o.1),
                bias: Some(mean_bias(image, reference)),
                progressive: None,
            });
            Ok(())
        };
        baseline("pt", &img, secs, os_pt)?;
        if crate::denoise::available() {
            let td = Instant::now();
            let dn = crate::denoise::denoise(&img, aov_albedo, aov_normal)?;
            baseline("pt+oidn", &dn, secs + td.elapsed().as_secs_f64(), used(clock))?;
        }
        Ok((pt_runs, img, secs))
    }

    /// The IC rung `rung`, the rung's place in the schedule `order`: the build and the final render on the audit's
    /// device, scored against `reference`; with the denoiser also IC + OIDN (the first-hit AOVs `aovs`). A
    /// progressive rung (`pT`, the scene's `progressive_run`-th) gives a pair of runs per image of its render.
    pub fn ic_rung(
        &self,
        (order, progressive_run): (usize, usize),
        rung: IcRung,
        reference: &Image,
        aovs: &(Image, Image),
    ) -> Result<IcRungRuns> {
        let SceneRuns { scene, name, out, p, gpu, dev, ctx, cam, w, h, progress, steps, .. } = *self;
        let IcRung { accuracy: acc, spp, refine, time, densify, gather, .. } = rung;
        let clock = CpuClock::now();
        let rays_note = rays_note(&rung);
        steps.next(match time {
            Some(t) if rung.progressive => format!("{}: IC progressive, time {t} s", scene.name),
            Some(t) => format!("{}: IC, time {t} s", scene.name),
            None => format!("{}: IC accuracy {acc}, {spp} spp{rays_note}", scene.name),
        });
        let c = rung_config(&rung, &p.config);
        let bp = build_params(&rung, &c, p.seed);
        let t = Instant::now();
        let t_start = t;
        let dump = out.join(dump_dir(name, &rung));
        let before = gpu.map(|g| g.stage_seconds.lock().unwrap().clone());
        // the build and the final render on the audit's device (GPU: every stage but insertion)
        let (mut cache, _g, st) = pipeline::build_cache(dev, &ctx, View::new(cam, w, h), &bp, Some(&dump), progress)?;
        // the anytime cache's improvement, as `render --spp` (or `--time`) runs it
        let tr = Instant::now();
        let budget = match time {
            Some(t) => Budget::Time { seconds: t as f64, max_spp: spp },
            None => Budget::Spp(spp),
        };
        let plan = pipeline::ImprovePlan {
            budget,
            started: t_start,
            share: c.anytime.refine_share,
            densify_share: c.anytime.densify_share,
            build_seconds: st.seconds_total,
            seconds_per_ray: pipeline::evaluation_rate(&st),
            balanced: c.anytime.balanced,
        };
        let fp = p.config.final_params();
        // a progressive rung's images as they come: only copied and noted here (scored after the run, so the
        // render's budget is not spent on scoring)
        let mut shots: Vec<Shot> = Vec::new();
        let (r, seconds_refine) = if pipeline::runs_progressive(c.anytime.progressive, &plan, &cache, fp) {
            // the progressive render, as `render --time` runs it
            let job = pipeline::AnytimeJob { view: View::new(cam, w, h), bp: &bp, fp, plan };
            let mut note = |seconds: f64, _: usize, o: &irrcache_reference::pt::RenderOutput| {
                if rung.progressive {
                    let stats = o.stats.clone();
                    shots.push(Shot { seconds, image: o.image.clone(), stats, cpu: CpuClock::now(), rays: 0.0 });
                }
            };
            let (r, improve) = pipeline::anytime_render(dev, &ctx, &mut cache, &job, &mut note, progress)?;
            for (s, i) in shots.iter_mut().zip(&improve.images) {
                s.rays = i.rays_per_record;
            }
            (r, improve.seconds)
        } else {
            pipeline::improve_for_budget(dev, &ctx, View::new(cam, w, h), &bp, &mut cache, &plan, progress)?;
            let budget = match time {
                Some(t) => {
                    Budget::Time { seconds: (t as f64 - t_start.elapsed().as_secs_f64()).max(1e-3), max_spp: spp }
                }
                None => Budget::Spp(spp),
            };
            let seconds_refine = tr.elapsed().as_secs_f64();
            let view = View::new(cam, w, h);
            (
                pipeline::final_render(dev, &ctx, Some((&cache, fp)), view, Window::full(w, h), budget, progress)?.0,
                seconds_refine,
            )
        };
        let seconds_build = st.seconds_total;
        let secs = t.elapsed().as_secs_f64();
        let os_ic = used(clock);
        let gpu_stage_seconds = gpu.zip(before).map(|(g, b)| {
            let now = g.stage_seconds.lock().unwrap().clone();
            now.into_iter()
                .map(|(k, v)| (k.clone(), v - b.get(&k).copied().unwrap_or(0.0)))
                .filter(|(_, d)| *d > 0.0)
                .collect()
        });
        let (pl, ps, fl, rm, eh, ep) = score(&r.image, reference)?;
        let setting = match time {
            Some(t) => format!(
                "time {t} s{}{}{}",
                refine.map(|r| format!(", refine {r}")).unwrap_or_default(),
                densify.map(|d| format!(", densify {d}")).unwrap_or_default(),
                gather.map(|g| format!(", gather {g}")).unwrap_or_default()
            ),
            None => format!("accuracy {acc}, {spp} spp{rays_note}"),
        };
        crate::report::write_views(out, &scene.name, "ic", &setting, &r.image, reference)?;
        let mut runs = vec![Run {
            method: "ic".into(),
            setting: setting.clone(),
            seconds: secs,
            seconds_build,
            seconds_render: r.stats.seconds_render,
            spp_mean: r.stats.spp_mean,
            psnr_linear: pl,
            psnr_linear_corrected: pl,
            psnr_srgb8: ps,
            flip: fl,
            rel_mse: rm,
            sq_error_hdr: eh,
            sq_error_png: ep,
            records: Some(cache.records.len()),
            samples_per_record: Some(irrcache_reference::ic::refine::mean_samples(&cache)),
            rays_per_second: r.stats.rays_per_second,
            samples_per_second: r.stats.samples_per_second,
            insert_share: Some(st.seconds_insert / st.seconds_total.max(1e-9)),
            breakdown: Some(Breakdown {
                evaluate: st.seconds_evaluate,
                insert: st.seconds_insert,
                other_build: st.seconds_other,
                refine: seconds_refine,
                render: r.stats.seconds_render,
                lookups: r.stats.ic_lookups,
                misses: r.stats.ic_misses,
                gpu_stage_seconds,
            }),
            baseline_seconds_same_psnr: None,
            baseline_extrapolated: None,
            acceleration: None,
            baseline_seconds_same_flip: None,
            acceleration_flip: None,
            order,
            cpu_seconds: os_ic.map(|o| o.0),
            steal: os_ic.map(|o| o.1),
            bias: Some(mean_bias(&r.image, reference)),
            progressive: None,
        }];
        if rung.progressive {
            let base = runs.pop().expect("the rung's run");
            let pr = ProgressiveRung { seconds: time.unwrap_or_default(), run: progressive_run, clock };
            return self.progressive_runs(&base, shots, pr, r, reference, aovs);
        }
        if crate::denoise::available() {
            runs.push(self.ic_denoised(&runs[0], &r.image, reference, aovs)?);
        }
        Ok(IcRungRuns { runs, image: r.image, main: 0, seconds: secs })
    }

    /// IC + OIDN: the image of the IC run `ic` denoised with the same first-hit AOVs as PT + OIDN, its time (and
    /// CPU time) the IC run's and the denoise's (a progressive rung's images are denoised after its render).
    pub(super) fn ic_denoised(&self, ic: &Run, image: &Image, reference: &Image, aovs: &(Image, Image)) -> Result<Run> {
        let (aov_albedo, aov_normal) = aovs;
        let (secs, setting) = (ic.seconds, &ic.setting);
        let clock = CpuClock::now();
        let td = Instant::now();
        let dn = crate::denoise::denoise(image, aov_albedo, aov_normal)?;
        let dt = td.elapsed().as_secs_f64();
        let secs_d = secs + dt;
        // (steal is a share of the machine's time: the two spans' shares weighed by their lengths)
        let os_d = ic
            .cpu_seconds
            .zip(ic.steal)
            .zip(used(clock))
            .map(|((c, s), (cd, sd))| (c + cd, (s * secs + sd * dt) / secs_d.max(1e-9)));
        let (pl, ps, fl, rm, eh, ep) = score(&dn, reference)?;
        crate::report::write_views(self.out, &self.scene.name, "ic+oidn", setting, &dn, reference)?;
        Ok(Run {
            method: "ic+oidn".into(),
            seconds: secs_d,
            seconds_render: ic.seconds_render + (secs_d - secs),
            psnr_linear: pl,
            psnr_linear_corrected: pl,
            psnr_srgb8: ps,
            flip: fl,
            rel_mse: rm,
            sq_error_hdr: eh,
            sq_error_png: ep,
            breakdown: None,
            cpu_seconds: os_d.map(|o| o.0),
            steal: os_d.map(|o| o.1),
            bias: Some(mean_bias(&dn, reference)),
            ..ic.clone()
        })
    }
}

/// The rung's settings beyond accuracy and spp, as its setting and progress name them (`, 512 rays, built at 0.5×`).
fn rays_note(rung: &IcRung) -> String {
    let IcRung { rays, scale, kappa, refine, .. } = *rung;
    rays.map(|r| format!(", {r} rays")).unwrap_or_default()
        + &scale.map(|x| format!(", built at {x}×")).unwrap_or_default()
        + &kappa.map(|k| format!(", κ {k}")).unwrap_or_default()
        + &refine.map(|k| format!(", refine {k}")).unwrap_or_default()
}

/// An IC rung's config: the audit's, with the rung's fields as its keys (a gather rung as `Config::with_gather`:
/// the settings of `--preset gather` unless the rung names them).
fn rung_config(rung: &IcRung, config: &Config) -> Config {
    let IcRung { accuracy, rays, scale, kappa, refine, time, densify, gather, .. } = *rung;
    let mut c = match gather {
        Some(g) => config.clone().with_gather(g),
        None => config.clone(),
    };
    // (a timed rung is the default render's, whose accuracy is the config's)
    if time.is_none() {
        c.ic.accuracy = accuracy;
    }
    c.ic.initial_rays = rays.unwrap_or(c.ic.initial_rays);
    c.build.resolution_scale = scale.unwrap_or(c.build.resolution_scale);
    c.ic.kappa = kappa.unwrap_or(c.ic.kappa);
    c.anytime.refine_share = refine.unwrap_or(c.anytime.refine_share);
    c.anytime.densify_share = densify.unwrap_or(c.anytime.densify_share);
    c
}

/// The build's parameters for an IC rung whose config is `c`; a timed rung's build stops by its share of the time.
fn build_params(rung: &IcRung, c: &Config, seed: u32) -> BuildParams {
    let bp = c.build_params(seed);
    match rung.time {
        Some(t) => pipeline::build_params_for(
            &bp,
            Budget::Time { seconds: t as f64, max_spp: rung.spp },
            c.anytime.build_share as f64,
        ),
        None => bp,
    }
}

/// The folder (in the output directory) an IC rung's build dumps its passes into, on the scene with slug `name`.
fn dump_dir(name: &str, rung: &IcRung) -> String {
    let IcRung { accuracy: acc, rays, scale, kappa, refine, time, densify, gather, .. } = *rung;
    format!(
        "dump-{name}-ic{acc}{}{}{}{}",
        rays.map(|r| format!("-r{r}")).unwrap_or_default(),
        scale.map(|x| format!("-s{x}")).unwrap_or_default(),
        kappa.map(|k| format!("-k{k}")).unwrap_or_default(),
        time.map(|k| format!("-t{k}")).unwrap_or_default()
            + &refine.map(|k| format!("-f{k}")).unwrap_or_default()
            + &densify.map(|k| format!("-d{k}")).unwrap_or_default()
            + &gather.map(|k| format!("-g{k}")).unwrap_or_default()
    )
}
