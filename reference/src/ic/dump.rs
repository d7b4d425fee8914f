//! `--dump`: each stage's images of a build, for inspection (the paper's Fig. 5 as `records_pass*.png`).
use super::cache::IrradianceCache;
use super::discontinuity::{Map, Pyramid};
use crate::gbuffer::GBuffer;
use crate::image::Image;
use crate::scene::Camera;
use glam::Vec3;
use std::path::Path;

/// A `--dump` image's write: a failure (a full disk, a name that is one of the run's inputs) is a warning, since
/// the dump only shows the build; the render goes on.
fn dumped(r: Result<(), crate::image::ImageError>) {
    if let Err(e) = r {
        log::warn!("--dump: {e}");
    }
}

fn map_image(m: &Map) -> Image {
    Image { width: m.width, height: m.height, data: m.data.iter().map(|&v| Vec3::splat(v)).collect() }
}

pub(super) fn dump_pyramid(dir: &Path, name: &str, p: &Pyramid, b: &Map) {
    for (l, m) in p.levels.iter().enumerate() {
        dumped(map_image(m).write_png(&dir.join(format!("{name}_level{l}.png")), 0.0));
    }
    dumped(map_image(b).write_png(&dir.join(format!("{name}_blended.png")), 0.0));
}

pub(super) fn dump_mask(dir: &Path, name: &str, w: u32, h: u32, sel: &[u32]) {
    let mut img = Image::new(w, h);
    for &i in sel {
        img.data[i as usize] = Vec3::ONE;
    }
    dumped(img.write_png(&dir.join(format!("{name}.png")), 0.0));
}

/// Record positions over the image (the paper's Fig. 5): every record projected through the camera.
pub(super) fn dump_records(dir: &Path, name: &str, g: &GBuffer, cam: &Camera, cache: &IrradianceCache) {
    let (w, h) = (g.width, g.height);
    let mut img = Image::new(w, h);
    for (i, px) in g.pixels.iter().enumerate() {
        if px.hit() {
            img.data[i] = Vec3::splat(0.15 + 0.1 * px.n().y.abs());
        }
    }
    let t = (0.5 * cam.yfov).tan();
    for r in &cache.records {
        let d = r.p() - cam.position;
        let z = d.dot(cam.forward);
        if z <= 0.0 {
            continue;
        }
        let sx = d.dot(cam.right) / z / (t * w as f32 / h as f32);
        let sy = d.dot(cam.up) / z / t;
        let (x, y) = (((sx + 1.0) * 0.5 * w as f32) as i64, ((1.0 - sy) * 0.5 * h as f32) as i64);
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.data[(y as u32 * w + x as u32) as usize] = Vec3::new(1.0, 0.2, 0.1);
        }
    }
    dumped(img.write_png(&dir.join(format!("{name}.png")), 0.0));
}

/// The first pass's images: the G-buffer's normals and positions (within the scene's bounds `lo`, `hi`), the
/// geometry discontinuity pyramid and the dithered selection.
pub(super) fn dump_first_pass(d: &Path, g: &GBuffer, (lo, hi): (Vec3, Vec3), pyr: &Pyramid, b: &Map, sel: &[u32]) {
    let (w, h) = (g.width, g.height);
    let _ = std::fs::create_dir_all(d);
    let gb = Image { width: w, height: h, data: g.pixels.iter().map(|p| p.n() * 0.5 + Vec3::splat(0.5)).collect() };
    dumped(gb.write_png(&d.join("gbuffer_normals.png"), 0.0));
    let gp = Image {
        width: w,
        height: h,
        data: g
            .pixels
            .iter()
            .map(|p| if p.hit() { (p.p() - lo) / (hi - lo).max(Vec3::splat(1e-9)) } else { Vec3::ZERO })
            .collect(),
    };
    dumped(gp.write_png(&d.join("gbuffer_positions.png"), 0.0));
    dump_pyramid(d, "geometry_disc", pyr, b);
    dump_mask(d, "dither_pass0", w, h, sel);
}

/// A pass's interpolated irradiance (the luminance of E per pixel), as EXR.
pub(super) fn dump_irradiance(d: &Path, pass: u32, w: u32, h: u32, e: &[f32]) {
    let ei = Image { width: w, height: h, data: e.iter().map(|&v| Vec3::splat(v)).collect() };
    dumped(ei.write_exr(&d.join(format!("interpolated_irradiance_pass{pass}.exr"))));
}
