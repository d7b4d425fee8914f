//! `irrcache render`: load a scene (or the built-in Cornell box), build the ray caster, render with the chosen
//! method and budget, write EXR/PNG/stats. Used by the CLI and the integration tests alike.
use crate::backend::{self, Backend, Resolved};
use crate::machine::{describe, Machine};
use crate::pipeline::{self, Device};
use anyhow::{bail, Context, Result};
use irrcache_gpu::{stages::GpuPtStats, GpuScene};
use irrcache_reference::ic::View;
use irrcache_reference::{
    accel::{self, CasterKind},
    ic::build::{BuildParams, BuildStats},
    ic::file as ic_file,
    ic::primary::FinalParams,
    ic::IcParams,
    image::{write_file_atomic, Image, TileInfo},
    lights::Lights,
    pt::{Budget, Progress, PtContext, PtParams, PtStats, RenderOutput, Window},
    scene::{LoadStats, Scene},
};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Method {
    /// path tracing
    Pt,
    /// irradiance cache build, then the final render with cached indirect diffuse light
    Ic,
}

#[derive(Clone, Debug)]
pub struct RenderRequest {
    pub scene: Option<PathBuf>,
    pub camera: Option<String>,
    /// `--lookat EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]` (the camera moved) and `--fov DEGREES`
    pub lookat: Option<String>,
    pub fov: Option<f32>,
    pub method: Method,
    pub backend: Backend,
    pub adapter: Option<String>,
    pub caster: CasterKind,
    pub width: u32,
    pub height: Option<u32>,
    pub budget: Budget,
    pub params: PtParams,
    pub quiet: bool,
    /// refuse a scene with load warnings (`render --strict`)
    pub strict: bool,
    pub ic: IcOptions,
    /// denoise the final image with OpenImageDenoise (PT + OIDN, IC + OIDN)
    pub denoise: bool,
    /// `--aov albedo,normal,depth`: first-hit layers written into the EXR beside the image
    pub aov: Vec<String>,
    /// render only this window of the frame (`--crop`): the same pixels, sample for sample
    pub crop: Option<Window>,
    /// the parameters these settings came from (`--preset`, `--config`, `--set`), as the stats report them
    pub config: irrcache_reference::config::Config,
}

