//! Stage `ic/discontinuity` (§3.2): discontinuity maps over mip pyramids.
//!
//! Geometry: mip pyramids of G-buffer positions and normals (2×2 means over hit pixels). At each level,
//! surfDisc = k·normDiff + worldPosDiff, the maxima over the 4-neighbourhood of ‖Δn‖ and ‖Δp‖. To make the map
//! independent of the scene's scale, worldPosDiff is measured in pixel footprints of that level (‖Δp‖ / (2^l·fp)),
//! less the 2 footprints a smooth surface at grazing view produces, divided by 8: a depth edge 10 pixels deep
//! scores 1; normDiff is 0..2 (unit vectors) and k = 1. Values are clamped to [0, 1]; a hit next to a miss
//! scores 1.
//!
//! Irradiance: the same on the cache's interpolated irradiance (luminance): the relative difference
//! |E(x) − E(y)| / (E(x) + E(y)), × `irr_gain`, plus 1 where the cache misses (no record covers the pixel). With
//! `IcParams::brightness` b the relative difference is weighed by ((E(x) + E(y)) / 2Ē)^b (`brightness_weight`): an
//! absolute error wants records where the light is bright.
//!
//! Blending: every level up-scaled (nearest) to full resolution and averaged with weights 2^-l.
use crate::gbuffer::GBuffer;
use glam::Vec3;

#[derive(Clone, Debug)]
pub struct Map {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

impl Map {
    pub fn new(width: u32, height: u32) -> Map {
        Map { width, height, data: vec![0.0; (width * height) as usize] }
    }
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.data[(y * self.width + x) as usize]
    }
}

/// Level l has size ceil(w/2^l) × ceil(h/2^l); level 0 is full resolution.
#[derive(Clone, Debug)]
pub struct Pyramid {
    pub levels: Vec<Map>,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DiscParams {
    /// mip levels (0..levels)
    pub levels: u32,
    /// weight of the normal term
    pub k: f32,
    pub irr_gain: f32,
}

impl Default for DiscParams {
    fn default() -> Self {
        DiscParams { levels: 5, k: 1.0, irr_gain: 4.0 }
    }
}

/// 2×2 downsample of a per-pixel attribute with validity; returns (value, valid).
fn down<T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T> + Default>(
    w: u32,
    h: u32,
    v: &[T],
    ok: &[bool],
) -> (u32, u32, Vec<T>, Vec<bool>) {
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    let mut out = vec![T::default(); (w2 * h2) as usize];
    let mut okk = vec![false; (w2 * h2) as usize];
    for y in 0..h2 {
        for x in 0..w2 {
            let mut s = T::default();
            let mut n = 0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (sx, sy) = (2 * x + dx, 2 * y + dy);
                if sx < w && sy < h && ok[(sy * w + sx) as usize] {
                    s = s + v[(sy * w + sx) as usize];
                    n += 1;
                }
            }
            if n > 0 {
                out[(y * w2 + x) as usize] = s * (1.0 / n as f32);
                okk[(y * w2 + x) as usize] = true;
            }
        }
    }
    (w2, h2, out, okk)
}

/// Max over the 4-neighbourhood of a pairwise difference; `f(a, b)` for valid pairs, 1 for valid-vs-invalid.
fn neighbour_max(w: u32, h: u32, ok: &[bool], f: impl Fn(usize, usize) -> f32) -> Map {
    let mut m = Map::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            if !ok[i] {
                continue;
            }
            let mut d = 0.0f32;
            for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                if nx < 0 || ny < 0 || nx >= w as i32 || ny >= h as i32 {
                    continue;
                }
                let j = (ny as u32 * w + nx as u32) as usize;
                d = d.max(if ok[j] { f(i, j) } else { 1.0 });
            }
            m.data[i] = d.clamp(0.0, 1.0);
        }
    }
    m
}

pub fn geometry_pyramid(g: &GBuffer, p: &DiscParams) -> Pyramid {
    let mut pos: Vec<Vec3> = g.pixels.iter().map(|px| px.p()).collect();
    let mut nrm: Vec<Vec3> = g.pixels.iter().map(|px| px.n()).collect();
    let mut fp: Vec<f32> = g.pixels.iter().map(|px| px.footprint).collect();
    let mut ok: Vec<bool> = g.pixels.iter().map(|px| px.hit()).collect();
    let (mut w, mut h) = (g.width, g.height);
    let mut levels = Vec::new();
    for l in 0..p.levels {
        let m = neighbour_max(w, h, &ok, |i, j| {
            let dn = (nrm[i].normalize_or_zero() - nrm[j].normalize_or_zero()).length();
            let scale = fp[i].max(fp[j]).max(1e-12);
            let dp = ((pos[i] - pos[j]).length() / scale - 2.0).max(0.0) / 8.0;
            p.k * dn + dp
        });
        levels.push(m);
        if l + 1 < p.levels {
            let (w2, h2, pp, ok2) = down(w, h, &pos, &ok);
            let (_, _, nn, _) = down(w, h, &nrm, &ok);
            let (_, _, ff, _) = down(w, h, &fp, &ok);
            // a level-(l+1) pixel spans twice the footprint
            fp = ff.into_iter().map(|f| 2.0 * f).collect();
            pos = pp;
            nrm = nn;
            ok = ok2;
            w = w2;
            h = h2;
        }
    }
    Pyramid { levels }
}

