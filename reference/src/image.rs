//! Linear RGB images, EXR (linear) and PNG (sRGB, exposure) I/O. Files are written whole or not at all:
//! into a temporary file beside the target, then renamed over it.
use crate::scene::linear_to_srgb;
use glam::Vec3;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// row-major, y = 0 at the top
    pub data: Vec<Vec3>,
}

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot write {path}: {msg}")]
    Write { path: PathBuf, msg: String },
    #[error("cannot read {path}: {msg}")]
    Read { path: PathBuf, msg: String },
    #[error("image sizes differ: {0}x{1} vs {2}x{3}")]
    SizeMismatch(u32, u32, u32, u32),
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image { width, height, data: vec![Vec3::ZERO; (width * height) as usize] }
    }
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.data[(y * self.width + x) as usize]
    }
    pub fn mean(&self) -> Vec3 {
        let s = self.data.iter().fold(glam::DVec3::ZERO, |a, v| a + v.as_dvec3());
        (s / self.data.len().max(1) as f64).as_vec3()
    }

    pub fn write_exr(&self, path: &Path) -> Result<(), ImageError> {
        let werr = |msg: String| ImageError::Write { path: path.to_path_buf(), msg };
        atomic_write(path, |tmp| {
            exr::prelude::write_rgb_file(tmp, self.width as usize, self.height as usize, |x, y| {
                let v = self.data[y * self.width as usize + x];
                (v.x, v.y, v.z)
            })
            .map_err(|e| e.to_string())
        })
        .map_err(werr)
    }

    pub fn read_exr(path: &Path) -> Result<Image, ImageError> {
        let rerr = |msg: String| ImageError::Read { path: path.to_path_buf(), msg };
        if !path.exists() {
            return Err(rerr("no such file".into()));
        }
        let img = exr::prelude::read_first_rgba_layer_from_file(
            path,
            |res, _| Image::new(res.width() as u32, res.height() as u32),
            |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width as usize;
                img.data[pos.y() * w + pos.x()] = Vec3::new(r, g, b);
            },
        )
        .map_err(|e| rerr(e.to_string()))?;
        Ok(img.layer_data.channel_data.pixels)
    }

    /// 8-bit sRGB after exposure (2^stops) and clamping.
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let k = 2f32.powf(exposure);
        self.data
            .iter()
            .flat_map(|v| {
                let c = (*v * k).to_array();
                c.map(|x| (linear_to_srgb(if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 }) * 255.0 + 0.5) as u8)
            })
            .collect()
    }

    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<(), ImageError> {
        let bytes = self.to_srgb8(exposure);
        atomic_write(path, |tmp| {
            image::save_buffer_with_format(tmp, &bytes, self.width, self.height, image::ColorType::Rgb8, image::ImageFormat::Png).map_err(|e| e.to_string())
        })
        .map_err(|msg| ImageError::Write { path: path.to_path_buf(), msg })
    }
}

/// Write through a temporary file in the same directory and rename it over `path`.
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(format!("directory {} does not exist", dir.display()));
    }
    let name = path.file_name().ok_or("not a file path")?.to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            e.to_string()
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Atomic text/bytes file write (stats JSON, reports).
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    atomic_write(path, |tmp| std::fs::write(tmp, bytes).map_err(|e| e.to_string())).map_err(|msg| ImageError::Write { path: path.to_path_buf(), msg })
}