/// The irradiance-cache settings of `--method ic`.
#[derive(Clone, Debug, Default)]
pub struct IcOptions {
    pub build: BuildParams,
    pub save: Option<PathBuf>,
    pub load: Option<PathBuf>,
    pub dump: Option<PathBuf>,
    /// the final render's settings (ic/primary, light samples at a cached vertex)
    pub final_params: FinalParams,
    /// `ic.translational_scale` given: a lookup-time factor, so it also overrides a loaded cache's own
    pub translational_scale: Option<f32>,
    /// `anytime.build_share`: under a time budget, the share of it by which the build's passes stop
    pub build_share: f64,
    /// `anytime.refine_share`: the share of the time after the build that `ic/refine` takes (0: none)
    pub refine_share: f32,
    /// `anytime.densify_share`: with a time budget, the share of the refinement's time that densification may take
    pub densify_share: f32,
    /// `anytime.progressive`: under a time budget, refinement alternates with final-render passes
    /// (`pipeline::anytime_render`)
    pub progressive: bool,
    /// `anytime.balanced`: the progressive render refines by the error it removes (`pipeline::ImprovePlan::balanced`)
    pub balanced: bool,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct IcReport {
    pub loaded_from: Option<String>,
    pub records: usize,
    pub build: Option<BuildStats>,
    pub seconds_build: f64,
    /// the anytime cache's improvement after the build (`pipeline::improve_for_budget`; None without `anytime.refine_share`)
    pub improve: Option<crate::pipeline::ImproveStats>,
    pub seconds_render: f64,
    pub seconds_total: f64,
    pub lookups: u64,
    pub misses: u64,
    /// cached vertices served by the pixel's ic/primary interpolation (no octree walk)
    pub reused: u64,
    /// the ic/primary stage (one lookup per pixel), part of the final render's time
    pub seconds_primary: f64,
    pub final_params: FinalParams,
    pub mean_samples_per_record: f64,
    pub mean_samples_per_pixel: f64,
    /// the build's settings (None for a loaded cache: it was built with settings this run did not see)
    pub params: Option<BuildParams>,
    /// the cache's own record parameters (from the file for a loaded cache)
    pub cache_params: IcParams,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderStats {
    pub scene: String,
    pub scene_hash: String,
    pub method: Method,
    pub backend: Backend,
    pub caster: String,
    pub camera: String,
    pub budget: Budget,
    pub params: PtParams,
    /// every parameter of the run (`irrcache config` prints the same as TOML)
    pub config: irrcache_reference::config::Config,
    pub triangles: usize,
    pub lights: usize,
    pub load: LoadStats,
    pub seconds_load: f64,
    pub seconds_accel_build: f64,
    /// OpenImageDenoise on the final image (with `--denoise`; 0 otherwise)
    pub seconds_denoise: f64,
    /// the frame's size; `pt.width` × `pt.height` is the image's, smaller with `--crop`
    pub frame_width: u32,
    pub frame_height: u32,
    pub crop: Option<Window>,
    pub pt: PtStats,
    pub gpu: Option<GpuReport>,
    pub ic: Option<IcReport>,
    pub machine: Machine,
    /// a SIGINT stopped the final render: the image holds the samples it had (`pt.spp_mean`)
    pub interrupted: bool,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct GpuReport {
    pub device: String,
    pub scene_bytes: u64,
    pub bvh_nodes: usize,
    pub seconds_upload: f64,
    pub pt: GpuPtStats,
    /// GPU seconds per stage (timestamp queries where available): the §3.9 breakdown of the GPU's share
    pub stage_seconds: std::collections::BTreeMap<String, f64>,
}

pub struct Rendered {
    pub output: RenderOutput,
    pub stats: RenderStats,
    /// a `--crop` tile's place in the frame and its settings (written into the tile's EXR)
    pub tile: Option<TileInfo>,
    /// `--aov` layers: (layer name, image, channel names)
    pub aovs: Vec<(String, Image, &'static [&'static str])>,
}

/// The AOVs `render --aov` writes, with their EXR channels.
pub const AOVS: &[(&str, &[&str])] = &[("albedo", &["R", "G", "B"]), ("normal", &["X", "Y", "Z"]), ("depth", &["Z"])];

pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        None => Ok(Scene::cornell_box()),
        Some(p) => Ok(Scene::load(p)?),
    }
}

