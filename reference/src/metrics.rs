//! Image error metrics. Two PSNR definitions, both stated because papers mix them:
//! - `psnr_linear`: on linear HDR values clamped to [0, 1], peak 1: 10·log10(1 / MSE);
//! - `psnr_srgb8`: on 8-bit sRGB (the PNG a viewer sees, exposure 0), peak 255 — what the paper's PSNR (png) is.
//!
//! RMSE is on unclamped linear values; relative MSE is mean((a−b)² / (b² + 0.01)) with b the reference (pbrt-v4's
//! imgtool definition); mean FLIP (LDR ꟻLIP, Andersson et al. 2020) through nv-flip on the sRGB images.
use crate::image::{Image, ImageError};
use glam::Vec3;

#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub width: u32,
    pub height: u32,
    pub psnr_linear: f64,
    pub psnr_srgb8: f64,
    pub rmse: f64,
    pub rel_mse: f64,
    pub flip: f64,
    pub mean_a: [f32; 3],
    pub mean_b: [f32; 3],
}

fn same_size(a: &Image, b: &Image) -> Result<(), ImageError> {
    if a.width != b.width || a.height != b.height {
        return Err(ImageError::SizeMismatch(a.width, a.height, b.width, b.height));
    }
    Ok(())
}

fn psnr_from_mse(mse: f64, peak: f64) -> f64 {
    if mse <= 0.0 {
        f64::INFINITY
    } else {
        10.0 * (peak * peak / mse).log10()
    }
}

pub fn psnr_linear(a: &Image, b: &Image) -> f64 {
    let c = |v: f32| if v.is_finite() { v.clamp(0.0, 1.0) as f64 } else { 0.0 };
    let mse =
        a.data.iter().zip(&b.data).map(|(x, y)| (0..3).map(|k| (c(x[k]) - c(y[k])).powi(2)).sum::<f64>()).sum::<f64>()
            / (3 * a.data.len()) as f64;
    psnr_from_mse(mse, 1.0)
}

pub fn psnr_srgb8(a: &Image, b: &Image) -> f64 {
    let (x, y) = (a.to_srgb8(0.0), b.to_srgb8(0.0));
    let mse = x.iter().zip(&y).map(|(&p, &q)| (p as f64 - q as f64).powi(2)).sum::<f64>() / x.len() as f64;
    psnr_from_mse(mse, 255.0)
}

pub fn rmse(a: &Image, b: &Image) -> f64 {
    let mse = a.data.iter().zip(&b.data).map(|(x, y)| (*x - *y).as_dvec3().length_squared()).sum::<f64>()
        / (3 * a.data.len()) as f64;
    mse.sqrt()
}

pub fn rel_mse(a: &Image, reference: &Image) -> f64 {
    a.data
        .iter()
        .zip(&reference.data)
        .map(|(x, y)| (0..3).map(|k| ((x[k] - y[k]) as f64).powi(2) / ((y[k] as f64).powi(2) + 0.01)).sum::<f64>())
        .sum::<f64>()
        / (3 * a.data.len()) as f64
}

pub fn compare(a: &Image, reference: &Image) -> Result<Comparison, ImageError> {
    same_size(a, reference)?;
    Ok(Comparison {
        width: a.width,
        height: a.height,
        psnr_linear: psnr_linear(a, reference),
        psnr_srgb8: psnr_srgb8(a, reference),
        rmse: rmse(a, reference),
        rel_mse: rel_mse(a, reference),
        flip: flip(a, reference)?.0,
        mean_a: a.mean().to_array(),
        mean_b: reference.mean().to_array(),
    })
}

/// |a − b| × scale per channel (the paper's Fig. 4 difference image, ×16).
pub fn difference(a: &Image, b: &Image, scale: f32) -> Result<Image, ImageError> {
    same_size(a, b)?;
    Ok(Image {
        width: a.width,
        height: a.height,
        data: a.data.iter().zip(&b.data).map(|(x, y)| (*x - *y).abs() * scale).collect(),
    })
}

/// Per-pixel Z-test of image `a` (variance-of-mean `va`) against `b` (`vb`): the fraction of pixel channels whose
/// |a − b| / sqrt(va + vb) is below `z`. Channels equal up to float rounding (1e-5 relative, as between two
/// implementations of the same deterministic estimate) pass; where both variances are zero and the values differ
/// by more, they fail.
pub fn z_test_pass_fraction(a: &Image, va: &Image, b: &Image, vb: &Image, z: f32) -> f64 {
    let mut pass = 0usize;
    let mut n = 0usize;
    for i in 0..a.data.len() {
        for k in 0..3 {
            let d = (a.data[i][k] - b.data[i][k]).abs();
            let s = (va.data[i][k] + vb.data[i][k]).sqrt();
            n += 1;
            let scale = a.data[i][k].abs().max(b.data[i][k].abs());
            if d <= 1e-5 * scale || (s > 0.0 && d / s < z) {
                pass += 1;
            }
        }
    }
    pass as f64 / n.max(1) as f64
}

pub fn luminance_image(a: &Image) -> Vec<f32> {
    a.data.iter().map(|v: &Vec3| crate::sampling::luminance(*v)).collect()
}

/// The ꟻLIP error map of `a` against `reference` as 8-bit RGB through ꟻLIP's magma colour map (black: no error,
/// yellow-white: the largest), as the ꟻLIP tool writes it; the same viewing condition as [`flip`].
pub fn flip_map_rgb8(a: &Image, reference: &Image) -> Result<Vec<u8>, ImageError> {
    same_size(a, reference)?;
    let r = nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &reference.to_srgb8(0.0));
    let t = nv_flip::FlipImageRgb8::with_data(a.width, a.height, &a.to_srgb8(0.0));
    Ok(nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE).apply_color_lut(&nv_flip::magma_lut()).to_vec())
}

/// Mean LDR ꟻLIP error (0 = identical) between the sRGB renderings of `a` and the reference `b`, and the error
/// map (per pixel, 0..1). 67 pixels per degree: nv-flip's default viewing condition.
pub fn flip(a: &Image, reference: &Image) -> Result<(f64, Vec<f32>), ImageError> {
    same_size(a, reference)?;
    let r = nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &reference.to_srgb8(0.0));
    let t = nv_flip::FlipImageRgb8::with_data(a.width, a.height, &a.to_srgb8(0.0));
    let map = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec();
    let mean = map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64;
    Ok((mean, map))
}
