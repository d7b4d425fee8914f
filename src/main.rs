//! The `irrcache` command line (docs/cli-contract.md in the shared docs lists the promised flags).
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use irrcache::backend::Backend;
use irrcache::render::{self, Method, RenderRequest};
use irrcache::reference::{accel::CasterKind, metrics, pt::{Budget, PtParams}};
use irrcache::reference::{files::human_bytes, image::Image};
use std::path::PathBuf;

/// Two images, their difference and FLIP's working images: bytes per pixel of `compare`.
const COMPARE_BYTES_PER_PIXEL: u64 = 64;

#[derive(Parser)]
#[command(name = "irrcache", version, about = "GPU-friendly irradiance caching renderer, with a CPU reference path tracer")]
struct Cli {
    /// worker threads (default: all cores)
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// memory a scene, an image or a cache may plan to use, e.g. 4G, 512M (default: 3/4 of the machine's memory
    /// or address-space limit); larger inputs are refused before allocating
    #[arg(long, global = true)]
    max_memory: Option<String>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Render a glTF 2.0 scene (no SCENE: the built-in Cornell box)
    Render(RenderArgs),
    /// Compare two EXR images: PSNR (linear [0,1] and 8-bit sRGB), RMSE, relative MSE, mean FLIP
    Compare(CompareArgs),
    /// Benchmarks
    #[command(subcommand)]
    Bench(BenchCmd),
    /// Speed against accuracy: PT and IC ladders against a converged reference; report.md/json and charts
    Audit(AuditArgs),
    /// Rebuild an audit's report.html from its report.json and the images beside it (no rendering)
    Report(ReportArgs),
}

#[derive(Args)]
struct ReportArgs {
    /// the audit's output folder (the `--out` of `irrcache audit`): reads DIR/report.json, writes DIR/report.html
    dir: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Sampler {
    Stratified,
    Independent,
}

#[derive(Args)]
struct AuditArgs {
    /// scenes (default: the fixture scenes)
    scenes: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "cpu")]
    backend: Backend,
    #[arg(long)]
    adapter: Option<String>,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 64)]
    width: u32,
    /// spp of the converged PT reference (cached in OUT)
    #[arg(long, default_value_t = 2048)]
    ref_spp: u32,
    /// PT ladder, spp
    #[arg(long, value_delimiter = ',', default_value = "4,16,64,256")]
    pt_spp: Vec<u32>,
    /// IC ladder: record accuracy:final spp
    #[arg(long, value_delimiter = ',', default_value = "0.4:4,0.2:16,0.1:64")]
    ic: Vec<String>,
    /// lookups for Table 1 (0: skip)
    #[arg(long, default_value_t = 100_000)]
    lookups: usize,
    #[command(flatten)]
    final_args: FinalArgs,
    #[arg(short, long)]
    quiet: bool,
}

/// The IC final render's settings (render and audit).
#[derive(Args)]
struct FinalArgs {
    /// light samples (shadow rays) at a vertex whose indirect light comes from the cache (>= 1)
    #[arg(long, default_value_t = 4)]
    ic_light_samples: u32,
    /// look the cache up at every camera sample instead of reusing the pixel's interpolation (ic/primary)
    #[arg(long)]
    ic_no_primary: bool,
}

impl FinalArgs {
    fn params(&self) -> Result<irrcache_reference::ic::primary::FinalParams> {
        if self.ic_light_samples == 0 || self.ic_light_samples > 1024 {
            bail!("--ic-light-samples must be between 1 and 1024 (got {})", self.ic_light_samples);
        }
        Ok(irrcache_reference::ic::primary::FinalParams { primary: !self.ic_no_primary, light_samples: self.ic_light_samples })
    }
}

