//! Materials and their base-colour textures: values range-checked, each texture decoded once, as sRGB, under the
//! side and memory limits.
use super::accessor::view_bytes;
use crate::files::human_bytes;
use crate::image::srgb_to_linear;
use crate::scene::uri::{read_uri, uri_label};
use crate::scene::{item_label, short, LoadLimits, Material, SceneError, Texture};
use glam::Vec3;
use std::path::Path;

/// Which UVs a material's base-colour texture reads: the set its textureInfo names (`texCoord`, or
/// KHR_texture_transform's override) through the extension's affine map. The loader bakes the map into the UVs
/// the triangles store (it is affine, so it commutes with barycentric interpolation); the base colour is the only
/// texture read, so a primitive never needs two sets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct UvMap {
    /// TEXCOORD_<set>
    pub(crate) set: u32,
    /// u' = m[0] u + m[1] v + m[2], v' = m[3] u + m[4] v + m[5]; None: the UVs as stored
    pub(crate) m: Option<[f64; 6]>,
    /// the material has a base-colour texture (its primitives need the set)
    pub(crate) textured: bool,
}

impl UvMap {
    /// KHR_texture_transform's T · R · S. The README's GLSL matrix reads as rows (as its own example, "the lower left
    /// quadrant … rotated clockwise 90°", and Khronos' sample viewer, three.js and Cesium have it):
    /// u' = sx cos r · u + sy sin r · v + ox, v' = −sx sin r · u + sy cos r · v + oy.
    fn transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Result<[f64; 6], String> {
        if !(offset.iter().chain(&scale).all(|x| x.is_finite()) && rotation.is_finite()) {
            return Err(format!(
                "KHR_texture_transform offset {offset:?}, rotation {rotation}, scale {scale:?} must be finite"
            ));
        }
        let (s, c) = (rotation as f64).sin_cos();
        let (sx, sy) = (scale[0] as f64, scale[1] as f64);
        Ok([sx * c, sy * s, offset[0] as f64, -sx * s, sy * c, offset[1] as f64])
    }

    /// One stored UV through the map.
    pub(crate) fn apply(&self, uv: glam::Vec2) -> glam::Vec2 {
        match self.m {
            None => uv,
            Some(m) => {
                let (u, v) = (uv.x as f64, uv.y as f64);
                glam::Vec2::new((m[0] * u + m[1] * v + m[2]) as f32, (m[3] * u + m[4] * v + m[5]) as f32)
            }
        }
    }
}

/// The file's materials, in its order (a primitive's material index is one of theirs).
pub(super) struct Materials {
    pub(super) materials: Vec<Material>,
    /// per material, the UVs its base-colour texture reads
    pub(super) uv_maps: Vec<UvMap>,
    /// the decoded base-colour textures (`Material::base_color_texture` indexes them)
    pub(super) textures: Vec<Texture>,
    /// what the values raised (a base colour above 1)
    pub(super) warnings: Vec<String>,
}

