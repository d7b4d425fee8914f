//! Every numeric flag range-checked in one place before any work, and the parsers of flag values (`--max-memory`,
//! `--crop`, the audit's `--ic` ladder, `--dump`'s folder).
use super::args::{BenchCmd, Cli, Cmd, Config};
use anyhow::{bail, Context, Result};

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

/// The audit's `--ic ACC:SPP[:RAYS[:SCALE[:KAPPA]]],...` ladder (or `tT[:…]`, `pT` rungs), range-checked: accuracy in (0, 1], spp in
/// [1, 2^20], the optional first-round rays as `ic.initial_rays` (rounded up to a power of two, at least 64), the optional
/// build scale as `build.resolution_scale` (in (0, 1]) and the optional κ as `ic.kappa` (in (0, 100]); an empty field
/// keeps the default.
pub fn parse_ic_ladder(v: &[String]) -> Result<Vec<crate::audit::IcRung>> {
    const FORM: &str = "accuracy:spp[:rays[:scale[:kappa[:refine]]]], e.g. 0.1:64, 0.2:64:1024, 0.2:64::0.5, 0.2:128:2048::2 or 0.2:64::::0";
    v.iter()
        .map(|x| {
            // pT: one progressive render --time T, each image it delivers a run (a refine share of 0 or a gather
            // would make it one image, so it takes no other field)
            if let Some(t) = x.strip_prefix('p') {
                let t: f32 = t
                    .parse()
                    .with_context(|| format!("--ic {x}: pT takes a time in seconds and nothing else, e.g. p32"))?;
                above("--ic time", t as f64, 0.0, 1e6)?;
                return Ok(crate::audit::IcRung::progressive(t));
            }
            // tT: the default render with --time T
            // tT[:REFINE[:DENSIFY[:GATHER]]]: the default render with --time T (and anytime.refine_share,
            // anytime.densify_share, ic.gather)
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
                progressive: false,
            })
        })
        .collect()
}
