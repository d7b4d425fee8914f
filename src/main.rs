//! The `irrcache` command line (docs/cli-contract.md in the shared docs lists the promised flags).
use anyhow::{bail, Context, Result};
use irrcache::backend::Backend;
use irrcache::cli::{check_ranges, parse_bytes, Cli, Cmd};
use irrcache::outln;
use irrcache::reference::{accel::CasterKind, metrics, pt::Budget};
use irrcache::reference::{files::human_bytes, image::Image};
use irrcache::render::{self, RenderRequest};
use std::path::PathBuf;

/// Two images, their difference and FLIP's working images: bytes per pixel of `compare`.
const COMPARE_BYTES_PER_PIXEL: u64 = 64;

fn caster_kind(s: Option<&str>) -> Result<CasterKind> {
    match s {
        None => Ok(CasterKind::default_kind()),
        Some(s) => CasterKind::parse(s).with_context(|| format!("unknown ray caster {s:?} (embree, obvhs, brute)")),
    }
}

/// An output's extension must say what is written there (`-o out.jpg` would hold an OpenEXR otherwise).
fn check_extension(what: &str, p: Option<&std::path::Path>, ext: &str) -> Result<()> {
    let Some(p) = p else { return Ok(()) };
    if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)) {
        bail!(
            "{what} {}: irrcache writes {} here, so the name must end in .{ext}",
            p.display(),
            if ext == "exr" { "OpenEXR (linear)" } else { "8-bit PNG" }
        );
    }
    Ok(())
}

/// Output paths resolved and validated before any work (folder exists and is writable; target absent, a regular
/// file or a symlink to one), and pairwise different: no output overwrites another or an input.
fn check_outputs(
    outputs: &[(&str, Option<&std::path::Path>)],
    inputs: &[(&str, Option<&std::path::Path>)],
) -> Result<()> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (what, p) in outputs {
        let Some(p) = p else { continue };
        let r = irrcache::reference::files::resolve_output(p, true).map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
        if let Some((other, _)) = seen.iter().find(|(_, q)| *q == r) {
            bail!("{what} {} is the same file as {other}; give each output its own path", p.display());
        }
        // an input read later that is this file (the scene's own texture, buffer or cache) stops the run at its read
        irrcache::reference::files::register_output(p, what).map_err(anyhow::Error::msg)?;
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

fn run(cli: Cli) -> Result<()> {
    check_ranges(&cli)?;
    if let Some(m) = &cli.max_memory {
        irrcache::reference::files::set_memory_limit(parse_bytes(m)?);
    }
    if let Some(n) = cli.threads {
        // (threads the machine cannot start, e.g. under an address-space limit, are an error here, not a panic later:
        // each needs its stack and a signal stack, and one that gets the first but not the second aborts)
        const PER_THREAD: u64 = (2 << 20) + (256 << 10);
        if let Some(left) = irrcache::reference::files::address_space_left() {
            let need = n as u64 * PER_THREAD;
            if need > left / 2 {
                bail!(
                    "--threads {n}: their stacks need {} of address space, and the limit (ulimit -v) leaves {}",
                    irrcache::reference::files::human_bytes(need),
                    irrcache::reference::files::human_bytes(left)
                );
            }
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .map_err(|e| anyhow::anyhow!("--threads {n}: cannot start the threads: {e}"))?;
    }
    match cli.cmd {
        Cmd::Render(a) => render_cmd(a),
        Cmd::Config(a) => config_cmd(a),
        Cmd::Merge(m) => merge_cmd(m),
        Cmd::Compare(c) => compare_cmd(c),
        Cmd::Bench(b) => irrcache::research::bench(b),
        Cmd::Audit(a) => irrcache::research::audit(a),
        Cmd::Report(a) => irrcache::research::report(a),
    }
}

/// The stages' own warnings (a device that cut invocations short and was retried, a batch too big for path reuse
/// on the device) on stderr; other crates' logs (wgpu's) stay silent.
struct Warnings;

impl log::Log for Warnings {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn && m.target().starts_with("irrcache")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("warning: {}", irrcache::reference::files::printable(&r.args().to_string()));
        }
    }
    fn flush(&self) {}
}