/// `IcParams::brightness` b's weight on the relative irradiance difference of two luminances summing to `s`:
/// (s / 2Ē)^b, Ē = `e_ref`; 1 where b or Ē is not positive. (The GPU twin: `irradiance_pair` in
/// `ic/discontinuity.wgsl`.)
#[inline]
pub fn brightness_weight(s: f32, e_ref: f32, b: f32) -> f32 {
    if b > 0.0 && e_ref > 0.0 {
        (s / (2.0 * e_ref)).powf(b)
    } else {
        1.0
    }
}

/// Irradiance discontinuity pyramid from a pass's interpolated irradiance: its luminance, the cache-hit mask and
/// the brightness weighting.
pub fn irradiance_pyramid(img: &super::IrradianceImage, p: &DiscParams) -> Pyramid {
    let (e, covered, visible) = (img.e, img.covered, img.visible);
    let mut val: Vec<f32> = e.to_vec();
    let mut ok: Vec<bool> = visible.to_vec();
    let mut miss: Vec<f32> = covered.iter().zip(visible).map(|(&c, &v)| if v && !c { 1.0 } else { 0.0 }).collect();
    let (mut w, mut h) = (img.width, img.height);
    let mut levels = Vec::new();
    for l in 0..p.levels {
        let mut m = neighbour_max(w, h, &ok, |i, j| {
            let s = val[i] + val[j];
            if s > 0.0 {
                p.irr_gain * (val[i] - val[j]).abs() / s * brightness_weight(s, img.e_ref, img.brightness)
            } else {
                0.0
            }
        });
        for (d, &ms) in m.data.iter_mut().zip(&miss) {
            *d = (*d + ms).min(1.0);
        }
        levels.push(m);
        if l + 1 < p.levels {
            let (w2, h2, vv, ok2) = down(w, h, &val, &ok);
            let (_, _, mm, _) = down(w, h, &miss, &ok);
            val = vv;
            miss = mm;
            ok = ok2;
            w = w2;
            h = h2;
        }
    }
    Pyramid { levels }
}

/// Up-scale every level (nearest) and average with weights 2^-l.
pub fn blend(p: &Pyramid) -> Map {
    let base = &p.levels[0];
    let mut out = Map::new(base.width, base.height);
    let wsum: f32 = (0..p.levels.len()).map(|l| 0.5f32.powi(l as i32)).sum();
    for y in 0..base.height {
        for x in 0..base.width {
            let mut s = 0.0;
            for (l, m) in p.levels.iter().enumerate() {
                s += 0.5f32.powi(l as i32) * m.get((x >> l).min(m.width - 1), (y >> l).min(m.height - 1));
            }
            out.data[(y * base.width + x) as usize] = s / wsum;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ic::IrradianceImage;

    #[test]
    fn brightness_weighs_the_irradiance_discontinuity() {
        // two 2 × 1 images with the same relative contrast (1 : 3), one 16 × as bright
        let (covered, visible) = ([true; 2], [true; 2]);
        let (dark, bright) = ([0.5, 1.5], [8.0, 24.0]);
        // the paper's: relative (a gain of 1 keeps it under the clamp to 1)
        let p = DiscParams { levels: 1, irr_gain: 1.0, ..Default::default() };
        let map = |e: &[f32], b: f32| {
            let img = IrradianceImage {
                width: 2,
                height: 1,
                e,
                covered: &covered,
                visible: &visible,
                brightness: b,
                e_ref: 1.0,
            };
            irradiance_pyramid(&img, &p).levels[0].data[0]
        };
        assert!((map(&dark, 0.0) - 0.5).abs() < 1e-6 && (map(&bright, 0.0) - 0.5).abs() < 1e-6);
        // b = 1/2: × ((E + E′) / 2Ē)^½ = 1 for the dark pair, 4 for the bright one (clamped to 1)
        assert!((map(&dark, 0.5) - 0.5).abs() < 1e-6);
        assert!(map(&bright, 0.5) > 0.99);
        assert!((map(&[0.125, 0.375], 0.5) - 0.25).abs() < 1e-6, "a quarter as bright: half the weight");
        assert!(
            (brightness_weight(8.0, 1.0, 0.5) - 2.0).abs() < 1e-6
                && brightness_weight(8.0, 0.0, 0.5) == 1.0
                && brightness_weight(8.0, 1.0, 0.0) == 1.0
        );
    }
}
