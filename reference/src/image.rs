//! Linear RGB images, EXR (linear) and PNG (sRGB, exposure) I/O. Files are written whole or not at all:
//! into a temporary file beside the target, then renamed over it, and only over a regular file
//! ([`crate::files::atomic_write`]: symlinks are followed to a regular file, anything else is refused).
//! An EXR is read only after its header: a size claim past [`MAX_SIDE`] or the memory limit is refused first.
use glam::Vec3;
use std::path::{Path, PathBuf};

/// The largest image side the renderer makes or reads.
pub const MAX_SIDE: u32 = 16384;

/// sRGB-encoded to linear (the loader decodes 8-bit textures so).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear to sRGB-encoded (PNG output, [`Image::to_srgb8`]).
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The EXR attribute holding a tile's settings.
const TILE_SETTINGS: &str = "irrcache.settings";

/// A tile's place in its frame, and the settings it was rendered with (JSON; equal for tiles of one frame).
#[derive(Clone, Debug, PartialEq)]
pub struct TileInfo {
    pub x0: u32,
    pub y0: u32,
    pub frame_width: u32,
    pub frame_height: u32,
    pub settings: String,
}

struct ExrAttributes {
    image: exr::meta::header::ImageAttributes,
    layer: exr::meta::header::LayerAttributes,
}