fn render_cmd(a: irrcache::cli::RenderArgs) -> Result<()> {
    if a.adapter.is_some() && a.backend == Backend::Cpu && !a.quiet {
        eprintln!("note: --adapter is ignored with --backend cpu");
    }
    let cfg = a.config.resolve()?;
    let budget = match (a.spp, a.time, a.accuracy) {
        (Some(n), _, _) => Budget::Spp(n),
        // values range-checked by check_ranges and Config::validate
        (_, Some(t), _) => Budget::Time { seconds: t, max_spp: cfg.budget.max_spp },
        (_, _, Some(acc)) => {
            if cfg.budget.min_spp > cfg.budget.max_spp {
                bail!(
                    "budget.min_spp={} is out of range: the fewest samples of --accuracy, at most \
                             budget.max_spp={}",
                    cfg.budget.min_spp,
                    cfg.budget.max_spp
                );
            }
            Budget::Accuracy { accuracy: acc, min_spp: cfg.budget.min_spp, max_spp: cfg.budget.max_spp }
        }
        _ => Budget::Spp(32),
    };
    let req = RenderRequest {
        scene: a.scene.clone(),
        camera: a.camera.clone(),
        lookat: a.lookat.clone(),
        fov: a.fov,
        method: a.method,
        backend: a.backend,
        adapter: a.adapter.clone(),
        caster: caster_kind(Some(cfg.pt.caster.as_str()).filter(|c| *c != "auto"))?,
        width: a.width,
        height: a.height,
        budget,
        params: cfg.pt_params(a.seed),
        quiet: a.quiet,
        strict: a.strict,
        ic: a.ic.options(&cfg, a.seed),
        denoise: a.denoise,
        aov: a.aov.clone(),
        crop: a.crop.as_deref().map(irrcache::cli::parse_crop).transpose()?,
        config: cfg.clone(),
    };
    if a.ic.ic_load.is_some() && a.method == render::Method::Ic {
        let given = irrcache::cli::build_keys_changed(&cfg);
        if !given.is_empty() {
            eprintln!(
                "warning: --ic-load: {} ignored: the cache was built with its own settings (the stats report them)",
                given.join(", ")
            );
        }
    }
    if let Some(d) = &a.ic.dump {
        if a.method != render::Method::Ic {
            bail!("--dump writes the irradiance cache build's images: it needs --method ic");
        }
        irrcache::cli::check_dump_dir(d)?;
    }
    let stem = a
        .scene
        .as_ref()
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "cornell-box".into());
    let exr = a.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.exr")));
    let png = a.png.clone().or_else(|| Some(exr.with_extension("png")));
    check_extension("-o", Some(&exr), "exr")?;
    check_extension("--png", png.as_deref(), "png")?;
    check_outputs(
        &[
            ("the EXR output (-o)", Some(&exr)),
            ("the PNG output (--png)", png.as_deref()),
            ("--stats", a.stats.as_deref()),
            ("--ic-save", a.ic.ic_save.as_deref()),
        ],
        &[("scene", a.scene.as_deref()), ("--ic-load cache", a.ic.ic_load.as_deref())],
    )?;
    let progress = irrcache::progress::Reporter::new(a.quiet);
    let r = render::render(&req, &progress)?;
    render::write_outputs(&r, &exr, png.as_deref(), a.exposure, a.stats.as_deref())?;
    if r.stats.interrupted {
        // the image so far is written and flagged; the exit status is still an interrupt's
        eprintln!(
            "irrcache: interrupted: wrote the image so far ({:.1} spp mean; `{}` in its header) to {}",
            r.stats.pt.spp_mean,
            render::INTERRUPTED_NOTE,
            irrcache::reference::files::printable(&exr.display().to_string())
        );
        std::process::exit(130);
    }
    if !a.quiet {
        let s = &r.stats.pt;
        eprintln!(
            "{}: {}x{}, {} triangles, {}, {}, {:.2} Mrays/s, {:.1} spp mean -> {}{}",
            irrcache::reference::files::printable(&r.stats.scene),
            s.width,
            s.height,
            r.stats.triangles,
            r.stats
                .gpu
                .as_ref()
                .map(|g| format!("GPU {}", g.device))
                .unwrap_or_else(|| format!("CPU via {}", r.stats.caster)),
            // the whole run's time first: an IC run's build and refinement are most of it
            match &r.stats.ic {
                Some(ic) => format!(
                    "{:.2} s ({} {:.2} s, refinement {:.2} s, final render {:.2} s{})",
                    ic.seconds_total + r.stats.seconds_denoise,
                    // (a loaded cache is named as such, not as a build that took no time)
                    if ic.loaded_from.is_some() { "cache loaded in" } else { "build" },
                    ic.seconds_build,
                    ic.improve.as_ref().map_or(0.0, |i| i.seconds),
                    s.seconds_render,
                    if r.stats.seconds_denoise > 0.0 {
                        format!(", denoise {:.2} s", r.stats.seconds_denoise)
                    } else {
                        String::new()
                    }
                ),
                None if r.stats.seconds_denoise > 0.0 => format!(
                    "{:.2} s (render {:.2} s, denoise {:.2} s)",
                    s.seconds_render + r.stats.seconds_denoise,
                    s.seconds_render,
                    r.stats.seconds_denoise
                ),
                None => format!("{:.2} s", s.seconds_render),
            },
            s.rays_per_second / 1e6,
            s.spp_mean,
            exr.display(),
            png.map(|p| format!(", {}", p.display())).unwrap_or_default()
        );
        if let Some(ic) = &r.stats.ic {
            let origin = match &ic.loaded_from {
                Some(f) => format!("loaded from {f} in {:.2} s", ic.seconds_build),
                None => format!("build {:.2} s", ic.seconds_build),
            } + &ic
                .improve
                .as_ref()
                .and_then(|i| {
                    i.densify.last().map(|d| {
                        format!(
                            ", densified to κ {:.2} (+{} records, {:.2} s)",
                            d.kappa,
                            i.densify.iter().map(|x| x.records_added).sum::<usize>(),
                            i.densify.iter().map(|x| x.seconds).sum::<f64>()
                        )
                    })
                })
                .unwrap_or_default()
                + &ic
                    .improve
                    .as_ref()
                    .map(|i| &i.refine)
                    .filter(|f| !f.generations.is_empty())
                    .map(|f| {
                        format!(
                            ", refined {:.2} s ({} generation{}, {:.0} hemisphere rays per record in all)",
                            f.seconds,
                            f.generations.len(),
                            if f.generations.len() == 1 { "" } else { "s" },
                            f.mean_samples_per_record
                        )
                    })
                    .unwrap_or_default();
            let cp = &ic.cache_params;
            let scale = if !cp.extrapolates_translation() {
                "no translational extrapolation".to_string()
            } else {
                let fitted = ic.build.as_ref().filter(|b| b.gradient_fit_pairs > 0 && cp.translational_fit);
                match fitted {
                    Some(b) => format!(
                        "translational scale {:.2} (fitted to {} record pairs)",
                        cp.translational_scale, b.gradient_fit_pairs
                    ),
                    None => format!("translational scale {:.2}", cp.translational_scale),
                }
            };
            let reuse = match (cp.reuse_group, ic.build.as_ref()) {
                        (g, Some(b)) if g > 1 => format!(
                            ", path reuse in groups of {g} on {} of {} batches (the others quieter than {}, or too big for the device): {:.2} s, {} shadow rays",
                            b.reuse_batches,
                            b.reuse_batches + b.reuse_batches_skipped,
                            cp.reuse_min_error,
                            b.seconds_reuse,
                            b.reuse_rays
                        ),
                        (g, None) if g > 1 => format!(", path reuse in groups of {g}"),
                        _ => String::new(),
                    };
            eprintln!(
                        "  irradiance cache: {} records ({:.0} samples each{reuse}), {origin}, {scale}, final render {:.2} s ({:.2} s in all), {} lookups, {} misses, {} reused (ic/primary)",
                        ic.records, ic.mean_samples_per_record, ic.seconds_render, ic.seconds_total, ic.lookups, ic.misses, ic.reused
                    );
        }
        if let Some(c) = &r.stats.crop {
            eprintln!(
                "  tile {},{},{},{} of the {}x{} frame (irrcache merge assembles the tiles)",
                c.x0, c.y0, c.x1, c.y1, r.stats.frame_width, r.stats.frame_height
            );
        }
    }
    Ok(())
}