#[derive(Args)]
struct RenderArgs {
    scene: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "pt")]
    method: Method,
    #[arg(long, value_enum, default_value = "cpu")]
    backend: Backend,
    /// GPU adapter name (GPU backend)
    #[arg(long)]
    adapter: Option<String>,
    /// CPU ray caster: embree (default where built) or obvhs
    #[arg(long)]
    caster: Option<String>,
    #[arg(long, default_value_t = 512)]
    width: u32,
    /// default: from the camera's aspect ratio, else square
    #[arg(long)]
    height: Option<u32>,
    /// camera node name (default: the first camera node)
    #[arg(long)]
    camera: Option<String>,
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// samples per pixel (default 32 when no other budget is given)
    #[arg(long, conflicts_with_all = ["time", "accuracy"])]
    spp: Option<u32>,
    /// time budget in seconds (progressive passes)
    #[arg(long, conflicts_with = "accuracy")]
    time: Option<f64>,
    /// adaptive: stop a pixel when its relative standard error is below A (e.g. 0.05)
    #[arg(long)]
    accuracy: Option<f32>,
    #[arg(long, default_value_t = 4096)]
    max_spp: u32,
    #[arg(long, default_value_t = 16)]
    min_spp: u32,
    /// light reaches the camera after the primary hit plus this many diffuse bounces
    #[arg(long, default_value_t = 2)]
    max_diffuse_bounces: u32,
    /// denoise the final image with OpenImageDenoise (RT filter, first-hit albedo + normal AOVs): PT + OIDN, IC + OIDN
    #[arg(long)]
    denoise: bool,
    /// random numbers of a camera path's first vertex (jitter, light samples, BSDF direction): stratified
    /// (Owen-scrambled Sobol per pixel) or independent (PCG4D, like every later vertex)
    #[arg(long, value_enum, default_value = "stratified")]
    sampler: Sampler,
    /// total path vertices (specular chains)
    #[arg(long, default_value_t = 16)]
    max_depth: u32,
    /// output EXR (linear); default: <scene>.exr
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// output PNG (sRGB); default: beside the EXR
    #[arg(long)]
    png: Option<PathBuf>,
    /// exposure in stops for the PNG
    #[arg(long, default_value_t = 0.0)]
    exposure: f32,
    /// stats JSON
    #[arg(long)]
    stats: Option<PathBuf>,
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    ic: IcArgs,
}

/// Irradiance-cache parameters (`--method ic`)
#[derive(Args)]
struct IcArgs {
    /// record evaluation accuracy (odd/even relative error; the paper: 0.1)
    #[arg(long, default_value_t = 0.2)]
    ic_accuracy: f32,
    #[arg(long, default_value_t = 20)]
    ic_max_passes: u32,
    #[arg(long, default_value_t = 100)]
    ic_min_candidates: u32,
    /// Tabellion–Lamorlette κ
    #[arg(long, default_value_t = 1.0)]
    ic_kappa: f32,
    /// T&L radius = this × harmonic mean distance (before clamping)
    #[arg(long, default_value_t = 0.5)]
    ic_radius_scale: f32,
    /// radius bounds in pixel footprints
    #[arg(long, default_value_t = 1.5)]
    ic_min_spacing: f32,
    #[arg(long, default_value_t = 20.0)]
    ic_max_spacing: f32,
    /// validity-radius clamping: k directional neighbours (0 = off)
    #[arg(long, default_value_t = 5)]
    ic_clamp_k: u32,
    /// validity-radius clamping: minimum angle between neighbour directions [degrees]
    #[arg(long, default_value_t = 30.0)]
    ic_clamp_angle: f32,
    /// turn Křivánek neighbour clamping off
    #[arg(long)]
    ic_no_neighbour_clamping: bool,
    /// turn irradiance gradients off
    #[arg(long)]
    ic_no_gradients: bool,
    /// hemisphere rays of the first evaluation round (the paper: 1024)
    #[arg(long, default_value_t = 256)]
    ic_rays: u32,
    /// the largest evaluation round
    #[arg(long, default_value_t = 65536)]
    ic_max_rays: u32,
    /// eye paths per pixel of the world-space stage
    #[arg(long, default_value_t = 0.25)]
    ic_world_paths: f32,
    /// write the build's images (G-buffer, discontinuity pyramids, dither masks, record positions) here
    #[arg(long)]
    dump: Option<PathBuf>,
    /// save the built cache
    #[arg(long)]
    ic_save: Option<PathBuf>,
    /// load a cache instead of building one (refused if it was built for another scene)
    #[arg(long, conflicts_with = "ic_save")]
    ic_load: Option<PathBuf>,
    #[command(flatten)]
    final_args: FinalArgs,
}

