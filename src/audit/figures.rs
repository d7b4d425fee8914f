//! The paper's figures for the IC run that pays most: equal-time crops (Fig. 3), the ×16 difference (Fig. 4) and the
//! record positions of the build's last pass (Fig. 5), with that run's image and the reference as PNGs.
use anyhow::{bail, Result};
use irrcache_reference::{image::Image, metrics};
use std::path::Path;

fn crop(img: &Image, x0: u32, y0: u32, w: u32, h: u32, zoom: u32) -> Image {
    let mut out = Image::new(w * zoom, h * zoom);
    for y in 0..h * zoom {
        for x in 0..w * zoom {
            out.data[(y * w * zoom + x) as usize] =
                img.get((x0 + x / zoom).min(img.width - 1), (y0 + y / zoom).min(img.height - 1));
        }
    }
    out
}

fn side_by_side(panels: &[Image]) -> Image {
    let h = panels.iter().map(|p| p.height).max().unwrap_or(1);
    let gap = 2;
    let w: u32 = panels.iter().map(|p| p.width + gap).sum::<u32>() - gap;
    let mut out = Image::new(w, h);
    let mut x0 = 0;
    for p in panels {
        for y in 0..p.height {
            for x in 0..p.width {
                out.data[(y * w + x0 + x) as usize] = p.get(x, y);
            }
        }
        x0 += p.width + gap;
    }
    out
}

/// The figures of the IC run `ic` (its image, record accuracy and seconds) against `reference` and the PT run
/// nearest to it in time among `images` (label, seconds, image), into `out`, named after the scene's slug `name`.
/// Returns the names of the files written.
pub(super) fn write_figures(
    out: &Path,
    name: &str,
    reference: &Image,
    ic: (&Image, f32, f64),
    images: &[(String, f64, Image)],
) -> Result<Vec<String>> {
    let (ic_img, acc, t_ic) = ic;
    let (w, h) = (reference.width, reference.height);
    let mut files = Vec::new();
    let (_, _, pt_img) = images
        .iter()
        .filter(|(n, _, _)| n.starts_with("pt"))
        .min_by(|a, b| (a.1.ln() - t_ic.ln()).abs().total_cmp(&(b.1.ln() - t_ic.ln()).abs()))
        .unwrap();
    let (cw, ch) = ((w / 2).max(1), (h / 2).max(1));
    let zoom = (256 / cw.max(1)).clamp(1, 8);
    let fig3 = side_by_side(&[
        crop(reference, w / 4, h / 4, cw, ch, zoom),
        crop(pt_img, w / 4, h / 4, cw, ch, zoom),
        crop(ic_img, w / 4, h / 4, cw, ch, zoom),
    ]);
    let f = format!("fig3-equal-time-{name}.png");
    fig3.write_png(&out.join(&f), 0.0)?;
    files.push(f);
    let f = format!("fig4-diff16-{name}.png");
    metrics::difference(ic_img, reference, 16.0)?.write_png(&out.join(&f), 0.0)?;
    files.push(f);
    let f = format!("ic-{name}.png");
    ic_img.write_png(&out.join(&f), 0.0)?;
    files.push(f);
    let f = format!("reference-{name}.png");
    reference.write_png(&out.join(&f), 0.0)?;
    files.push(f);
    // the record positions of the best run's last pass
    let dump = out.join(format!("dump-{name}-ic{acc}"));
    if let Some(last) = std::fs::read_dir(&dump).ok().and_then(|d| {
        d.flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("records_pass"))
            .max_by_key(|n| n.trim_start_matches("records_pass").trim_end_matches(".png").parse::<u32>().unwrap_or(0))
    }) {
        let f = format!("fig5-records-{name}.png");
        // read as a regular file (a planted link to a device or a FIFO is refused) and written by the one
        // temporary-then-rename writer
        let src = dump.join(&last);
        if !std::fs::symlink_metadata(&src).is_ok_and(|m| m.file_type().is_file()) {
            bail!("{}: not a regular file the build wrote (a link or something planted); refusing to copy it into the report", src.display());
        }
        let bytes = irrcache_reference::files::read_regular(&src, irrcache_reference::files::memory_limit())
            .map_err(|e| anyhow::anyhow!("{}: {e}", src.display()))?;
        irrcache_reference::image::write_file_atomic(&out.join(&f), &bytes)?;
        files.push(f);
    }
    Ok(files)
}
