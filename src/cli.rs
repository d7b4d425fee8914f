//! The command line's definition (clap) and its range checks, in the library so that tests (and the fuzz
//! targets) see the same parser as the binary: `tests/cli.rs` walks it to check every flag has help.
use crate::backend::Backend;
use crate::render::Method;
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
pub use irrcache_reference::config::Config;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "irrcache",
    version,
    about = "GPU-friendly irradiance caching renderer, with a CPU reference path tracer"
)]
pub struct Cli {
    /// worker threads of the CPU renderer, 1 to 4096 (default: all cores)
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    /// memory a scene, an image or a cache may plan to use, e.g. 4G, 512M (default: 3/4 of the machine's memory
    /// or address-space limit); larger inputs are refused before allocating
    #[arg(long, global = true, value_name = "BYTES")]
    pub max_memory: Option<String>,
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Render a glTF 2.0 scene (no SCENE: the built-in Cornell box)
    Render(RenderArgs),
    /// Compare two EXR images: PSNR (linear [0,1] and 8-bit sRGB), RMSE, relative MSE, mean FLIP
    Compare(CompareArgs),
    /// Assemble the tiles of `render --crop` into the full frame (each pixel covered exactly once)
    Merge(MergeArgs),
    /// Benchmarks
    #[command(subcommand)]
    Bench(BenchCmd),
    /// Speed against accuracy: PT and IC ladders against a converged reference; report.md/json/html and charts
    Audit(AuditArgs),
    /// Rebuild an audit's report.html from its report.json and the images beside it (no rendering)
    Report(ReportArgs),
    /// Print the parameters: the config that --preset, --config and --set make, as a TOML file --config reads
    Config(ConfigCmdArgs),
}

#[derive(Args)]
pub struct ConfigCmdArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// every key with its value, range and meaning, one per line
    #[arg(long, conflicts_with = "markdown")]
    pub list: bool,
    /// the reference table of every parameter (docs/parameters.md)
    #[arg(long)]
    pub markdown: bool,
}

#[derive(Args)]
pub struct ReportArgs {
    /// the audit's output folder (the `--out` of `irrcache audit`): reads DIR/report.json, writes DIR/report.html
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Sampler {
    /// Owen-scrambled Sobol streams per pixel for every vertex (Burley 2020)
    Stratified,
    /// the independent PCG4D stream for every dimension
    Independent,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RefBackend {
    Cpu,
    Gpu,
}

#[derive(Args)]
pub struct AuditArgs {
    /// glTF scenes to audit (default: the built-in Cornell box and the teapot fixture)
    #[arg(value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,
    /// where PT and IC run: cpu, gpu (fails without a GPU adapter) or auto (a hardware GPU, else the CPU)
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// GPU adapter by (part of) its name, e.g. llvmpipe; the only way to use a software adapter
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// output folder: report.md, report.json, report.html, charts, figures and the cached reference images
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// image width in pixels, 8 to 4096 (the height follows each scene camera's aspect ratio)
    #[arg(long, default_value_t = 64, value_name = "PIXELS")]
    pub width: u32,
    /// samples per pixel of the converged PT reference (cached in OUT)
    #[arg(long, default_value_t = 2048, value_name = "SPP")]
    pub ref_spp: u32,
    /// where the reference is path traced: cpu (independent of the GPU code) or gpu (with --backend gpu: the same
    /// estimator, sample for sample, for a machine whose CPU time is scarce)
    #[arg(long, value_enum, default_value = "cpu")]
    pub ref_backend: RefBackend,
    /// PT ladder: samples per pixel of each run, comma-separated
    #[arg(long, value_delimiter = ',', default_value = "4,16,64,256", value_name = "SPP,...")]
    pub pt_spp: Vec<u32>,
    /// IC ladder: record accuracy (0, 1] : final-render samples per pixel (>= 1) [: first-round rays, as
    /// --ic-rays [: build scale, as --ic-build-scale [: κ, as --ic-kappa [: refine share, as --ic-refine]]]] of
    /// each run, or tT[:REFINE[:DENSIFY]]: the default `render --method ic --time T` (the anytime cache: build,
    /// densify, refine, render in T seconds; as --ic-refine, --ic-densify); comma-separated; an empty field keeps the default (e.g. 0.2:128:2048::2: κ 2)
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.4:4,0.2:16,0.1:64",
        value_name = "ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]|tT,..."
    )]
    pub ic: Vec<String>,
    /// cache lookups for the paper's Table 1 (0: skip it)
    #[arg(long, default_value_t = 100_000, value_name = "N")]
    pub lookups: usize,
    /// the random seed of the PT and IC runs (the reference keeps its own two): audits at several seeds show how
    /// far one IC build's frozen record noise moves its figures
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub seed: u32,
    /// further image widths, comma-separated, at which every scene's ladders run again (into OUT/width-W/) for the
    /// resolution table: how records, build and final render grow with pixels
    #[arg(long, value_delimiter = ',', value_name = "PIXELS,...")]
    pub resolutions: Vec<u32>,
    /// no progress or summary on standard error
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub config: ConfigArgs,
}