impl IcArgs {
    fn options(&self) -> Result<irrcache::render::IcOptions> {
        use irrcache::reference::ic::build::BuildParams;
        if !(self.ic_accuracy > 0.0) || !(self.ic_kappa > 0.0) || !(self.ic_radius_scale > 0.0) || !(self.ic_min_spacing > 0.0) || self.ic_max_spacing < self.ic_min_spacing {
            bail!("IC parameters out of range: --ic-accuracy, --ic-kappa, --ic-radius-scale, --ic-min-spacing must be > 0 and --ic-max-spacing >= --ic-min-spacing");
        }
        let mut b = BuildParams::default();
        b.ic.accuracy = self.ic_accuracy;
        b.ic.kappa = self.ic_kappa;
        b.ic.radius_scale = self.ic_radius_scale;
        b.ic.validity_clamping = self.ic_clamp_k > 0;
        b.ic.clamp_k = self.ic_clamp_k.max(1);
        b.ic.clamp_angle_deg = self.ic_clamp_angle;
        b.ic.neighbour_clamping = !self.ic_no_neighbour_clamping;
        b.ic.gradients = !self.ic_no_gradients;
        b.ic.initial_rays = self.ic_rays.max(64).next_power_of_two();
        b.ic.max_round_rays = self.ic_max_rays.max(b.ic.initial_rays);
        b.max_passes = self.ic_max_passes;
        b.min_candidates = self.ic_min_candidates;
        b.r_min_px = self.ic_min_spacing;
        b.r_max_px = self.ic_max_spacing;
        b.world.paths_per_pixel = self.ic_world_paths;
        Ok(irrcache::render::IcOptions { build: b, save: self.ic_save.clone(), load: self.ic_load.clone(), dump: self.dump.clone(), final_params: self.final_args.params()? })
    }
}

#[derive(Args)]
struct CompareArgs {
    a: PathBuf,
    /// the reference
    b: PathBuf,
    /// write |A−B|×scale as a PNG
    #[arg(long)]
    diff: Option<PathBuf>,
    #[arg(long, default_value_t = 16.0)]
    scale: f32,
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Mrays/s (primary, diffuse, shadow) of each CPU ray caster, and the PT's share of time outside ray queries
    Rays {
        scene: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        #[arg(long, default_value_t = 512)]
        width: u32,
        #[arg(long)]
        height: Option<u32>,
        #[arg(long)]
        camera: Option<String>,
        /// spp of the single-threaded PT run used for the time-outside-rays share
        #[arg(long, default_value_t = 4)]
        pt_spp: u32,
        #[arg(long)]
        adapter: Option<String>,
        /// skip the CPU casters (GPU runs on big images)
        #[arg(long)]
        gpu_only: bool,
        #[arg(long)]
        json: bool,
    },
    /// The paper's Table 1: 1M irradiance-cache lookups with validity-radius clamping off vs on
    Lookups {
        scene: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        #[arg(long, default_value_t = 256)]
        width: u32,
        #[arg(long)]
        height: Option<u32>,
        #[arg(long)]
        camera: Option<String>,
        /// a record at every N-th pixel in x and y (a dense batch, as the first pass inserts)
        #[arg(long, default_value_t = 2)]
        stride: u32,
        #[arg(long, default_value_t = 1_000_000)]
        lookups: usize,
        /// hemisphere rays per record (radii only; the reference uses 4×)
        #[arg(long, default_value_t = 256)]
        rays: u32,
        #[arg(long)]
        json: bool,
    },
}

fn caster_kind(s: Option<&str>) -> Result<CasterKind> {
    match s {
        None => Ok(CasterKind::default_kind()),
        Some(s) => CasterKind::parse(s).with_context(|| format!("unknown ray caster {s:?} (embree, obvhs, brute)")),
    }
}

/// `4G`, `512M`, `64K` or bytes.
fn parse_bytes(s: &str) -> Result<u64> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => (&t[..i], match c.to_ascii_uppercase() {
            'K' => 1u64 << 10,
            'M' => 1 << 20,
            'G' => 1 << 30,
            'T' => 1 << 40,
            _ => bail!("--max-memory {s:?}: expected a number of bytes with an optional K, M, G or T"),
        }),
        _ => (t, 1),
    };
    let v: f64 = num.trim().parse().map_err(|_| anyhow::anyhow!("--max-memory {s:?}: expected a number of bytes with an optional K, M, G or T"))?;
    let b = v * mul as f64;
    if !(b.is_finite() && b >= (1u64 << 20) as f64 && b < 1e18) {
        bail!("--max-memory {s:?} is out of range (1M to 1e18 bytes)");
    }
    Ok(b as u64)
}

