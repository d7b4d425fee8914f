//! The command line's definition (clap) and its range checks, in the library so that tests (and the fuzz
//! targets) see the same parser as the binary: `tests/cli.rs` walks it to check every flag has help.
use crate::backend::Backend;
use crate::render::Method;
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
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
#[expect(clippy::large_enum_variant)] // parsed once per process: the size does not matter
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
    /// path reuse between records in groups of G for every IC run, 0 to 64 (default 16; as `render --ic-reuse`)
    #[arg(long, value_name = "G")]
    pub ic_reuse: Option<u32>,
    /// the record density weighted by brightness for every IC run, 0 to 2 (default 0.5; as `render --ic-brightness`)
    #[arg(long, value_name = "X")]
    pub ic_brightness: Option<f32>,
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
    pub final_args: FinalArgs,
}

/// The IC final render's settings (render and audit).
#[derive(Args)]
#[command(next_help_heading = "IC final render (--method ic)")]
pub struct FinalArgs {
    /// light samples (shadow rays), 1 to 1024, at a vertex whose indirect light comes from the cache
    #[arg(long, default_value_t = crate::reference::ic::primary::FinalParams::default().light_samples, value_name = "N")]
    pub ic_light_samples: u32,
    /// look the cache up at every camera sample instead of reusing the pixel's interpolation (ic/primary)
    #[arg(long)]
    pub ic_no_primary: bool,
}

impl FinalArgs {
    pub fn params(&self) -> Result<irrcache_reference::ic::primary::FinalParams> {
        if self.ic_light_samples == 0 || self.ic_light_samples > 1024 {
            bail!("--ic-light-samples must be between 1 and 1024 (got {})", self.ic_light_samples);
        }
        Ok(irrcache_reference::ic::primary::FinalParams {
            primary: !self.ic_no_primary,
            light_samples: self.ic_light_samples,
        })
    }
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
    /// CPU ray caster: embree (default where built) or obvhs
    #[arg(long, value_name = "NAME")]
    pub caster: Option<String>,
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
    /// the most samples per pixel of --time and --accuracy
    #[arg(long, default_value_t = 4096, value_name = "SPP")]
    pub max_spp: u32,
    /// the fewest samples per pixel of --accuracy (at most --max-spp)
    #[arg(long, default_value_t = 16, value_name = "SPP")]
    pub min_spp: u32,
    /// light reaches the camera after the primary hit plus this many diffuse bounces, 0 to 64
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub max_diffuse_bounces: u32,
    /// denoise the final image with OpenImageDenoise (RT filter, first-hit albedo + normal AOVs): PT + OIDN, IC + OIDN
    #[arg(long)]
    pub denoise: bool,
    /// extra EXR layers of the pixel centres' first hits, comma-separated: albedo, normal, depth (not with --crop)
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    pub aov: Vec<String>,
    /// random numbers of a camera path's vertices (jitter, light samples, BSDF directions; roulette is independent)
    #[arg(long, value_enum, default_value = "stratified")]
    pub sampler: Sampler,
    /// total path vertices, 1 to 1024 (bounds specular chains)
    #[arg(long, default_value_t = 16, value_name = "N")]
    pub max_depth: u32,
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
    pub ic: IcArgs,
}