#[derive(Args)]
pub struct RenderArgs {
    /// glTF 2.0 scene (.gltf or .glb); none: the built-in Cornell box
    pub scene: Option<PathBuf>,
    /// pt: path tracing; ic: irradiance cache build, then the final render with cached indirect diffuse light
    #[arg(long, value_enum, default_value = "pt")]
    pub method: Method,
    /// where it runs: cpu, gpu (fails without a GPU adapter) or auto (a hardware GPU, else the CPU)
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// GPU adapter by (part of) its name, e.g. llvmpipe; the only way to use a software adapter
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// image width in pixels, 1 to 16384
    #[arg(long, default_value_t = 512, value_name = "PIXELS")]
    pub width: u32,
    /// image height in pixels (default: from the camera's aspect ratio, else square)
    #[arg(long, value_name = "PIXELS")]
    pub height: Option<u32>,
    /// render only this window of the frame, pixels x0 <= x < x1, y0 <= y < y1: the same pixels, sample for
    /// sample, as the full render (for `irrcache merge`); --spp or --accuracy budgets; IC needs --ic-load
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    pub crop: Option<String>,
    /// camera node name (default: the first camera node)
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// place the camera: eye and target, world coordinates, and optionally the up vector (default 0,1,0), e.g.
    /// 0,1,3.5,0,1,0 (keeps the scene camera's field of view unless --fov)
    #[arg(long, value_name = "EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]")]
    pub lookat: Option<String>,
    /// the camera's vertical field of view in degrees, above 0 and below 180
    #[arg(long, value_name = "DEGREES")]
    pub fov: Option<f32>,
    /// random seed: the same seed gives the same image at any thread count
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// samples per pixel, 1 to 2^20 (default 32 when no other budget is given)
    #[arg(long, conflicts_with_all = ["time", "accuracy"])]
    pub spp: Option<u32>,
    /// time budget in seconds, progressive passes; with --method ic it covers the build and the final render
    #[arg(long, conflicts_with = "accuracy", value_name = "SECONDS")]
    pub time: Option<f64>,
    /// adaptive: stop a pixel when its relative standard error is below A, in (0, 1), e.g. 0.05
    #[arg(long, value_name = "A")]
    pub accuracy: Option<f32>,
    /// denoise the final image with OpenImageDenoise (RT filter, first-hit albedo + normal AOVs): PT + OIDN, IC + OIDN
    #[arg(long)]
    pub denoise: bool,
    /// extra EXR layers of the pixel centres' first hits, comma-separated: albedo, normal, depth (not with --crop)
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    pub aov: Vec<String>,
    /// output EXR (linear) (default: <scene>.exr in the current folder)
    #[arg(short = 'o', long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// output PNG (sRGB, tone mapped) (default: the EXR's path with .png)
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// exposure of the PNG in stops, -64 to 64
    #[arg(long, default_value_t = 0.0, value_name = "STOPS")]
    pub exposure: f32,
    /// write the render's statistics (times, rays, spp, cache figures, machine) as JSON here
    #[arg(long, value_name = "FILE")]
    pub stats: Option<PathBuf>,
    /// no progress or summary on standard error (warnings and errors still print)
    #[arg(short, long)]
    pub quiet: bool,
    /// refuse a scene the loader warns about (a glTF feature it does not model, dropped triangles, no lights…)
    /// instead of rendering it without
    #[arg(long)]
    pub strict: bool,
    #[command(flatten)]
    pub ic: IcFiles,
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Every renderer parameter, as one typed config (`irrcache_reference::config`; docs/parameters.md).
#[derive(Args)]
#[command(next_help_heading = "Parameters (every one: docs/parameters.md, `irrcache config --list`)")]
pub struct ConfigArgs {
    /// start from a preset: default (the measured best), paper (Frolov et al.'s settings), gather (one path-traced
    /// bounce, then a coarser cache; best with --denoise)
    #[arg(long, default_value = "default", value_name = "NAME")]
    pub preset: String,
    /// a TOML file of parameters over the preset (`irrcache config` prints one to start from)
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// one parameter over the file, e.g. --set ic.kappa=2 --set pt.max_diffuse_bounces=3 (repeatable)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// The largest config file read (a config is a few kB).
const MAX_CONFIG_BYTES: u64 = 1 << 20;

impl ConfigArgs {
    /// The preset, then the file, then each `--set`, validated.
    pub fn resolve(&self) -> Result<Config> {
        let mut c = Config::preset(&self.preset).map_err(|e| anyhow::anyhow!("--preset: {e}"))?;
        if let Some(p) = &self.config {
            let shown = crate::reference::files::printable(&p.display().to_string());
            let bytes = crate::reference::files::read_regular(p, MAX_CONFIG_BYTES)
                .map_err(|e| anyhow::anyhow!("--config {shown}: {e}"))?;
            let text = String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("--config {shown}: not UTF-8 text"))?;
            c.overlay_toml(&text, &format!("--config {shown}"))?;
        }
        for s in &self.set {
            c.set(s).map_err(|e| anyhow::anyhow!("--set {e}"))?;
        }
        c.validate()?;
        Ok(c)
    }
}

/// The IC's files (`--method ic`)
#[derive(Args)]
#[command(next_help_heading = "Irradiance cache (--method ic)")]
pub struct IcFiles {
    /// write the build's images (G-buffer, discontinuity pyramids, dither masks, record positions) into this folder
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// save the built cache to this file
    #[arg(long, value_name = "FILE")]
    pub ic_save: Option<PathBuf>,
    /// load a cache instead of building one (refused if it was built for another scene; the ic.* and build.*
    /// parameters are then the cache's own)
    #[arg(long, conflicts_with = "ic_save", value_name = "FILE")]
    pub ic_load: Option<PathBuf>,
}

impl IcFiles {
    /// The IC render's options: the config's parameters and these files.
    pub fn options(&self, c: &Config, seed: u32) -> crate::render::IcOptions {
        crate::render::IcOptions {
            build: c.build_params(seed),
            save: self.ic_save.clone(),
            load: self.ic_load.clone(),
            dump: self.dump.clone(),
            final_params: c.final_params(),
            translational_scale: c.ic.translational_scale.value(),
            refine_share: c.anytime.refine_share,
            densify_share: c.anytime.densify_share,
        }
    }
}

#[derive(Args)]
pub struct CompareArgs {
    /// the image to judge (EXR, linear)
    #[arg(value_name = "IMAGE")]
    pub a: PathBuf,
    /// the reference (EXR, linear, same size)
    #[arg(value_name = "REFERENCE")]
    pub b: PathBuf,
    /// write |IMAGE − REFERENCE| × --scale as a PNG here
    #[arg(long, value_name = "FILE")]
    pub diff: Option<PathBuf>,
    /// the difference PNG's scale factor, > 0
    #[arg(long, default_value_t = 16.0, value_name = "X")]
    pub scale: f32,
    /// write the ꟻLIP error map here as a PNG (magma colour map: black no error, yellow-white the largest)
    #[arg(long, value_name = "FILE")]
    pub flip: Option<PathBuf>,
    /// print the figures as JSON instead of text
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct MergeArgs {
    /// the tiles: EXRs written by `render --crop` from the same scene and settings
    #[arg(required = true, value_name = "TILE")]
    pub tiles: Vec<PathBuf>,
    /// the full frame's EXR (linear)
    #[arg(short = 'o', long, value_name = "FILE")]
    pub output: PathBuf,
    /// the full frame's PNG (sRGB, tone mapped) (default: the EXR's path with .png)
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// exposure of the PNG in stops, -64 to 64
    #[arg(long, default_value_t = 0.0, value_name = "STOPS")]
    pub exposure: f32,
    /// no summary on standard error
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Subcommand)]
pub enum BenchCmd {
    /// Mrays/s (primary, diffuse, shadow) of each CPU ray caster, and the PT's share of time outside ray queries
    Rays {
        /// glTF 2.0 scene (none: the built-in Cornell box)
        scene: Option<PathBuf>,
        /// also time the GPU: cpu (CPU casters only), gpu or auto
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// image width in pixels (camera rays), 1 to 16384
        #[arg(long, default_value_t = 512, value_name = "PIXELS")]
        width: u32,
        /// image height in pixels (default: from the camera's aspect ratio)
        #[arg(long, value_name = "PIXELS")]
        height: Option<u32>,
        /// camera node name (default: the first camera node)
        #[arg(long, value_name = "NAME")]
        camera: Option<String>,
        /// spp of the single-threaded PT run used for the time-outside-rays share
        #[arg(long, default_value_t = 4, value_name = "SPP")]
        pt_spp: u32,
        /// GPU adapter by (part of) its name; the only way to use a software adapter
        #[arg(long, value_name = "NAME")]
        adapter: Option<String>,
        /// skip the CPU casters (GPU runs on big images)
        #[arg(long)]
        gpu_only: bool,
        /// time the GPU with its shaders' runtime bounds checks off (default: checked, as render and audit run)
        #[arg(long)]
        unchecked: bool,
        /// print the figures as JSON instead of a table
        #[arg(long)]
        json: bool,
    },
    /// The paper's Table 1: 1M irradiance-cache lookups with validity-radius clamping off vs on
    Lookups {
        /// glTF 2.0 scene (none: the built-in Cornell box)
        scene: Option<PathBuf>,
        /// also time the GPU lookups: cpu, gpu or auto
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// GPU adapter by (part of) its name; the only way to use a software adapter
        #[arg(long, value_name = "NAME")]
        adapter: Option<String>,
        /// G-buffer width in pixels, 1 to 16384
        #[arg(long, default_value_t = 256, value_name = "PIXELS")]
        width: u32,
        /// G-buffer height in pixels (default: from the camera's aspect ratio)
        #[arg(long, value_name = "PIXELS")]
        height: Option<u32>,
        /// camera node name (default: the first camera node)
        #[arg(long, value_name = "NAME")]
        camera: Option<String>,
        /// a record at every N-th pixel in x and y (a dense batch, as the first pass inserts)
        #[arg(long, default_value_t = 2, value_name = "N")]
        stride: u32,
        /// lookups to time, at random visible pixels
        #[arg(long, default_value_t = 1_000_000, value_name = "N")]
        lookups: usize,
        /// hemisphere rays per record (radii only; the reference uses 4×)
        #[arg(long, default_value_t = 256, value_name = "N")]
        rays: u32,
        /// print the figures as JSON instead of a table
        #[arg(long)]
        json: bool,
    },
}

/// `4G`, `512M`, `64K` or bytes.
pub fn parse_bytes(s: &str) -> Result<u64> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => (
            &t[..i],
            match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => bail!("--max-memory {s:?}: expected a number of bytes with an optional K, M, G or T"),
            },
        ),
        _ => (t, 1),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("--max-memory {s:?}: expected a number of bytes with an optional K, M, G or T"))?;
    let b = v * mul as f64;
    if !(b.is_finite() && b >= (1u64 << 20) as f64 && b < 1e18) {
        bail!("--max-memory {s:?} is out of range (1M to 1e18 bytes)");
    }
    Ok(b as u64)
}