/// The largest image side, spp, ray counts the CLI accepts.
const MAX_SIDE: u32 = irrcache::reference::image::MAX_SIDE;
const MAX_SPP: u32 = 1 << 20;
const MAX_RAYS: u32 = 1 << 20;

fn within<T: PartialOrd + std::fmt::Display + Copy>(name: &str, v: T, lo: T, hi: T) -> Result<()> {
    if !(v >= lo && v <= hi) {
        bail!("{name} {v} is out of range ({lo} to {hi})");
    }
    Ok(())
}

/// A finite number in (lo, hi] (lo exclusive).
fn above(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !(v.is_finite() && v > lo && v <= hi) {
        bail!("{name} {v} is out of range (above {lo}, at most {hi})");
    }
    Ok(())
}

/// Every numeric flag, range-checked in one place before any work (one line, exit 1): nothing downstream
/// overflows, divides by zero or allocates from an unchecked number.
fn check_ranges(cli: &Cli) -> Result<()> {
    if let Some(t) = cli.threads {
        within("--threads", t, 1, 4096)?;
    }
    match &cli.cmd {
        Cmd::Render(a) => {
            within("--width", a.width, 1, MAX_SIDE)?;
            if let Some(h) = a.height {
                within("--height", h, 1, MAX_SIDE)?;
            }
            if let Some(n) = a.spp {
                within("--spp", n, 1, MAX_SPP)?;
            }
            if let Some(t) = a.time {
                above("--time", t, 0.0, 1e7)?;
            }
            if let Some(x) = a.accuracy {
                if !(x > 0.0 && x < 1.0) {
                    bail!("--accuracy {x} must be in (0, 1), e.g. 0.05");
                }
            }
            within("--max-spp", a.max_spp, 1, MAX_SPP)?;
            within("--min-spp", a.min_spp, 1, a.max_spp)?;
            within("--max-diffuse-bounces", a.max_diffuse_bounces, 0, 64)?;
            within("--max-depth", a.max_depth, 1, 1024)?;
            if !a.exposure.is_finite() {
                bail!("--exposure {} is not a finite number of stops", a.exposure);
            }
            within("--exposure", a.exposure, -64.0, 64.0)?;
            let ic = &a.ic;
            above("--ic-accuracy", ic.ic_accuracy as f64, 0.0, 1.0)?;
            within("--ic-max-passes", ic.ic_max_passes, 1, 1000)?;
            within("--ic-min-candidates", ic.ic_min_candidates, 0, 1 << 24)?;
            above("--ic-kappa", ic.ic_kappa as f64, 0.0, 100.0)?;
            above("--ic-radius-scale", ic.ic_radius_scale as f64, 0.0, 1000.0)?;
            above("--ic-min-spacing", ic.ic_min_spacing as f64, 0.0, MAX_SIDE as f64)?;
            above("--ic-max-spacing", ic.ic_max_spacing as f64, 0.0, MAX_SIDE as f64)?;
            within("--ic-clamp-k", ic.ic_clamp_k, 0, 64)?;
            if !ic.ic_clamp_angle.is_finite() {
                bail!("--ic-clamp-angle {} is not a finite angle", ic.ic_clamp_angle);
            }
            within("--ic-clamp-angle", ic.ic_clamp_angle, 0.0, 180.0)?;
            within("--ic-rays", ic.ic_rays, 1, MAX_RAYS)?;
            within("--ic-max-rays", ic.ic_max_rays, 1, MAX_RAYS)?;
            above("--ic-world-paths", ic.ic_world_paths as f64, 0.0, 64.0)?;
        }
        Cmd::Compare(c) => above("--scale", c.scale as f64, 0.0, 1e9)?,
        Cmd::Bench(BenchCmd::Rays { width, height, pt_spp, .. }) => {
            within("--width", *width, 1, MAX_SIDE)?;
            if let Some(h) = height {
                within("--height", *h, 1, MAX_SIDE)?;
            }
            within("--pt-spp", *pt_spp, 1, 4096)?;
        }
        Cmd::Bench(BenchCmd::Lookups { width, height, stride, lookups, rays, .. }) => {
            within("--width", *width, 1, MAX_SIDE)?;
            if let Some(h) = height {
                within("--height", *h, 1, MAX_SIDE)?;
            }
            within("--stride", *stride, 1, MAX_SIDE)?;
            within("--lookups", *lookups, 1, 1 << 30)?;
            within("--rays", *rays, 1, MAX_RAYS)?;
        }
        Cmd::Audit(a) => {
            within("--width", a.width, 8, 4096)?;
            within("--ref-spp", a.ref_spp, 1, MAX_SPP)?;
            for &n in &a.pt_spp {
                within("--pt-spp", n, 1, MAX_SPP)?;
            }
            within("--lookups", a.lookups, 0, 1 << 30)?;
            for x in &a.ic {
                let (acc, spp) = x.split_once(':').with_context(|| format!("--ic {x}: expected accuracy:spp, e.g. 0.1:64"))?;
                let acc: f64 = acc.parse().with_context(|| format!("--ic {x}: accuracy"))?;
                let spp: u32 = spp.parse().with_context(|| format!("--ic {x}: spp"))?;
                above("--ic accuracy", acc, 0.0, 1.0)?;
                within("--ic spp", spp, 1, MAX_SPP)?;
            }
        }
        Cmd::Report(_) => {}
    }
    Ok(())
}

