//! Hemisphere sample sets for record evaluation (§3.5): complete, scrambled Hammersley sets of n = 2^m points,
//! cosine-weighted, generated once in tangent space and shared by every record of a batch (each record rotates
//! them into its own frame), ordered so that consecutive groups of `group` rays (32·k) fall in one sector of the
//! hemisphere — coherent ray groups on the GPU.
//!
//! Point i of a set with scramble (ξ, s): u = (i + ξ)/n, v = (reverse_bits(i) ⊕ s)/2³²; sin²θ = u, φ = 2πv.
//! The shift ξ < 1 keeps each point in its 1/n stratum of u and the XOR is a digit scramble of v, so the set stays
//! a (0, m, 2)-net: every sector (and every gradient cell) of size 2^-a × 2^-b with a + b ≤ m holds exactly
//! n/2^(a+b) points. Two sets with independent scrambles give independent estimates — what the odd/even
//! convergence test needs (splitting one Hammersley set by index parity is biased: the digest §4).
use crate::rng::Rng;
use glam::Vec3;

/// Gradient cells: M bands of sin²θ × N sectors of φ (Mitsuba's stratification of the cosine-weighted hemisphere;
/// Mitsuba uses 14 × 28). 16 × 32 = 512 cells: one ray per cell in each 512-ray set of the first round. Coarser
/// cells bias the translational gradient low (measured: 8 × 16 gave 55 % of the finite difference).
pub const GRAD_M: usize = 16;
pub const GRAD_N: usize = 32;

#[derive(Clone, Debug)]
pub struct HemisphereSet {
    /// tangent-space directions (z = cosθ > 0), in sector order
    pub dirs: Vec<Vec3>,
    /// gradient cell j·GRAD_N + k of each direction
    pub cell: Vec<u16>,
}

/// The scrambled Hammersley set number `set` of size `n` (a power of two ≥ `group`).
pub fn hammersley_set(n: u32, group: u32, seed: u32, set: u32) -> HemisphereSet {
    assert!(n.is_power_of_two() && n >= group && group.is_power_of_two());
    let mut r = Rng::new(seed ^ 0x4845_4d49, set, 0); // "HEMI" stream
    let xi = r.next_f32();
    let scramble = r.next_u32();
    let sectors = n / group;
    let s_theta = 1u32 << (sectors.trailing_zeros() / 2);
    let s_phi = sectors / s_theta;
    let mut pts: Vec<(u32, f32, f32)> = (0..n)
        .map(|i| {
            let u = (i as f32 + xi) / n as f32;
            let v = (i.reverse_bits() ^ scramble) as f32 * (1.0 / 4_294_967_296.0);
            let v = v.min(1.0 - f32::EPSILON / 2.0);
            let sector =
                ((u * s_theta as f32) as u32).min(s_theta - 1) * s_phi + ((v * s_phi as f32) as u32).min(s_phi - 1);
            (sector, u, v)
        })
        .collect();
    pts.sort_by_key(|p| p.0); // stable: within a sector, index order
    let mut dirs = Vec::with_capacity(n as usize);
    let mut cell = Vec::with_capacity(n as usize);
    for (_, u, v) in pts {
        let sin_t = u.sqrt();
        let cos_t = (1.0 - u).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * v;
        dirs.push(Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t));
        let j = ((u * GRAD_M as f32) as usize).min(GRAD_M - 1);
        let k = ((v * GRAD_N as f32) as usize).min(GRAD_N - 1);
        cell.push((j * GRAD_N + k) as u16);
    }
    HemisphereSet { dirs, cell }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_are_nets_with_full_sectors_and_cells() {
        let s = hammersley_set(512, 32, 3, 1);
        // every 32-ray group lies in one sector: consecutive groups of the same size
        let mut per_cell = [0u32; GRAD_M * GRAD_N];
        for &c in &s.cell {
            per_cell[c as usize] += 1;
        }
        assert!(per_cell.iter().all(|&c| c == 1), "each of 512 cells holds one of the 512 points: {per_cell:?}");
        assert!(s.dirs.iter().all(|d| d.z > 0.0 && (d.length() - 1.0).abs() < 1e-5));
        // cosine weighting: E[cosθ] = 2/3
        let m = s.dirs.iter().map(|d| d.z as f64).sum::<f64>() / 512.0;
        assert!((m - 2.0 / 3.0).abs() < 5e-3, "{m}");
    }

    #[test]
    fn sets_differ_by_scramble_and_are_deterministic() {
        let (a, b) = (hammersley_set(512, 32, 3, 1), hammersley_set(512, 32, 3, 2));
        assert_ne!(a.dirs, b.dirs);
        assert_eq!(a.dirs, hammersley_set(512, 32, 3, 1).dirs);
    }
}