/// Irradiance-cache parameters (`--method ic`)
#[derive(Args)]
#[command(next_help_heading = "Irradiance cache build (--method ic)")]
pub struct IcArgs {
    /// record evaluation accuracy, (0, 1]: odd/even relative error (the paper: 0.1)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().accuracy, value_name = "A")]
    pub ic_accuracy: f32,
    /// the most insertion passes (screen-space and world-space), 1 to 1000
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().max_passes, value_name = "N")]
    pub ic_max_passes: u32,
    /// stop the build when a pass finds fewer new records than this
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().min_candidates, value_name = "N")]
    pub ic_min_candidates: u32,
    /// Tabellion–Lamorlette κ: larger records are used further from their centre
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().kappa, value_name = "K")]
    pub ic_kappa: f32,
    /// T&L radius = this × harmonic mean distance (before clamping)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().radius_scale, value_name = "X")]
    pub ic_radius_scale: f32,
    /// the smallest record radius, in pixel footprints
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().r_min_px, value_name = "PIXELS")]
    pub ic_min_spacing: f32,
    /// the largest record radius, in pixel footprints (>= --ic-min-spacing)
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().r_max_px, value_name = "PIXELS")]
    pub ic_max_spacing: f32,
    /// validity-radius clamping: k directional neighbours, 0 to 64 (0 = off)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().clamp_k, value_name = "K")]
    pub ic_clamp_k: u32,
    /// validity-radius clamping: minimum angle between neighbour directions, in degrees
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().clamp_angle_deg, value_name = "DEGREES")]
    pub ic_clamp_angle: f32,
    /// turn Křivánek neighbour clamping on (R_i ≤ R_j + d_ij; off by default: it cost records and PSNR)
    #[arg(long)]
    pub ic_neighbour_clamping: bool,
    /// turn irradiance gradients off
    #[arg(long)]
    pub ic_no_gradients: bool,
    /// interpolation extrapolates along the records' rotational gradients only (by default also along their
    /// translational gradients, scaled by a factor fitted to the records or --ic-translational-scale; the
    /// gradient still limits the radii)
    #[arg(long)]
    pub ic_no_translational_gradient: bool,
    /// before session 10 this turned the translational extrapolation on; it is the default now, and the flag is
    /// kept (hidden) so that old scripts still run
    #[arg(long, hide = true, conflicts_with = "ic_no_translational_gradient")]
    pub ic_translational_gradient: bool,
    /// a fixed factor s of the translational extrapolation (p − pᵢ)·s·∇ₜEᵢ, 0 to 1 (default: fitted to the
    /// records, the least-squares slope of their differences against the gradients' predictions; the cell estimate
    /// overestimates the gradient in clutter: 1 was best on the Cornell box, 0.5 on Sponza and Sibenik); a
    /// lookup-time factor, so it also applies to a cache read by --ic-load
    #[arg(long, value_name = "S", conflicts_with_all = ["ic_no_translational_gradient", "ic_no_gradients"])]
    pub ic_translational_scale: Option<f32>,
    /// the records hold indirect light only, and NEE at a cached vertex samples the sky too (by default the cache
    /// holds the sky's light: far less noise under a sky, a small bias where it is seen through an opening)
    #[arg(long)]
    pub ic_no_environment: bool,
    /// final gather: path trace N diffuse bounces, then read the cache (0: the cache at the first diffuse vertex,
    /// the paper's); the records hold the bounces left, so the image sums the same light. Its error is the
    /// gather's noise, which --denoise removes; N below --max-diffuse-bounces
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().gather, value_name = "N")]
    pub ic_gather: u32,
    /// hemisphere rays of the first evaluation round, rounded up to a power of two, at least 64 (the paper: 1024);
    /// default 512, and 128 with --ic-gather
    #[arg(long, value_name = "N")]
    pub ic_rays: Option<u32>,
    /// hemisphere rays of the largest evaluation round
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().max_round_rays, value_name = "N")]
    pub ic_max_rays: u32,
    /// each evaluation round traces this many times the rays of the previous one: 2, 4 or 8 (the paper: 4)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().round_growth, value_name = "G")]
    pub ic_round_growth: u32,
    /// absolute floor of the evaluation's error test, 0 to 100, as a fraction of the first batch's mean indirect
    /// irradiance (0: the paper's purely relative test; dim records then get as many rays as bright ones)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().error_floor, value_name = "X")]
    pub ic_error_floor: f32,
    /// ic/reuse: the records of a batch share their hemisphere paths in groups of G along the Z-curve (path reuse,
    /// balance heuristic; 0 or 1: off), 0 to 64
    #[arg(long, default_value_t = crate::reference::ic::record::REUSE_GROUP, value_name = "G")]
    pub ic_reuse: u32,
    /// path reuse runs on a batch of records only where their mean relative standard error of irradiance is above
    /// this, 0 to 1 (0: on every batch)
    #[arg(long, default_value_t = crate::reference::ic::IcParams::default().reuse_min_error, value_name = "X")]
    pub ic_reuse_min_error: f32,
    /// weight the density of records by brightness, for an absolute error (PSNR's): the radii of records brighter
    /// than Ē × (E / Ē)^-X (at least 1/4) and the irradiance discontinuity × (E / Ē)^X, Ē the mean of the first
    /// records; 0 to 2 (0: the paper's relative criteria)
    #[arg(long, default_value_t = crate::reference::ic::record::BRIGHTNESS, value_name = "X")]
    pub ic_brightness: f32,
    /// build the cache at this fraction of the image's width and height (above 0, at most 1): fewer, larger
    /// records, a lower PSNR sooner; the final render stays at full size
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().resolution_scale, value_name = "S")]
    pub ic_build_scale: f32,
    /// eye paths per pixel of the world-space stage
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().world.paths_per_pixel, value_name = "X")]
    pub ic_world_paths: f32,
    /// the first pass's stochastic dithering (F2): a pixel gets a record with probability X × its blended geometry
    /// discontinuity, 0 to 1
    #[arg(long, default_value_t = crate::reference::ic::build::BuildParams::default().geometry_dither.density, value_name = "X")]
    pub ic_first_density: f32,
    /// the first pass's per-level thresholds (F1), finest level first: the centre of a 2^l-pixel block gets a
    /// record where the block's geometry discontinuity reaches the level's threshold (0: every block); 1 to 16
    /// values, each finite and >= 0
    #[arg(long, value_delimiter = ',', default_values_t = crate::reference::ic::build::BuildParams::default().geometry_dither.thresholds, value_name = "T,...")]
    pub ic_first_thresholds: Vec<f32>,
    /// the anytime cache: this share of the time after the build goes to refining the records (every record traces
    /// more hemisphere rays, merged into its estimate; `ic/refine`), the rest to the final render; 0 to 0.9 (0: the
    /// paper's build, then render). With --spp: share / (1 − share) × spp × pixels / records more rays per record.
    /// Default 0.5, and 0 with --ic-gather
    #[arg(long, value_name = "X")]
    pub ic_refine: Option<f32>,
    /// with --time: densify the cache (κ × √2 and the build's passes again, more records where the narrower
    /// supports leave gaps) while one more densification fits in this share of the refinement's time, 0 to 0.9
    /// (0: refine the records only)
    #[arg(long, default_value_t = crate::reference::ic::refine::DENSIFY_SHARE, value_name = "X")]
    pub ic_densify: f32,
    /// write the build's images (G-buffer, discontinuity pyramids, dither masks, record positions) into this folder
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// save the built cache to this file
    #[arg(long, value_name = "FILE")]
    pub ic_save: Option<PathBuf>,
    /// load a cache instead of building one (refused if it was built for another scene; the --ic-* build flags
    /// are then ignored)
    #[arg(long, conflicts_with = "ic_save", value_name = "FILE")]
    pub ic_load: Option<PathBuf>,
    #[command(flatten)]
    pub final_args: FinalArgs,
}