/// Output paths resolved and validated before any work (folder exists and is writable; target absent, a regular
/// file or a symlink to one), and pairwise different: no output overwrites another or an input.
fn check_outputs(outputs: &[(&str, Option<&std::path::Path>)], inputs: &[(&str, Option<&std::path::Path>)]) -> Result<()> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (what, p) in outputs {
        let Some(p) = p else { continue };
        let r = irrcache::reference::files::resolve_output(p, true).map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
        if let Some((other, _)) = seen.iter().find(|(_, q)| *q == r) {
            bail!("{what} {} is the same file as {other}; give each output its own path", p.display());
        }
        seen.push((what, r));
    }
    for (what, p) in inputs {
        let Some(p) = p else { continue };
        let Ok(r) = std::fs::canonicalize(p) else { continue };
        if let Some((other, _)) = seen.iter().find(|(_, q)| *q == r) {
            bail!("{other} would overwrite the {what} {}", p.display());
        }
    }
    Ok(())
}

/// Standard output that ends quietly when the reader has gone (`irrcache compare … | head`).
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write;
        writeln!(std::io::stdout().lock(), $($t)*).map_err(anyhow::Error::from)?
    }};
}

fn run(cli: Cli) -> Result<()> {
    check_ranges(&cli)?;
    if let Some(m) = &cli.max_memory {
        irrcache::reference::files::set_memory_limit(parse_bytes(m)?);
    }
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global().ok();
    }
    match cli.cmd {
        Cmd::Render(a) => {
            if a.adapter.is_some() && a.backend == Backend::Cpu && !a.quiet {
                eprintln!("note: --adapter is ignored with --backend cpu");
            }
            let budget = match (a.spp, a.time, a.accuracy) {
                (Some(n), _, _) => Budget::Spp(n),
                (_, Some(t), _) => {
                    if !(t > 0.0 && t.is_finite()) {
                        bail!("--time must be a positive number of seconds");
                    }
                    Budget::Time { seconds: t, max_spp: a.max_spp }
                }
                (_, _, Some(acc)) => {
                    if !(acc > 0.0 && acc < 1.0) {
                        bail!("--accuracy must be in (0, 1), e.g. 0.05");
                    }
                    Budget::Accuracy { accuracy: acc, min_spp: a.min_spp, max_spp: a.max_spp }
                }
                _ => Budget::Spp(32),
            };
            let req = RenderRequest {
                scene: a.scene.clone(),
                camera: a.camera.clone(),
                method: a.method,
                backend: a.backend,
                adapter: a.adapter.clone(),
                caster: caster_kind(a.caster.as_deref())?,
                width: a.width,
                height: a.height,
                budget,
                params: PtParams { max_diffuse_bounces: a.max_diffuse_bounces, max_depth: a.max_depth.max(1), seed: a.seed, stratified: a.sampler == Sampler::Stratified, ..PtParams::default() },
                quiet: a.quiet,
                ic: a.ic.options()?,
                denoise: a.denoise,
            };
            let stem = a.scene.as_ref().and_then(|p| p.file_stem()).map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "cornell-box".into());
            let exr = a.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.exr")));
            let png = a.png.clone().or_else(|| Some(exr.with_extension("png")));
            check_outputs(
                &[("the EXR output (-o)", Some(&exr)), ("the PNG output (--png)", png.as_deref()), ("--stats", a.stats.as_deref()), ("--ic-save", a.ic.ic_save.as_deref())],
                &[("scene", a.scene.as_deref()), ("--ic-load cache", a.ic.ic_load.as_deref())],
            )?;
            let progress = irrcache::progress::Reporter::new(a.quiet);
            let r = render::render(&req, &progress)?;
            render::write_outputs(&r, &exr, png.as_deref(), a.exposure, a.stats.as_deref())?;
            if !a.quiet {
                let s = &r.stats.pt;
                eprintln!(
                    "{}: {}x{}, {} triangles, {}, {:.2} s, {:.2} Mrays/s, {:.1} spp mean -> {}{}",
                    r.stats.scene,
                    s.width,
                    s.height,
                    r.stats.triangles,
                    r.stats.gpu.as_ref().map(|g| format!("GPU {}", g.device)).unwrap_or_else(|| format!("CPU via {}", r.stats.caster)),
                    s.seconds_render,
                    s.rays_per_second / 1e6,
                    s.spp_mean,
                    exr.display(),
                    png.map(|p| format!(", {}", p.display())).unwrap_or_default()
                );
                if let Some(ic) = &r.stats.ic {
                    eprintln!(
                        "  irradiance cache: {} records ({:.0} samples each), build {:.2} s, render {:.2} s, {} lookups, {} misses, {} reused (ic/primary)",
                        ic.records, ic.mean_samples_per_record, ic.seconds_build, ic.seconds_render, ic.lookups, ic.misses, ic.reused
                    );
                }
            }
            Ok(())
        }
        Cmd::Compare(c) => {
            check_outputs(&[("--diff", c.diff.as_deref())], &[("image", Some(&c.a)), ("reference image", Some(&c.b))])?;
            // both headers before any pixels: sizes that differ or do not fit the memory limit are refused first
            let (sa, sb) = (Image::exr_size(&c.a)?, Image::exr_size(&c.b)?);
            if sa != sb {
                bail!("image sizes differ: {}x{} ({}) vs {}x{} ({})", sa.0, sa.1, c.a.display(), sb.0, sb.1, c.b.display());
            }
            let need = sa.0 as u64 * sa.1 as u64 * COMPARE_BYTES_PER_PIXEL;
            let limit = irrcache::reference::files::memory_limit();
            if need > limit {
                bail!("comparing {}x{} images needs about {}, over the memory limit of {} (--max-memory)", sa.0, sa.1, human_bytes(need), human_bytes(limit));
            }
            let a = render::read_image(&c.a)?;
            let b = render::read_image(&c.b)?;
            let cmp = metrics::compare(&a, &b)?;
            if let Some(d) = &c.diff {
                metrics::difference(&a, &b, c.scale)?.write_png(d, 0.0)?;
            }
            if c.json {
                outln!("{}", serde_json::to_string_pretty(&cmp)?);
            } else {
                outln!("PSNR (linear, clamped to [0,1]): {:.2} dB", cmp.psnr_linear);
                outln!("PSNR (8-bit sRGB):               {:.2} dB", cmp.psnr_srgb8);
                outln!("RMSE (linear):                   {:.6}", cmp.rmse);
                outln!("relative MSE:                    {:.6}", cmp.rel_mse);
                outln!("mean FLIP:                       {:.5}", cmp.flip);
            }
            Ok(())
        }
        Cmd::Bench(BenchCmd::Rays { scene, backend, width, height, camera, pt_spp, adapter, gpu_only, json }) => {
            let resolved = irrcache::backend::resolve(backend, adapter.as_deref(), json)?;
            let scene = render::load_scene(scene.as_deref())?;
            let cam = scene.camera(camera.as_deref())?;
            let (_, h) = cam.resolution(width, height).map_err(anyhow::Error::msg)?;
            let gpu = match resolved {
                irrcache::backend::Resolved::Gpu(mut c) => {
                    c.trusted = true; // benchmarks run without runtime checks; the tests run with them
                    Some(irrcache::bench::gpu_rates(&c, &scene, &cam, width, h, pt_spp)?)
                }
                irrcache::backend::Resolved::Cpu => None,
            };
            let mut kinds = if gpu_only { vec![] } else { vec![CasterKind::Obvhs] };
            if cfg!(feature = "embree") && !gpu_only {
                kinds.insert(0, CasterKind::Embree);
            }
            let rates = irrcache::bench::ray_rates(&scene, &cam, width, h, &kinds)?;
            let shares: Vec<_> = kinds.iter().map(|&k| irrcache::bench::pt_share(&scene, &cam, width.min(256), (h * width.min(256) / width).max(1), pt_spp, k)).collect::<Result<_>>()?;
            let report = serde_json::json!({ "scene": scene.name, "triangles": scene.triangles.len(), "width": width, "height": h,
                "rates": rates, "pt_share": shares, "gpu": gpu, "machine": irrcache::machine::describe() });
            if json {
                outln!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                outln!("{} ({} triangles), {}x{}, {} threads", scene.name, scene.triangles.len(), width, h, rayon::current_num_threads());
                outln!("{:<8} {:>10} {:>12} {:>12} {:>12}", "caster", "build s", "primary M/s", "diffuse M/s", "shadow M/s");
                for r in &rates {
                    outln!("{:<8} {:>10.3} {:>12.2} {:>12.2} {:>12.2}", r.caster, r.build_seconds, r.primary_mrays_per_s, r.diffuse_mrays_per_s, r.shadow_mrays_per_s);
                }
                if rates.len() == 2 {
                    outln!("embree/obvhs: primary {:.2}x, diffuse {:.2}x", rates[0].primary_mrays_per_s / rates[1].primary_mrays_per_s, rates[0].diffuse_mrays_per_s / rates[1].diffuse_mrays_per_s);
                }
                for s in &shares {
                    outln!("PT ({}, 1 thread, {}x{} @ {} spp): {:.3} s, rays alone {:.3} s -> {:.0}% of PT time outside ray queries, {:.0} samples/s",
                        s.caster, s.width, s.height, s.spp, s.pt_seconds, s.ray_seconds, 100.0 * s.share_outside_rays, s.samples_per_second);
                }
                if let Some(g) = &gpu {
                    outln!("gpu {}: primary {:.1} M/s, diffuse {:.1} M/s, shadow {:.1} M/s; PT {}x{} @ {} spp: {:.2} M samples/s, {:.1} Mrays/s",
                        g.device, g.primary_mrays_per_s, g.diffuse_mrays_per_s, g.shadow_mrays_per_s, g.pt_width, g.pt_height, g.pt_spp, g.pt_samples_per_s / 1e6, g.pt_mrays_per_s);
                    if let Some(e) = rates.first() {
                        outln!("gpu/{}: primary {:.2}x, diffuse {:.2}x", e.caster, g.primary_mrays_per_s / e.primary_mrays_per_s, g.diffuse_mrays_per_s / e.diffuse_mrays_per_s);
                    }
                }
            }
            Ok(())
        }
        Cmd::Audit(a) => {
            let mut ic = Vec::new();
            for x in &a.ic {
                let (acc, spp) = x.split_once(':').with_context(|| format!("--ic {x}: expected accuracy:spp, e.g. 0.1:64"))?;
                ic.push((acc.parse::<f32>().with_context(|| format!("--ic {x}"))?, spp.parse::<u32>().with_context(|| format!("--ic {x}"))?));
            }
            let params = irrcache::audit::AuditParams { width: a.width.max(8), ref_spp: a.ref_spp.max(1), pt_ladder: a.pt_spp.clone(), ic_ladder: ic, lookups: a.lookups, seed: 0, final_params: a.final_args.params()? };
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
            let progress = irrcache::progress::Reporter::new(a.quiet);
            let r = irrcache::audit::audit(&scenes, &a.out, &params, a.backend, a.adapter.as_deref(), &progress, a.quiet)?;
            if !a.quiet {
                for sc in &r.scenes {
                    if let Some(t) = &sc.table2 {
                        eprintln!("{}: IC {:.2} s at {:.2} dB (png), PT needs {:.2} s for that: {:.2}x", sc.scene, t.total_seconds, t.psnr_srgb8, t.pt_seconds_same_psnr, t.acceleration);
                    }
                }
                eprintln!("audit: wrote {}", a.out.join("report.md").display());
            }
            Ok(())
        }
        Cmd::Report(a) => {
            let p = irrcache::report::write_html(&a.dir)?;
            eprintln!("report: wrote {}", p.display());
            Ok(())
        }
        Cmd::Bench(BenchCmd::Lookups { scene, backend, width, height, camera, stride, lookups, rays, json }) => {
            let resolved = irrcache::backend::resolve(backend, None, json)?;
            let gctx = match &resolved {
                irrcache::backend::Resolved::Gpu(c) => Some(c.as_ref()),
                irrcache::backend::Resolved::Cpu => None,
            };
            let scene = render::load_scene(scene.as_deref())?;
            let cam = scene.camera(camera.as_deref())?;
            let (_, h) = cam.resolution(width, height).map_err(anyhow::Error::msg)?;
            let b = irrcache::bench::lookups_on(&scene, &cam, width, h, stride.max(1), lookups, rays.max(64).next_power_of_two(), CasterKind::default_kind(), gctx)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&serde_json::json!({ "bench": b, "machine": irrcache::machine::describe() }))?);
            } else {
                outln!("{} {}x{}, a record every {} px, {} threads", b.scene, b.width, b.height, b.record_stride, rayon::current_num_threads());
                outln!("{:<10} {:>8} {:>9} {:>10} {:>10} {:>9} {:>9} {:>7} {:>9}", "clamping", "records", "lookups", "time ms", "ns/lookup", "visited", "used", "hits", "PSNR dB");
                for r in &b.runs {
                    outln!("{:<10} {:>8} {:>9} {:>10.1} {:>10.0} {:>9.1} {:>9.1} {:>6.1}% {:>9.2}", if r.validity_clamping { "on" } else { "off" }, r.records, r.lookups, r.seconds * 1e3, r.ns_per_lookup, r.visited_per_lookup, r.used_per_lookup, 100.0 * r.hit_rate, r.psnr_indirect);
                }
                outln!("lookup acceleration {:.2}x, PSNR cost {:.2} dB (indirect radiance vs direct evaluation)", b.speedup, b.psnr_cost_db);
                if let (Some(a), Some(c)) = (b.runs[0].gpu_ns_per_lookup, b.runs[1].gpu_ns_per_lookup) {
                    outln!("GPU: off {a:.1} ns/lookup, on {c:.1} ns/lookup: {:.2}x (max relative difference to the CPU {:.1e} / {:.1e})", a / c, b.runs[0].gpu_max_rel_diff.unwrap_or(0.0), b.runs[1].gpu_max_rel_diff.unwrap_or(0.0));
                }
            }
            Ok(())
        }
    }
}

fn main() {
    let cli = Cli::parse();
    // Mesa's Vulkan loader complains on every device open when XDG_RUNTIME_DIR is unset (CI, cron): give it one,
    // so error output stays one line. A new folder of our own (create_dir fails on anything already there),
    // removed again on exit.
    let mut xdg = None;
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join(format!("irrcache-xdg-{}", std::process::id()));
        let mut b = std::fs::DirBuilder::new();
        #[cfg(unix)]
        {
            use std::os::unix::fs::DirBuilderExt;
            b.mode(0o700);
        }
        if b.create(&d).is_ok() {
            std::env::set_var("XDG_RUNTIME_DIR", &d);
            xdg = Some(d);
        }
    }
    let r = run(cli);
    if let Some(d) = &xdg {
        let _ = std::fs::remove_dir_all(d);
    }
    if let Err(e) = r {
        // the reader of standard output went away (`| head`, `| true`): nothing to say, nothing failed here
        if e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)) {
            std::process::exit(0);
        }
        // one clear line naming the problem (with its causes)
        let mut msg = format!("irrcache: error: {e}");
        for c in e.chain().skip(1) {
            msg.push_str(&format!(": {c}"));
        }
        eprintln!("{msg}");
        std::process::exit(1);
    }
}
