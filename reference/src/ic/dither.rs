//! Stage `ic/dither` (§3.2 "Dithering"): a discontinuity pyramid → a binary image of pixels that get a record.
//! Per pixel, the map is read at every mip level:
//! - F1, deterministic thresholds per level: the representative pixel (centre) of each level-l block is selected
//!   when the block's level-l value reaches `thresholds[l]` — coarse levels with low thresholds spread records
//!   evenly (the last level's 0 puts one record in every block), fine levels with high thresholds add them at
//!   discontinuities;
//! - F2, stochastic with a fixed threshold: pixel x is selected when u(x) < density · blended(x), u from the
//!   shared counter-based stream keyed by (seed, pixel, pass).
use super::discontinuity::{Map, Pyramid};
use crate::rng::Rng;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DitherParams {
    pub thresholds: Vec<f32>,
    pub density: f32,
}

/// Selected pixel indices (ascending), restricted to `eligible` pixels.
pub fn dither(pyr: &Pyramid, blended: &Map, p: &DitherParams, eligible: &[bool], seed: u32, pass: u32) -> Vec<u32> {
    let (w, h) = (blended.width, blended.height);
    let mut sel = vec![false; (w * h) as usize];
    for (l, m) in pyr.levels.iter().enumerate() {
        let Some(&t) = p.thresholds.get(l) else { continue };
        let half = (1u32 << l) / 2;
        for by in 0..m.height {
            for bx in 0..m.width {
                if m.get(bx, by) >= t {
                    let x = ((bx << l) + half).min(w - 1);
                    let y = ((by << l) + half).min(h - 1);
                    sel[(y * w + x) as usize] = true;
                }
            }
        }
    }
    for (i, s) in sel.iter_mut().enumerate() {
        if !*s && Rng::new(seed ^ 0xD17E_0000, i as u32, pass).next_f32() < p.density * blended.data[i] {
            *s = true;
        }
    }
    sel.iter().enumerate().filter(|&(i, &s)| s && eligible[i]).map(|(i, _)| i as u32).collect()
}