impl IcArgs {
    pub fn options(&self) -> Result<crate::render::IcOptions> {
        use crate::reference::ic::build::BuildParams;
        let mut b = BuildParams::default();
        b.ic.accuracy = self.ic_accuracy;
        b.ic.kappa = self.ic_kappa;
        b.ic.radius_scale = self.ic_radius_scale;
        b.ic.validity_clamping = self.ic_clamp_k > 0;
        b.ic.clamp_k = self.ic_clamp_k.max(1);
        b.ic.clamp_angle_deg = self.ic_clamp_angle;
        b.ic.neighbour_clamping = self.ic_neighbour_clamping;
        b.ic.gradients = !self.ic_no_gradients;
        b.ic.translational_extrapolation = !self.ic_no_translational_gradient;
        if let Some(s) = self.ic_translational_scale {
            b.ic.translational_scale = s;
            b.ic.translational_fit = false;
        }
        b.ic.cache_environment = !self.ic_no_environment;
        b.ic.gather = self.ic_gather;
        b.ic.initial_rays = crate::reference::ic::record::first_round_rays(
            self.ic_rays.unwrap_or(crate::reference::ic::record::default_first_round_rays(self.ic_gather)),
        );
        b.ic.max_round_rays = self.ic_max_rays.max(b.ic.initial_rays);
        b.ic.round_growth = self.ic_round_growth;
        b.ic.error_floor = self.ic_error_floor;
        b.ic.reuse_group = self.ic_reuse;
        b.ic.reuse_min_error = self.ic_reuse_min_error;
        b.ic.brightness = self.ic_brightness;
        b.max_passes = self.ic_max_passes;
        b.min_candidates = self.ic_min_candidates;
        b.r_min_px = self.ic_min_spacing;
        b.r_max_px = self.ic_max_spacing;
        b.world.paths_per_pixel = self.ic_world_paths;
        b.resolution_scale = self.ic_build_scale;
        b.geometry_dither.density = self.ic_first_density;
        b.geometry_dither.thresholds = self.ic_first_thresholds.clone();
        Ok(crate::render::IcOptions {
            build: b,
            save: self.ic_save.clone(),
            load: self.ic_load.clone(),
            dump: self.dump.clone(),
            final_params: self.final_args.params()?,
            translational_scale: self.ic_translational_scale,
            refine_share: self.ic_refine.unwrap_or(crate::reference::ic::refine::refine_share_for(self.ic_gather)),
            densify_share: self.ic_densify,
        })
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
            within("--max-spp", a.max_spp, 1, MAX_SPP)?;
            // (--min-spp only bounds --accuracy; its default must not be blamed for a --max-spp the user chose)
            if a.accuracy.is_some() {
                within("--min-spp", a.min_spp, 1, MAX_SPP)?;
                if a.min_spp > a.max_spp {
                    bail!(
                        "--min-spp {} is out of range: the fewest samples of --accuracy, at most --max-spp {}",
                        a.min_spp,
                        a.max_spp
                    );
                }
            }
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
            if ic.ic_max_spacing < ic.ic_min_spacing {
                bail!("--ic-max-spacing {} is below --ic-min-spacing {}", ic.ic_max_spacing, ic.ic_min_spacing);
            }
            within("--ic-clamp-k", ic.ic_clamp_k, 0, 64)?;
            if !ic.ic_clamp_angle.is_finite() {
                bail!("--ic-clamp-angle {} is not a finite angle", ic.ic_clamp_angle);
            }
            within("--ic-clamp-angle", ic.ic_clamp_angle, 0.0, 180.0)?;
            if let Some(s) = ic.ic_translational_scale {
                within("--ic-translational-scale", s, 0.0, 1.0)?;
            }
            if let Some(r) = ic.ic_rays {
                within("--ic-rays", r, 1, MAX_RAYS)?;
            }
            within("--ic-max-rays", ic.ic_max_rays, 1, MAX_RAYS)?;
            if ![2, 4, 8].contains(&ic.ic_round_growth) {
                bail!("--ic-round-growth {} must be 2, 4 or 8", ic.ic_round_growth);
            }
            finite_within("--ic-error-floor", ic.ic_error_floor, 0.0, 100.0)?;
            within("--ic-reuse", ic.ic_reuse, 0, 64)?;
            finite_within("--ic-reuse-min-error", ic.ic_reuse_min_error, 0.0, 1.0)?;
            finite_within("--ic-brightness", ic.ic_brightness, 0.0, 2.0)?;
            if let Some(x) = ic.ic_refine {
                finite_within("--ic-refine", x, 0.0, 0.9)?;
            }
            if ic.ic_gather > 0 && ic.ic_gather >= a.max_diffuse_bounces {
                bail!("--ic-gather {} must be below --max-diffuse-bounces {}", ic.ic_gather, a.max_diffuse_bounces);
            }
            within("--ic-gather", ic.ic_gather, 0, crate::reference::ic::record::MAX_GATHER)?;
            finite_within("--ic-densify", ic.ic_densify, 0.0, 0.9)?;
            above("--ic-world-paths", ic.ic_world_paths as f64, 0.0, 64.0)?;
            above("--ic-build-scale", ic.ic_build_scale as f64, 0.0, 1.0)?;
            finite_within("--ic-first-density", ic.ic_first_density, 0.0, 1.0)?;
            if ic.ic_first_thresholds.is_empty() || ic.ic_first_thresholds.len() > 16 {
                bail!("--ic-first-thresholds takes 1 to 16 values, not {}", ic.ic_first_thresholds.len());
            }
            if let Some(t) = ic.ic_first_thresholds.iter().find(|t| !t.is_finite() || **t < 0.0) {
                bail!("--ic-first-thresholds: {t} is not a finite number >= 0");
            }
        }
        Cmd::Compare(c) => above("--scale", c.scale as f64, 0.0, 1e9)?,
        Cmd::Merge(m) => within("--exposure", m.exposure, -64.0, 64.0)?,
        Cmd::Report(_) => {}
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
            if let Some(g) = a.ic_reuse {
                within("--ic-reuse", g, 0, 64)?;
            }
            if let Some(b) = a.ic_brightness {
                finite_within("--ic-brightness", b, 0.0, 2.0)?;
            }
        }
    }
    Ok(())
}