/// The largest image side, spp, ray counts the CLI accepts.
pub const MAX_SIDE: u32 = crate::reference::image::MAX_SIDE;
pub const MAX_SPP: u32 = 1 << 20;
pub const MAX_RAYS: u32 = 1 << 20;

fn within<T: PartialOrd + std::fmt::Display + Copy>(name: &str, v: T, lo: T, hi: T) -> Result<()> {
    if !(v >= lo && v <= hi) {
        bail!("{name} {v} is out of range ({lo} to {hi})");
    }
    Ok(())
}

/// A finite number in [lo, hi]: a NaN or an infinity is named as such, not as out of range.
fn finite_within(name: &str, v: f32, lo: f32, hi: f32) -> Result<()> {
    if !v.is_finite() {
        bail!("{name} {v} is not a finite number");
    }
    within(name, v, lo, hi)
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
pub fn check_ranges(cli: &Cli) -> Result<()> {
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
            if !a.exposure.is_finite() {
                bail!("--exposure {} is not a finite number of stops", a.exposure);
            }
            within("--exposure", a.exposure, -64.0, 64.0)?;
            // (the parameters are checked by `Config::validate` as the config is resolved)
        }
        Cmd::Compare(c) => above("--scale", c.scale as f64, 0.0, 1e9)?,
        Cmd::Merge(m) => within("--exposure", m.exposure, -64.0, 64.0)?,
        Cmd::Report(_) | Cmd::Config(_) => {}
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
            for &w in &a.resolutions {
                within("--resolutions", w, 8, 4096)?;
            }
            parse_ic_ladder(&a.ic)?;
        }
    }
    Ok(())
}

