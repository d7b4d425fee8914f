//! The clap definitions of every subcommand and flag.
use crate::backend::Backend;
use crate::render::Method;
use anyhow::Result;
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
    /// ic.initial_rays [: build scale, as build.resolution_scale [: κ, as ic.kappa [: refine share, as
    /// anytime.refine_share]]]] of each run, or tT[:REFINE[:DENSIFY[:GATHER]]]: the default `render --time T` (the
    /// anytime cache: build, densify, refine, render in T seconds; as anytime.refine_share, anytime.densify_share,
    /// ic.gather), or pT: one default `render --time T` whose every progressive image (at about 1×, 2×, 4×, … the
    /// first's time) is a run of its own, one curve in the charts; comma-separated; an empty field keeps the
    /// config's (e.g. 0.2:128:2048::2: κ 2)
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.4:4,0.2:16,0.1:64",
        value_name = "ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]|tT|pT,..."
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
    /// ic (the default): the irradiance cache, built, refined, then the final render with cached indirect diffuse
    /// light; pt: path tracing alone. The last one given wins (a script's default can be overridden)
    #[arg(long, value_enum, default_value = "ic", overrides_with = "method")]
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
            build_share: c.anytime.build_share as f64,
            refine_share: c.anytime.refine_share,
            densify_share: c.anytime.densify_share,
            progressive: c.anytime.progressive,
            balanced: c.anytime.balanced,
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