pub fn render(req: &RenderRequest, progress: &dyn Progress) -> Result<Rendered> {
    let resolved = backend::resolve(req.backend, req.adapter.as_deref(), req.quiet)?;
    if req.method == Method::Ic && matches!(resolved, Resolved::Gpu(_)) && !req.quiet {
        eprintln!("note: every IC stage runs on the GPU except insertion (k-NN, radius clamping, octree build), which stays on the CPU as in the paper");
    }
    if matches!(resolved, Resolved::Gpu(_)) && matches!(req.budget, Budget::Accuracy { .. }) {
        bail!("--accuracy (adaptive sampling) is not on the GPU backend in this build; use --spp or --time with --backend gpu, or --backend cpu");
    }
    let backend = resolved.backend();
    if req.method == Method::Pt && (req.ic.save.is_some() || req.ic.load.is_some() || req.ic.dump.is_some()) {
        bail!("--ic-save, --ic-load and --dump need --method ic");
    }
    if req.ic.load.is_some() && req.ic.dump.is_some() {
        bail!("--dump writes the build's images, and --ic-load builds nothing: use one or the other");
    }
    if req.width == 0 || req.height == Some(0) || req.width > 16384 || req.height.unwrap_or(1) > 16384 {
        bail!("image size must be between 1 and 16384 pixels per side");
    }
    for a in &req.aov {
        if !AOVS.iter().any(|(n, _)| n == a) {
            bail!(
                "--aov {a:?}: not an AOV this renderer writes (it writes {})",
                AOVS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            );
        }
    }
    if !req.aov.is_empty() && req.crop.is_some() {
        bail!("--aov writes whole-frame layers: not with --crop");
    }
    let t0 = Instant::now();
    let scene = load_scene(req.scene.as_deref())?;
    let seconds_load = t0.elapsed().as_secs_f64();
    let mut warnings = scene.stats.warnings.clone();
    if scene.cameras.is_empty() && req.camera.is_none() && req.lookat.is_none() {
        warnings.push("no camera in the scene; using a framing camera".into());
    }
    if req.strict && !warnings.is_empty() {
        bail!(
            "--strict: {}: {}{}",
            crate::reference::files::printable(&scene.name),
            crate::reference::files::printable(&warnings[0]),
            match warnings.len() {
                1 => String::new(),
                n => format!(" (and {} more warnings; without --strict they print)", n - 1),
            }
        );
    }
    // (printed under --quiet too: a warning says what the image lacks)
    for w in &warnings {
        eprintln!("warning: {}", crate::reference::files::printable(&format!("{}: {w}", scene.name)));
    }
    let camera = camera_override(scene.camera(req.camera.as_deref())?, req.lookat.as_deref(), req.fov)?;
    let (_, height) = camera.resolution(req.width, req.height).map_err(anyhow::Error::msg)?;
    crate::machine::check_render_memory(req.width, height, req.method == Method::Ic)?;
    let win = match req.crop {
        None => Window::full(req.width, height),
        Some(w) => {
            if !w.fits(req.width, height) {
                bail!("--crop {},{},{},{} is not a non-empty window of the {}x{} frame (x0 < x1 <= width, y0 < y1 <= height)", w.x0, w.y0, w.x1, w.y1, req.width, height);
            }
            // a tile must be the frame's pixels exactly: budgets and stages that look at the whole frame cannot
            if matches!(req.budget, Budget::Time { .. }) {
                bail!("--crop needs --spp or --accuracy: a time budget gives each tile different samples");
            }
            if req.method == Method::Ic && req.ic.load.is_none() {
                bail!("--crop with --method ic needs --ic-load: every tile must use the one cache built beforehand (render --method ic --ic-save FILE)");
            }
            if req.denoise {
                bail!("--crop and --denoise: the denoiser looks at whole frames; denoise the merged image instead");
            }
            if matches!(resolved, Resolved::Gpu(_)) {
                bail!("--crop runs on the CPU backend in this build (--backend cpu)");
            }
            w
        }
    };
    let t1 = Instant::now();
    let caster = accel::build(&scene, req.caster).context("building the ray caster")?;
    let seconds_accel_build = t1.elapsed().as_secs_f64();
    let lights = Lights::new(&scene);
    let ctx = PtContext { scene: &scene, lights: &lights, caster: caster.as_ref(), params: req.params, cache: None };
    // one upload serves the IC build and the final render
    let tu = Instant::now();
    let gpu_scene = match &resolved {
        Resolved::Gpu(g) => Some(GpuScene::upload(g, &scene)?),
        Resolved::Cpu => None,
    };
    let seconds_upload = tu.elapsed().as_secs_f64();
    let dev = match (&resolved, gpu_scene.as_ref()) {
        (Resolved::Gpu(g), Some(gs)) => Device::Gpu { ctx: g, scene: gs },
        _ => Device::Cpu,
    };
    let mut ic_report = None;
    let mut ic_cache = None;
    // the progressive render (anytime.progressive) improves the cache while it renders
    let mut progressive = None;
    let mut ic_fingerprint = None;
    // with --method ic, --time covers the build and the final render: the clock starts here
    let t_budget = Instant::now();
    if req.method == Method::Ic {
        let tb = Instant::now();
        let mut build_stats = None;
        let mut bp = req.ic.build.clone();
        bp.ic.seed = req.params.seed;
        // a time budget: the passes stop by a share of it, so that a short budget still leaves the final render time
        bp = pipeline::build_params_for(&bp, req.budget, req.ic.build_share);
        let mut c = match &req.ic.load {
            Some(p) => {
                progress.start(1, "ic: loading the cache");
                let mut c = ic_file::load(p, scene.hash)?;
                progress.finish();
                if let Some(s) = req.ic.translational_scale {
                    c.params.translational_scale = s;
                    c.params.translational_fit = false;
                }
                ic_file::check_against_scene(&c, lights.scene_radius)
                    .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
                if c.params.gather > 0 && c.params.gather >= req.params.max_diffuse_bounces {
                    bail!("{}: a final gather of {} bounces, and pt.max_diffuse_bounces is {}: the cache would add light the path tracer leaves out", p.display(), c.params.gather, req.params.max_diffuse_bounces);
                }
                c
            }
            None => {
                let (c, _g, st) = pipeline::build_cache(
                    dev,
                    &ctx,
                    View::new(&camera, req.width, height),
                    &bp,
                    req.ic.dump.as_deref(),
                    progress,
                )?;
                build_stats = Some(st);
                c
            }
        };
        let seconds_build = tb.elapsed().as_secs_f64();
        // the anytime cache: refinement takes its share of what is left after the build (a crop's tiles must share
        // one cache as loaded, so they refine nothing)
        let share = if req.crop.is_some() { 0.0 } else { req.ic.refine_share };
        let bs = build_stats.as_ref();
        let cache = &mut c;
        let plan = pipeline::ImprovePlan {
            budget: req.budget,
            started: t_budget,
            share,
            densify_share: req.ic.densify_share,
            build_seconds: bs.map_or(seconds_build, |b| b.seconds_total),
            seconds_per_ray: bs.and_then(pipeline::evaluation_rate),
            balanced: req.ic.balanced,
        };
        let anytime = pipeline::runs_progressive(req.ic.progressive, &plan, cache, req.ic.final_params);
        let improve = if anytime {
            progressive = Some((plan, bp.clone()));
            None
        } else {
            pipeline::improve_for_budget(dev, &ctx, View::new(&camera, req.width, height), &bp, cache, &plan, progress)?
        };
        if let (Some(p), false) = (&req.ic.save, anytime) {
            ic_file::save(p, cache, scene.hash)?;
        }
        ic_report = Some(IcReport {
            loaded_from: req.ic.load.as_ref().map(|p| p.display().to_string()),
            records: cache.records.len(),
            mean_samples_per_record: irrcache_reference::ic::refine::mean_samples(cache),
            build: build_stats,
            seconds_build,
            improve,
            seconds_render: 0.0,
            seconds_total: 0.0,
            lookups: 0,
            misses: 0,
            reused: 0,
            seconds_primary: 0.0,
            final_params: req.ic.final_params,
            mean_samples_per_pixel: 0.0,
            // a loaded cache was built with settings this run did not see: report the file's own
            params: req.ic.load.is_none().then_some(bp),
            cache_params: cache.params,
        });
        ic_fingerprint = req.crop.map(|_| ic_file::fingerprint(cache, scene.hash));
        ic_cache = Some(c);
    }
    let fp = req.ic.final_params;
    // the final render gets what the build left of --time
    let budget = match (req.method, req.budget) {
        (Method::Ic, Budget::Time { seconds, max_spp }) => {
            let used = t_budget.elapsed().as_secs_f64();
            let built_in = ic_report.as_ref().map_or(used, |r| r.seconds_build);
            if used >= seconds && built_in < seconds {
                // the cache's improvement overran its share (a densification took longer than predicted): one
                // sample per pixel still makes the image, a little late, rather than no image
                if !req.quiet {
                    eprintln!("warning: the irradiance cache's build and improvement took {used:.2} s of the --time {seconds} s budget; the final render takes 1 sample per pixel");
                }
                Budget::Spp(1)
            } else if used >= seconds {
                bail!("the irradiance cache build took {used:.2} s, all of the --time {seconds} s budget (which covers the build and the final render): give more time, a cheaper build (ic.accuracy, ic.initial_rays, build.max_passes) or --ic-load a saved cache");
            } else {
                Budget::Time { seconds: seconds - used, max_spp }
            }
        }
        (_, b) => b,
    };
    let mut gpu_report = None;
    if req.denoise && !crate::denoise::available() {
        bail!("--denoise needs OpenImageDenoise: this build has no `denoise` feature");
    }
    // Ctrl-C during the CPU's final render finishes the image with the samples so far (written, flagged, exit
    // 130); not for a tile (tiles must be whole to merge) nor on the GPU (its dispatches do not poll)
    let gentle = matches!(dev, pipeline::Device::Cpu) && req.crop.is_none();
    crate::reference::files::stop_on_interrupt(gentle);
    let view = View::new(&camera, req.width, height);
    let was_progressive = progressive.is_some();
    let rendered = match (progressive, ic_cache.as_mut()) {
        (Some((plan, bp)), Some(c)) => {
            let job = pipeline::AnytimeJob { view, bp: &bp, fp, plan };
            let r = pipeline::anytime_render(dev, &ctx, c, &job, &mut |_, _, _| {}, progress);
            r.map(|(out, improve)| {
                if let Some(rep) = ic_report.as_mut() {
                    rep.improve = Some(improve);
                    rep.mean_samples_per_record = irrcache_reference::ic::refine::mean_samples(c);
                }
                // the passes' own statistics, as a GPU render reports them
                let gst = matches!(dev, Device::Gpu { .. }).then(|| irrcache_gpu::stages::GpuPtStats {
                    width: out.stats.width,
                    height: out.stats.height,
                    spp: out.stats.spp_min,
                    seconds_wall: out.stats.seconds_render - out.stats.seconds_primary,
                    rays_closest: out.stats.rays_closest,
                    rays_shadow: out.stats.rays_shadow,
                    rays_per_second: out.stats.rays_per_second,
                    samples_per_second: out.stats.samples_per_second,
                    ic_lookups: out.stats.ic_lookups,
                    ic_misses: out.stats.ic_misses,
                    ic_reused: out.stats.ic_reused,
                    seconds_primary: out.stats.seconds_primary,
                    ..Default::default()
                });
                (out, gst)
            })
        }
        (_, c) => pipeline::final_render(dev, &ctx, c.map(|c| (&*c, fp)), view, win, budget, progress),
    };
    if let (Some(p), Some(c), true) = (&req.ic.save, ic_cache.as_ref(), rendered.is_ok() && was_progressive) {
        ic_file::save(p, c, scene.hash)?;
    }
    let interrupted = crate::reference::files::disarm_interrupt() && gentle;
    let (mut output, gpu_stats) = rendered?;
    if let (Some(st), Resolved::Gpu(gctx), Some(gs)) = (gpu_stats, &resolved, gpu_scene.as_ref()) {
        gpu_report = Some(GpuReport {
            device: gctx.describe(),
            scene_bytes: gs.bytes,
            bvh_nodes: gs.nodes,
            seconds_upload,
            pt: st,
            stage_seconds: gctx.stage_seconds.lock().unwrap().clone(),
        });
    }
    // the audit's PT + OIDN / IC + OIDN: the RT filter with first-hit albedo and normal AOVs (the variance image
    // stays the noisy estimate's)
    let mut seconds_denoise = 0.0;
    if req.denoise {
        let td = Instant::now();
        let (albedo, normal) = crate::denoise::aovs(&scene, caster.as_ref(), &camera, req.width, height);
        output.image = crate::denoise::denoise(&output.image, &albedo, &normal)?;
        seconds_denoise = td.elapsed().as_secs_f64();
    }
    if let Some(r) = ic_report.as_mut() {
        r.seconds_primary = output.stats.seconds_primary;
        r.seconds_render = output.stats.seconds_render;
        r.seconds_total = r.seconds_build + r.improve.as_ref().map_or(0.0, |i| i.seconds) + r.seconds_render;
        r.lookups = output.stats.ic_lookups;
        r.misses = output.stats.ic_misses;
        r.reused = output.stats.ic_reused;
        // a loaded cache that misses most lookups was built for another view: its records do not cover this one
        if let Some(from) = &r.loaded_from {
            if !req.quiet && r.lookups > 0 && r.misses * 2 > r.lookups {
                eprintln!(
                    "warning: {:.0} % of the cache's lookups missed (path traced instead): {} was built for another camera or image size, so it covers little of this view",
                    100.0 * r.misses as f64 / r.lookups as f64,
                    crate::reference::files::printable(from)
                );
            }
        }
        r.mean_samples_per_pixel = output.stats.spp_mean;
    }
    let stats = RenderStats {
        scene: scene.name.clone(),
        scene_hash: format!("{:016x}", scene.hash),
        method: req.method,
        backend,
        caster: caster.name().to_string(),
        camera: camera.name.clone(),
        budget: req.budget,
        params: req.params,
        config: req.config.clone(),
        triangles: scene.triangles.len(),
        lights: lights.list.len(),
        load: scene.stats.clone(),
        seconds_load,
        seconds_accel_build,
        seconds_denoise,
        frame_width: req.width,
        frame_height: height,
        crop: req.crop,
        pt: output.stats.clone(),
        gpu: gpu_report,
        ic: ic_report,
        machine: describe(),
        interrupted,
    };
    let tile = req.crop.map(|w| TileInfo {
        x0: w.x0,
        y0: w.y0,
        frame_width: req.width,
        frame_height: height,
        settings: tile_settings(&stats, ic_fingerprint),
    });
    // the first-hit layers asked for, in the order asked
    let mut aovs = Vec::new();
    if !req.aov.is_empty() {
        let (albedo, normal, depth) = crate::denoise::first_hit(&scene, caster.as_ref(), &camera, req.width, height);
        for name in &req.aov {
            let (_, chans) = AOVS.iter().find(|(n, _)| n == name).expect("checked before the render");
            let img = match name.as_str() {
                "albedo" => albedo.clone(),
                "normal" => normal.clone(),
                _ => depth.clone(),
            };
            aovs.push((name.clone(), img, *chans));
        }
    }
    Ok(Rendered { output, stats, tile, aovs })
}