/// `--crop X0,Y0,X1,Y1`: four pixel coordinates, x0 < x1 and y0 < y1 (the frame bound is checked once the
/// height is known).
pub fn parse_crop(s: &str) -> Result<crate::reference::pt::Window> {
    let v: Vec<u32> =
        s.split(',').map(|t| t.trim().parse::<u32>()).collect::<Result<_, _>>().map_err(|_| {
            anyhow::anyhow!("--crop {s:?}: expected four pixel coordinates X0,Y0,X1,Y1, e.g. 0,0,256,128")
        })?;
    let [x0, y0, x1, y1] = v[..] else {
        bail!("--crop {s:?}: expected four pixel coordinates X0,Y0,X1,Y1, e.g. 0,0,256,128")
    };
    if x0 >= x1 || y0 >= y1 {
        bail!("--crop {s}: the window is empty (need x0 < x1 and y0 < y1)");
    }
    Ok(crate::reference::pt::Window { x0, y0, x1, y1 })
}

/// The build's parameters a config sets away from the default (`--ic-load` builds nothing, so they are ignored,
/// and said to be); `ic.translational_scale` is a lookup-time factor, which a loaded cache takes too.
pub fn build_keys_changed(c: &Config) -> Vec<&'static str> {
    c.changed_from(&Config::default())
        .into_iter()
        .filter(|k| (k.starts_with("ic.") || k.starts_with("build.")) && *k != "ic.translational_scale")
        .collect()
}