/// EXR text attributes hold Latin-1 bytes: JSON with every other character as a \u escape (still valid JSON).
fn ascii_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_ascii() {
            o.push(c);
        } else {
            let mut b = [0u16; 2];
            for u in c.encode_utf16(&mut b) {
                o.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    o
}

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
        Image { width, height, data: vec![Vec3::ZERO; width as usize * height as usize] }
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

    /// [`Image::write_exr`] with text attributes (`irrcache.interrupted`, say) in the layer's header.
    pub fn write_exr_noted(&self, path: &Path, notes: &[(&str, &str)]) -> Result<(), ImageError> {
        use exr::prelude::*;
        let werr = |msg: String| ImageError::Write { path: path.to_path_buf(), msg };
        let mut other = std::collections::HashMap::new();
        for (k, v) in notes {
            let v = Text::new_or_none(ascii_escape(v)).ok_or_else(|| werr(format!("{k} is not ASCII")))?;
            other.insert(Text::from(*k), AttributeValue::Text(v));
        }
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let v = self.data[p.y() * self.width as usize + p.x()];
            (v.x, v.y, v.z)
        });
        let attrs = LayerAttributes { other, ..Default::default() };
        let layer = Layer::new((self.width as usize, self.height as usize), attrs, Encoding::SMALL_LOSSLESS, channels);
        let img = exr::image::Image::from_layer(layer);
        crate::files::atomic_write(path, |tmp| img.write().to_file(tmp).map_err(|e| e.to_string())).map_err(werr)
    }

    /// [`Image::write_exr`] with further named layers after this one (`render --aov`): each with the channels it
    /// names, taken from its image's x, y, z (e.g. `("normal", &n, &["X", "Y", "Z"])`, `("depth", &d, &["Z"])`).
    /// Readers that take the first RGB layer (this crate's, most viewers') see the beauty image.
    pub fn write_exr_layers(&self, path: &Path, extra: &[(&str, &Image, &[&str])]) -> Result<(), ImageError> {
        use exr::prelude::{
            AnyChannel, AnyChannels, Encoding, FlatSamples, ImageAttributes, IntegerBounds, Layer, LayerAttributes,
            SmallVec, WritableImage,
        };
        let werr = |msg: String| ImageError::Write { path: path.to_path_buf(), msg };
        let size = (self.width as usize, self.height as usize);
        let chans = |img: &self::Image, names: &[&str]| -> AnyChannels<FlatSamples> {
            let list = names
                .iter()
                .enumerate()
                .map(|(k, n)| AnyChannel::new(*n, FlatSamples::F32(img.data.iter().map(|p| p[k]).collect())))
                .collect();
            AnyChannels::sort(list)
        };
        let mut layers: SmallVec<[Layer<AnyChannels<FlatSamples>>; 2]> = SmallVec::new();
        // (a multi-part file names every part: the image is "beauty")
        let beauty = LayerAttributes::named("beauty");
        layers.push(Layer::new(size, beauty, Encoding::SMALL_LOSSLESS, chans(self, &["R", "G", "B"])));
        for (name, img, names) in extra {
            if (img.width, img.height) != (self.width, self.height) {
                return Err(werr(format!(
                    "layer {name} is {}x{}, the image {}x{}",
                    img.width, img.height, self.width, self.height
                )));
            }
            layers.push(Layer::new(size, LayerAttributes::named(*name), Encoding::SMALL_LOSSLESS, chans(img, names)));
        }
        let img = exr::image::Image::from_layers(ImageAttributes::new(IntegerBounds::from_dimensions(size)), layers);
        crate::files::atomic_write(path, |tmp| img.write().to_file(tmp).map_err(|e| e.to_string())).map_err(werr)
    }

    /// A text attribute of an EXR's layer (None: not there), as [`Image::write_exr_noted`] wrote it.
    pub fn read_exr_note(path: &Path, key: &str) -> Result<Option<String>, ImageError> {
        let (_, attrs) = Self::read_exr_with_attributes(path)?;
        Ok(match attrs.layer.other.get(&exr::meta::attribute::Text::from(key)) {
            Some(exr::meta::attribute::AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        })
    }

    /// Width and height of an EXR's largest layer, from its header alone (nothing of the pixels is read).
    pub fn exr_size(path: &Path) -> Result<(u32, u32), ImageError> {
        let rerr = |msg: String| ImageError::Read { path: path.to_path_buf(), msg };
        if !path.exists() {
            return Err(rerr("no such file".into()));
        }
        crate::files::check_regular(path).map_err(rerr)?;
        let f = std::fs::File::open(path).map_err(|e| rerr(e.to_string()))?;
        exr_header_size(std::io::BufReader::new(f)).map_err(rerr)
    }

    /// Write a tile of a frame (`render --crop`): the EXR's data window is the tile's place in the frame, its
    /// display window the frame (so viewers such as tev show it in place), and `irrcache.settings` holds what
    /// the tile was rendered with, which `irrcache merge` compares.
    pub fn write_exr_tile(&self, path: &Path, tile: &TileInfo) -> Result<(), ImageError> {
        use exr::prelude::*;
        let werr = |msg: String| ImageError::Write { path: path.to_path_buf(), msg };
        let settings =
            Text::new_or_none(ascii_escape(&tile.settings)).ok_or_else(|| werr("settings are not ASCII".into()))?;
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let v = self.data[p.y() * self.width as usize + p.x()];
            (v.x, v.y, v.z)
        });
        let attrs = LayerAttributes {
            layer_position: Vec2(tile.x0 as i32, tile.y0 as i32),
            other: [(Text::from(TILE_SETTINGS), AttributeValue::Text(settings))].into(),
            ..Default::default()
        };
        let layer = Layer::new((self.width as usize, self.height as usize), attrs, Encoding::SMALL_LOSSLESS, channels);
        let img = exr::image::Image::new(
            ImageAttributes::new(IntegerBounds::new((0, 0), (tile.frame_width as usize, tile.frame_height as usize))),
            layer,
        );
        crate::files::atomic_write(path, |tmp| img.write().to_file(tmp).map_err(|e| e.to_string())).map_err(werr)
    }

    /// Read an EXR with its place in a frame: [`TileInfo`] when it was written by [`Image::write_exr_tile`], None
    /// for a whole-frame image. Sizes are checked as in [`Image::read_exr`].
    pub fn read_exr_tile(path: &Path) -> Result<(Image, Option<TileInfo>), ImageError> {
        let (img, attrs) = Self::read_exr_with_attributes(path)?;
        let rerr = |msg: String| ImageError::Read { path: path.to_path_buf(), msg };
        let Some(exr::meta::attribute::AttributeValue::Text(t)) =
            attrs.layer.other.get(&exr::meta::attribute::Text::from(TILE_SETTINGS))
        else {
            return Ok((img, None));
        };
        let pos = attrs.layer.layer_position;
        let disp = attrs.image.display_window;
        if pos.x() < 0 || pos.y() < 0 || disp.position.x() != 0 || disp.position.y() != 0 {
            return Err(rerr(format!(
                "tile position {:?} or frame origin {:?} is negative or not at 0",
                pos, disp.position
            )));
        }
        let tile = TileInfo {
            x0: pos.x() as u32,
            y0: pos.y() as u32,
            frame_width: disp.size.width() as u32,
            frame_height: disp.size.height() as u32,
            settings: t.to_string(),
        };
        if tile.x0 as u64 + img.width as u64 > tile.frame_width as u64
            || tile.y0 as u64 + img.height as u64 > tile.frame_height as u64
        {
            return Err(rerr(format!(
                "the {}x{} tile at ({}, {}) does not fit its {}x{} frame",
                img.width, img.height, tile.x0, tile.y0, tile.frame_width, tile.frame_height
            )));
        }
        Ok((img, Some(tile)))
    }

    /// Read the first RGB(A) layer; the header is checked first ([`Image::exr_size`]) and the pixels must fit
    /// [`crate::files::memory_limit`].
    pub fn read_exr(path: &Path) -> Result<Image, ImageError> {
        Ok(Self::read_exr_with_attributes(path)?.0)
    }

    fn read_exr_with_attributes(path: &Path) -> Result<(Image, ExrAttributes), ImageError> {
        let rerr = |msg: String| ImageError::Read { path: path.to_path_buf(), msg };
        let (w, h) = Self::exr_size(path)?;
        let f = std::fs::File::open(path).map_err(|e| rerr(e.to_string()))?;
        exr_pixels(std::io::BufReader::new(f), w, h).map_err(rerr)
    }

    /// [`Image::read_exr`] of an EXR in memory (`label` names it in errors): the same header check, memory limit
    /// and decoder, so the fuzz target and its regression tests exercise exactly what `compare` runs.
    pub fn read_exr_bytes(bytes: &[u8], label: &Path) -> Result<Image, ImageError> {
        let rerr = |msg: String| ImageError::Read { path: label.to_path_buf(), msg };
        let (w, h) = exr_header_size(std::io::Cursor::new(bytes)).map_err(rerr)?;
        Ok(exr_pixels(std::io::Cursor::new(bytes), w, h).map_err(rerr)?.0)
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
            image::save_buffer_with_format(
                tmp,
                &bytes,
                self.width,
                self.height,
                image::ColorType::Rgb8,
                image::ImageFormat::Png,
            )
            .map_err(|e| e.to_string())
        })
        .map_err(|msg| ImageError::Write { path: path.to_path_buf(), msg })
    }
}