/// What must be equal for tiles to belong to one frame: the scene, camera, method, budget, path-tracing and
/// final-render settings, the caster and the cache's contents (the crop itself and the thread count are not).
fn tile_settings(s: &RenderStats, cache: Option<u32>) -> String {
    serde_json::json!({
        "scene_hash": s.scene_hash, "camera": s.camera, "method": s.method, "backend": s.backend, "caster": s.caster,
        "budget": s.budget, "params": s.params,
        "final_params": s.ic.as_ref().map(|i| i.final_params), "cache_crc32": cache.map(|c| format!("{c:08x}")),
    })
    .to_string()
}

/// The EXR attribute of an image a SIGINT cut short.
pub const INTERRUPTED_NOTE: &str = "irrcache.interrupted";

/// Write the outputs; each file whole or not at all. Outputs are validated before anything is written.
pub fn write_outputs(r: &Rendered, exr: &Path, png: Option<&Path>, exposure: f32, stats: Option<&Path>) -> Result<()> {
    for p in [Some(exr), png, stats].into_iter().flatten() {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            bail!("output directory {} does not exist", dir.display());
        }
    }
    match &r.tile {
        Some(t) => r.output.image.write_exr_tile(exr, t)?,
        // an interrupted image says so in its header (and in the stats)
        None if r.stats.interrupted => r.output.image.write_exr_noted(
            exr,
            &[(INTERRUPTED_NOTE, &format!("stopped by SIGINT at {:.1} spp mean", r.stats.pt.spp_mean))],
        )?,
        None if !r.aovs.is_empty() => {
            let extra: Vec<(&str, &Image, &[&str])> = r.aovs.iter().map(|(n, i, c)| (n.as_str(), i, *c)).collect();
            r.output.image.write_exr_layers(exr, &extra)?
        }
        None => r.output.image.write_exr(exr)?,
    }
    if let Some(p) = png {
        r.output.image.write_png(p, exposure)?;
    }
    if let Some(p) = stats {
        write_file_atomic(p, serde_json::to_string_pretty(&r.stats)?.as_bytes())?;
    }
    Ok(())
}