fn config_cmd(a: irrcache::cli::ConfigCmdArgs) -> Result<()> {
    let c = a.config.resolve()?;
    if a.markdown {
        outln!("{}", irrcache::reference::config::Config::reference_table().trim_end());
    } else if a.list {
        for (d, v) in c.values() {
            outln!("{} = {v}    # {}", d.key, d.meaning);
        }
    } else {
        outln!("{}", c.to_toml().trim_end());
    }
    Ok(())
}

fn merge_cmd(m: irrcache::cli::MergeArgs) -> Result<()> {
    let png = m.png.clone().unwrap_or_else(|| m.output.with_extension("png"));
    check_extension("-o", Some(&m.output), "exr")?;
    check_extension("--png", Some(&png), "png")?;
    let inputs: Vec<(&str, Option<&std::path::Path>)> = m.tiles.iter().map(|t| ("tile", Some(t.as_path()))).collect();
    check_outputs(&[("the EXR output (-o)", Some(&m.output)), ("the PNG output (--png)", Some(&png))], &inputs)?;
    let merged = irrcache::merge::merge(&m.tiles)?;
    merged.image.write_exr(&m.output)?;
    merged.image.write_png(&png, m.exposure)?;
    if !m.quiet {
        eprintln!(
            "merge: {} tiles -> {}x{} frame {}, {}",
            merged.tiles,
            merged.image.width,
            merged.image.height,
            m.output.display(),
            png.display()
        );
    }
    Ok(())
}