/// The largest layer's size from an EXR header; a claim past [`MAX_SIDE`] per side is refused.
fn exr_header_size(input: impl std::io::Read) -> Result<(u32, u32), String> {
    let meta = exr::meta::MetaData::read_from_buffered(input, false).map_err(|e| e.to_string())?;
    let (mut w, mut h) = (0usize, 0usize);
    for hd in meta.headers.iter() {
        let s = hd.layer_size;
        if (s.width() as u64).saturating_mul(s.height() as u64) > (w as u64) * (h as u64) {
            (w, h) = (s.width(), s.height());
        }
    }
    if w > MAX_SIDE as usize || h > MAX_SIDE as usize {
        return Err(format!("its header claims {w}x{h} pixels, over the limit of {MAX_SIDE} per side"));
    }
    Ok((w as u32, h as u32))
}

/// The first RGB(A) layer's pixels, at most `w`×`h` (the checked header size), which must fit the memory limit.
fn exr_pixels(input: impl std::io::Read + std::io::Seek, w: u32, h: u32) -> Result<(Image, ExrAttributes), String> {
    let need = w as u64 * h as u64 * std::mem::size_of::<Vec3>() as u64;
    let limit = crate::files::memory_limit();
    if need > limit {
        return Err(format!(
            "{w}x{h} pixels need {}, over the memory limit of {} (--max-memory)",
            crate::files::human_bytes(need),
            crate::files::human_bytes(limit)
        ));
    }
    use exr::prelude::traits::*;
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            move |res, _| {
                // a layer other than the largest may be the RGBA one: never larger than the checked size
                let (rw, rh) = (res.width().min(w as usize), res.height().min(h as usize));
                Image::new(rw as u32, rh as u32)
            },
            |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width as usize;
                if let Some(v) = img.data.get_mut(pos.y() * w + pos.x()) {
                    *v = Vec3::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes();
    // exr decompresses in parallel on a thread pool it builds per read: worth it for large images only (the
    // small ones, the fuzz target's among them, spent most of their time starting threads)
    let img = if (w as u64) * (h as u64) >= 1 << 18 { img } else { img.non_parallel() };
    let img = img.from_buffered(input).map_err(|e| e.to_string())?;
    let attrs = ExrAttributes { image: img.attributes.clone(), layer: img.layer_data.attributes.clone() };
    Ok((img.layer_data.channel_data.pixels, attrs))
}

/// Write through a temporary file beside the target and rename it over `path` (a regular file, absent, or a
/// symlink to a regular file; see [`crate::files`]).
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    crate::files::atomic_write(path, write)
}

/// Atomic text/bytes file write (stats JSON, reports).
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    atomic_write(path, |tmp| std::fs::write(tmp, bytes).map_err(|e| e.to_string()))
        .map_err(|msg| ImageError::Write { path: path.to_path_buf(), msg })
}