/// `--crop X0,Y0,X1,Y1`: four pixel coordinates, x0 < x1 and y0 < y1 (the frame bound is checked once the
/// height is known).
/// `--lookat EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]` and `--fov` applied to the scene's camera.
pub fn camera_override(
    cam: crate::reference::scene::Camera,
    lookat: Option<&str>,
    fov: Option<f32>,
) -> Result<crate::reference::scene::Camera> {
    use crate::reference::glam::Vec3;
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

/// The irradiance-cache build flags a `render` command line sets: with `--ic-load` nothing is built, so these are
/// ignored (and said to be).
pub const IC_BUILD_FLAGS: [&str; 25] = [
    "ic_accuracy",
    "ic_max_passes",
    "ic_min_candidates",
    "ic_kappa",
    "ic_radius_scale",
    "ic_min_spacing",
    "ic_max_spacing",
    "ic_clamp_k",
    "ic_clamp_angle",
    "ic_neighbour_clamping",
    "ic_no_gradients",
    "ic_no_translational_gradient",
    "ic_no_environment",
    "ic_rays",
    "ic_max_rays",
    "ic_round_growth",
    "ic_error_floor",
    "ic_reuse",
    "ic_reuse_min_error",
    "ic_brightness",
    "ic_world_paths",
    "ic_build_scale",
    "ic_first_density",
    "ic_first_thresholds",
    "ic_gather",
];

pub fn build_flags_given(render: &clap::ArgMatches) -> Vec<String> {
    IC_BUILD_FLAGS
        .iter()
        .filter(|id| render.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
        .map(|id| format!("--{}", id.replace('_', "-")))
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