/// The images `--dump` always writes (the per-pass ones are checked as they are written).
pub const DUMP_FIXED_NAMES: [&str; 2] = ["gbuffer_normals.png", "gbuffer_positions.png"];

/// `--dump DIR`: created if absent, and writable, before any work (the build's images are written late).
pub fn check_dump_dir(d: &std::path::Path) -> Result<()> {
    if d.exists() && !d.is_dir() {
        bail!("--dump {}: not a folder", d.display());
    }
    std::fs::create_dir_all(d).with_context(|| format!("--dump {}: cannot create the folder", d.display()))?;
    // the probe is created exclusively under an unpredictable name: a link planted in the folder is never followed
    crate::reference::files::resolve_output(&d.join(".irrcache-probe"), true)
        .map_err(|e| anyhow::anyhow!("--dump {}: {e}", d.display()))?;
    // the dump's fixed names, as outputs: a scene input of one of these names is refused at its read
    for name in DUMP_FIXED_NAMES {
        crate::reference::files::register_output(&d.join(name), "--dump").map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// The audit's `--ic ACC:SPP[:RAYS[:SCALE[:KAPPA]]],...` ladder, range-checked: accuracy in (0, 1], spp in
/// [1, 2^20], the optional first-round rays as `--ic-rays` (rounded up to a power of two, at least 64), the optional
/// build scale as `--ic-build-scale` (in (0, 1]) and the optional κ as `--ic-kappa` (in (0, 100]); an empty field
/// keeps the default.
pub fn parse_ic_ladder(v: &[String]) -> Result<Vec<crate::audit::IcRung>> {
    const FORM: &str = "accuracy:spp[:rays[:scale[:kappa[:refine]]]], e.g. 0.1:64, 0.2:64:1024, 0.2:64::0.5, 0.2:128:2048::2 or 0.2:64::::0";
    v.iter()
        .map(|x| {
            // tT: the default render with --time T
            // tT[:REFINE[:DENSIFY[:GATHER]]]: the default render with --time T (and --ic-refine, --ic-densify,
            // --ic-gather)
            if let Some(t) = x.strip_prefix('t') {
                let mut f = t.split(':');
                let t: f32 = f
                    .next()
                    .unwrap_or("")
                    .parse()
                    .with_context(|| format!("--ic {x}: tT takes a time in seconds, e.g. t8"))?;
                above("--ic time", t as f64, 0.0, 1e6)?;
                let mut share = |what: &str| -> Result<Option<f32>> {
                    match f.next() {
                        None | Some("") => Ok(None),
                        Some(v) => {
                            let v: f32 = v.parse().with_context(|| format!("--ic {x}: {what}"))?;
                            finite_within(&format!("--ic {what}"), v, 0.0, 0.9)?;
                            Ok(Some(v))
                        }
                    }
                };
                let (refine, densify) = (share("refine")?, share("densify")?);
                let gather = match f.next() {
                    None | Some("") => None,
                    Some(v) => {
                        let g: u32 = v.parse().with_context(|| format!("--ic {x}: gather"))?;
                        within(
                            "--ic gather",
                            g,
                            0,
                            crate::reference::pt::PtParams::default().max_diffuse_bounces.saturating_sub(1),
                        )?;
                        Some(g)
                    }
                };
                if f.next().is_some() {
                    bail!("--ic {x}: expected tT[:REFINE[:DENSIFY[:GATHER]]], e.g. t8, t8:0.5:0 or t8:::1");
                }
                return Ok(crate::audit::IcRung { refine, densify, gather, ..crate::audit::IcRung::timed(t) });
            }
            let mut it = x.split(':');
            let (Some(acc), Some(spp)) = (it.next(), it.next()) else { bail!("--ic {x}: expected {FORM}") };
            let acc: f32 = acc.parse().with_context(|| format!("--ic {x}: accuracy"))?;
            let spp: u32 = spp.parse().with_context(|| format!("--ic {x}: spp"))?;
            above("--ic accuracy", acc as f64, 0.0, 1.0)?;
            within("--ic spp", spp, 1, MAX_SPP)?;
            let rays = match it.next() {
                None | Some("") => None,
                Some(r) => {
                    let r: u32 = r.parse().with_context(|| format!("--ic {x}: rays"))?;
                    within("--ic rays", r, 1, MAX_RAYS)?;
                    Some(crate::reference::ic::record::first_round_rays(r))
                }
            };
            // an optional float field in (0, hi]: empty or absent is None
            let float = |field: Option<&str>, what: &str, hi: f64| -> Result<Option<f32>> {
                match field {
                    None | Some("") => Ok(None),
                    Some(v) => {
                        let v: f32 = v.parse().with_context(|| format!("--ic {x}: {what}"))?;
                        above(&format!("--ic {what}"), v as f64, 0.0, hi)?;
                        Ok(Some(v))
                    }
                }
            };
            let scale = float(it.next(), "build scale", 1.0)?;
            let kappa = float(it.next(), "kappa", 100.0)?;
            // the refinement share may be 0 (the paper's build, then render)
            let refine = match it.next() {
                None | Some("") => None,
                Some(v) => {
                    let v: f32 = v.parse().with_context(|| format!("--ic {x}: refine"))?;
                    finite_within("--ic refine", v, 0.0, 0.9)?;
                    Some(v)
                }
            };
            if it.next().is_some() {
                bail!("--ic {x}: expected {FORM}");
            }
            Ok(crate::audit::IcRung {
                accuracy: acc,
                spp,
                rays,
                scale,
                kappa,
                refine,
                time: None,
                densify: None,
                gather: None,
            })
        })
        .collect()
}