pub fn read_image(p: &Path) -> Result<Image> {
    Ok(Image::read_exr(p)?)
}

/// `--lookat EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]` and `--fov` applied to the scene's camera.
pub fn camera_override(
    cam: irrcache_reference::scene::Camera,
    lookat: Option<&str>,
    fov: Option<f32>,
) -> Result<irrcache_reference::scene::Camera> {
    use irrcache_reference::glam::Vec3;
    let mut cam = cam;
    if let Some(s) = lookat {
        let v: Vec<f32> = s
            .split(',')
            .map(|t| t.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow::anyhow!("--lookat {s:?}: expected 6 or 9 numbers EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]"))?;
        let (eye, target, up) = match v[..] {
            [a, b, c, d, e, f] => (Vec3::new(a, b, c), Vec3::new(d, e, f), Vec3::Y),
            [a, b, c, d, e, f, g, h, i] => (Vec3::new(a, b, c), Vec3::new(d, e, f), Vec3::new(g, h, i)),
            _ => bail!("--lookat {s:?}: expected 6 or 9 numbers EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ], got {}", v.len()),
        };
        cam = cam.looking_at(eye, target, up).map_err(|e| anyhow::anyhow!("--lookat {s:?}: {e}"))?;
        // (the name goes into the stats and a tile's settings: tiles of other views must not merge)
        cam.name = format!("lookat {}", v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","));
    }
    if let Some(f) = fov {
        if !(f > 0.0 && f < 180.0) {
            bail!("--fov {f}: the vertical field of view must be above 0 and below 180 degrees");
        }
        cam.yfov = f.to_radians();
        cam.name = format!("{} fov {f}", cam.name);
    }
    Ok(cam)
}