fn compare_cmd(c: irrcache::cli::CompareArgs) -> Result<()> {
    check_extension("--diff", c.diff.as_deref(), "png")?;
    check_extension("--flip", c.flip.as_deref(), "png")?;
    check_outputs(
        &[("--diff", c.diff.as_deref()), ("--flip", c.flip.as_deref())],
        &[("image", Some(&c.a)), ("reference image", Some(&c.b))],
    )?;
    // both headers before any pixels: sizes that differ or do not fit the memory limit are refused first
    let (sa, sb) = (Image::exr_size(&c.a)?, Image::exr_size(&c.b)?);
    if sa != sb {
        bail!("image sizes differ: {}x{} ({}) vs {}x{} ({})", sa.0, sa.1, c.a.display(), sb.0, sb.1, c.b.display());
    }
    let need = sa.0 as u64 * sa.1 as u64 * COMPARE_BYTES_PER_PIXEL;
    let limit = irrcache::reference::files::memory_limit();
    if need > limit {
        bail!(
            "comparing {}x{} images needs about {}, over the memory limit of {} (--max-memory)",
            sa.0,
            sa.1,
            human_bytes(need),
            human_bytes(limit)
        );
    }
    let a = render::read_image(&c.a)?;
    let b = render::read_image(&c.b)?;
    let cmp = metrics::compare(&a, &b)?;
    if let Some(d) = &c.diff {
        metrics::difference(&a, &b, c.scale)?.write_png(d, 0.0)?;
    }
    if let Some(f) = &c.flip {
        irrcache::report::write_rgb8_png(f, &metrics::flip_map_rgb8(&a, &b)?, a.width, a.height)?;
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

/// `0.1.0 (commit 1a2b3c4d5e; features embree, denoise; Embree 4.4.0, OpenImageDenoise 2.5.1)`
fn version_line() -> String {
    let mut features = Vec::new();
    if cfg!(feature = "embree") {
        features.push("embree");
    }
    if cfg!(feature = "denoise") {
        features.push("denoise");
    }
    let mut libs = vec![];
    if let Some(v) = irrcache::reference::accel::embree_version() {
        libs.push(format!("Embree {v}"));
    }
    if let Some(v) = irrcache::denoise::version() {
        libs.push(format!("OpenImageDenoise {v}"));
    }
    libs.push("wgpu 30".into());
    format!(
        "{} (commit {}; features {}; {})",
        env!("CARGO_PKG_VERSION"),
        env!("IRRCACHE_GIT_COMMIT"),
        if features.is_empty() { "none".to_string() } else { features.join(", ") },
        libs.join(", ")
    )
}

fn main() {
    if log::set_logger(&Warnings).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    // argument errors: one line and exit status 1, as every other error (clap's own are several lines, status 2);
    // help and version print as clap prints them
    let mut command = <Cli as clap::CommandFactory>::command();
    // (the libraries are asked for their versions only when the version is asked for: each answer opens a device)
    if std::env::args().skip(1).any(|a| a == "--version" || a == "-V") {
        command = command.version(&*Box::leak(version_line().into_boxed_str()));
    }
    let parsed = command.try_get_matches().and_then(|m| <Cli as clap::FromArgMatches>::from_arg_matches(&m));
    let cli = match parsed {
        Ok(x) => x,
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp
                    | clap::error::ErrorKind::DisplayVersion
                    | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("invalid arguments").trim_start_matches("error: ");
            eprintln!(
                "irrcache: error: {} (irrcache --help lists the flags)",
                irrcache::reference::files::printable(first)
            );
            std::process::exit(1);
        }
    };
    // Mesa's Vulkan loader complains on every device open when XDG_RUNTIME_DIR is unset (CI, cron): give it one,
    // so error output stays one line. One folder per user, kept (so no exit, however abrupt, leaves one behind),
    // used only if it is a real directory of ours with mode 0700.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        if let Some(d) = private_runtime_dir() {
            std::env::set_var("XDG_RUNTIME_DIR", &d);
        }
    }
    irrcache::reference::files::guard_process();
    let r = run(cli);
    if let Err(e) = r {
        // the reader of standard output went away (`| head`, `| true`): nothing to say, nothing failed here
        if e.chain()
            .any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe))
        {
            std::process::exit(0);
        }
        // one clear line naming the problem (with its causes)
        let mut msg = format!("irrcache: error: {e}");
        for c in e.chain().skip(1) {
            msg.push_str(&format!(": {c}"));
        }
        // (control characters from inputs, names and paths shown escaped)
        eprintln!("{}", irrcache::reference::files::printable(&msg));
        std::process::exit(1);
    }
}

/// `$TMPDIR/irrcache-xdg-UID`, created 0700 if absent; None unless it is a directory (not a link) owned by us
/// with no access for others.
fn private_runtime_dir() -> Option<PathBuf> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt};
        let uid = std::fs::metadata("/proc/self").ok()?.uid();
        let d = std::env::temp_dir().join(format!("irrcache-xdg-{uid}"));
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&d);
        let m = std::fs::symlink_metadata(&d).ok()?;
        (m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0).then_some(d)
    }
    #[cfg(not(unix))]
    {
        None
    }
}
