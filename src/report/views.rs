//! The viewer's image files: their names under `view/<scene>/` (by scene slug, method and setting) and their writing
//! during the audit (each run's image, ×16 difference and ꟻLIP map; the reference).
use anyhow::{Context, Result};
use irrcache_reference::{
    image::{atomic_write, Image},
    metrics,
};
use std::path::Path;

/// The audit's scene slug (file names of its figures), e.g. `cornell-box`.
pub fn scene_slug(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// A file-name-safe form of a method or setting: ASCII letters, digits and '.' kept, every other run of characters
/// one '-' (`accuracy 0.2, 16 spp` → `accuracy-0.2-16-spp`, `pt+oidn` → `pt-oidn`); never contains '_'.
fn part(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '.' {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

/// What one run's view files show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewKind {
    Image,
    Diff16,
    Flip,
}

/// The path, relative to the audit folder, of one run's viewer image.
pub fn view_file(scene: &str, method: &str, setting: &str, kind: ViewKind) -> String {
    let suffix = match kind {
        ViewKind::Image => "",
        ViewKind::Diff16 => "-diff16",
        ViewKind::Flip => "-flip",
    };
    format!("view/{}/{}_{}{suffix}.png", scene_slug(scene), part(method), part(setting))
}

/// The path, relative to the audit folder, of a scene's reference as the viewer shows it.
pub fn reference_file(scene: &str) -> String {
    format!("view/{}/reference.png", scene_slug(scene))
}

pub fn write_rgb8_png(path: &Path, bytes: &[u8], w: u32, h: u32) -> Result<()> {
    atomic_write(path, |tmp| {
        image::save_buffer_with_format(tmp, bytes, w, h, image::ColorType::Rgb8, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
    .map_err(anyhow::Error::msg)
    .with_context(|| format!("writing {}", path.display()))
}

fn ensure_parent(path: &Path) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    Ok(())
}

/// Write one run's viewer images into `out`: the image (8-bit sRGB, exposure 0), |image − reference| × 16, and the
/// ꟻLIP map (magma).
pub fn write_views(out: &Path, scene: &str, method: &str, setting: &str, img: &Image, reference: &Image) -> Result<()> {
    let p = out.join(view_file(scene, method, setting, ViewKind::Image));
    ensure_parent(&p)?;
    img.write_png(&p, 0.0)?;
    metrics::difference(img, reference, 16.0)?
        .write_png(&out.join(view_file(scene, method, setting, ViewKind::Diff16)), 0.0)?;
    let map = metrics::flip_map_rgb8(img, reference)?;
    write_rgb8_png(&out.join(view_file(scene, method, setting, ViewKind::Flip)), &map, img.width, img.height)
}

/// Write a scene's reference as the viewer shows it.
pub fn write_reference_view(out: &Path, scene: &str, reference: &Image) -> Result<()> {
    let p = out.join(reference_file(scene));
    ensure_parent(&p)?;
    Ok(reference.write_png(&p, 0.0)?)
}