/// The file's materials and the textures they use as base colour; `bytes_planned` grows by the decoded texels,
/// refused past the memory limit.
pub(super) fn read_materials(
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    base: Option<&Path>,
    label: &str,
    limits: &LoadLimits,
    bytes_planned: &mut u64,
) -> Result<Materials, SceneError> {
    let too_large = |msg: String| SceneError::TooLarge { path: label.to_string(), msg };
    // textures (only those used as base colour), decoded as sRGB
    let mut image_to_texture: Vec<Option<u32>> = vec![None; doc.images().len()];
    let mut textures = Vec::new();
    let mut materials = Vec::new();
    let mut uv_maps = Vec::new();
    let mut warnings = Vec::new();
    for m in doc.materials() {
        let merr = |msg: String| SceneError::Material {
            path: label.into(),
            material: item_label(m.index().unwrap_or(0), m.name()),
            msg,
        };
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let base_color = Vec3::new(bc[0], bc[1], bc[2]);
        if !(base_color.is_finite() && base_color.min_element() >= 0.0) {
            return Err(merr(format!("baseColorFactor {:?} must be finite and non-negative", base_color.to_array())));
        }
        if base_color.max_element() > 1.0 {
            warnings.push(format!(
                "material {}: baseColorFactor {:?} is above 1 (reflects more light than it receives)",
                item_label(m.index().unwrap_or(0), m.name()),
                base_color.to_array()
            ));
        }
        let mut tex = None;
        let mut uv_map = UvMap::default();
        if let Some(info) = pbr.base_color_texture() {
            let tt = info.texture_transform();
            uv_map = UvMap {
                set: tt.as_ref().and_then(|t| t.tex_coord()).unwrap_or(info.tex_coord()),
                m: tt.map(|t| UvMap::transform(t.offset(), t.rotation(), t.scale())).transpose().map_err(merr)?,
                textured: true,
            };
            let img = info.texture().source();
            let idx = img.index();
            if image_to_texture[idx].is_none() {
                let t =
                    decode_image(&img, buffers, base, limits.max_file_bytes).map_err(|msg| SceneError::Texture {
                        path: label.into(),
                        index: idx,
                        name: img
                            .name()
                            .map(|n| short(n, 80))
                            .or_else(|| match img.source() {
                                gltf::image::Source::Uri { uri, .. } => Some(uri_label(uri)),
                                _ => None,
                            })
                            .unwrap_or_else(|| "embedded".into()),
                        msg,
                    })?;
                *bytes_planned += t.texels.len() as u64 * std::mem::size_of::<Vec3>() as u64;
                if *bytes_planned > limits.max_bytes {
                    return Err(too_large(format!(
                        "its buffers and textures need {}, over the memory limit of {}",
                        human_bytes(*bytes_planned),
                        human_bytes(limits.max_bytes)
                    )));
                }
                image_to_texture[idx] = Some(textures.len() as u32);
                textures.push(t);
            }
            tex = image_to_texture[idx];
        }
        let strength = m.emissive_strength().unwrap_or(1.0);
        let ef = Vec3::from(m.emissive_factor());
        if !(ef.is_finite() && ef.min_element() >= 0.0 && strength.is_finite() && strength >= 0.0) {
            return Err(merr(format!(
                "emission (emissiveFactor {:?} x strength {strength}) must be finite and non-negative",
                ef.to_array()
            )));
        }
        let e = ef * strength;
        if !e.is_finite() {
            return Err(merr(format!("emission (emissiveFactor {:?} x strength {strength}) overflows", ef.to_array())));
        }
        let ior = m.ior().unwrap_or(1.5);
        if !(ior.is_finite() && ior >= 1.0) {
            return Err(merr(format!("ior {ior} must be a finite number >= 1")));
        }
        uv_maps.push(uv_map);
        materials.push(Material {
            base_color,
            base_color_texture: tex,
            metallic: pbr.metallic_factor().clamp(0.0, 1.0),
            roughness: pbr.roughness_factor().clamp(0.0, 1.0),
            ior,
            emission: e,
        });
    }
    Ok(Materials { materials, uv_maps, textures, warnings })
}

fn decode_image(img: &gltf::Image, buffers: &[Vec<u8>], base: Option<&Path>, max: u64) -> Result<Texture, String> {
    let bytes = match img.source() {
        gltf::image::Source::Uri { uri, .. } => read_uri(uri, base, max, false)?,
        gltf::image::Source::View { view, .. } => view_bytes(&view, buffers)?.to_vec(),
    };
    let dynimg = decode_bounded(&bytes)?;
    let rgb = dynimg.to_rgb8();
    let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
    Ok(Texture {
        width: rgb.width(),
        height: rgb.height(),
        texels: rgb.pixels().map(|p| Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize])).collect(),
    })
}

/// Decoder working memory, the RGB8 copy and the linear texels, per pixel (a 16-bit RGBA PNG decodes to 8 bytes).
const TEXTURE_BYTES_PER_PIXEL: u64 = 8 + 3 + 12;

/// Decode a PNG or JPEG only after its header's size passed the side limit and the memory limit, with the
/// decoder's own allocations capped as well: a small file that declares 23,170² pixels is refused, not decoded.
fn decode_bounded(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let reader =
        || image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| e.to_string());
    let (w, h) = reader()?.into_dimensions().map_err(|e| e.to_string())?;
    let side = crate::image::MAX_SIDE;
    if w == 0 || h == 0 || w > side || h > side {
        return Err(format!("its header claims {w}x{h} pixels; a texture is 1 to {side} pixels per side"));
    }
    let need = w as u64 * h as u64 * TEXTURE_BYTES_PER_PIXEL;
    let limit = crate::files::memory_limit();
    if need > limit {
        return Err(format!(
            "its {w}x{h} pixels need about {}, over the memory limit of {} (--max-memory)",
            crate::files::human_bytes(need),
            crate::files::human_bytes(limit)
        ));
    }
    let mut r = reader()?;
    let mut lim = image::Limits::default();
    lim.max_image_width = Some(w);
    lim.max_image_height = Some(h);
    lim.max_alloc = Some(need);
    r.limits(lim);
    r.decode().map_err(|e| e.to_string())
}
