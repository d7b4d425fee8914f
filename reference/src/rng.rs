//! The shared counter-based random stream. Every random number is a pure function of
//! (seed, pixel or record index, sample index, dimension), so the CPU oracle and the GPU compute the same
//! samples no matter how work is scheduled. The mixer is PCG4D (Jarzynski & Olano, "Hash Functions for GPU
//! Rendering", JCGT 2020): u32 multiply/add/xor/shift only, so `shaders/lib/rng.wgsl` is a line-by-line twin.
//! Floats are `(h >> 8) * 2^-24`, exact in f32 on both sides and strictly below 1.

/// One round of PCG4D on a 4-vector of u32 (wrapping arithmetic, as in WGSL).
#[inline(always)]
pub fn pcg4d(mut v: [u32; 4]) -> [u32; 4] {
    for x in v.iter_mut() {
        *x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
    }
    v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
    v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
    v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
    v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    for x in v.iter_mut() {
        *x ^= *x >> 16;
    }
    v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
    v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
    v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
    v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    v
}

/// The random u32 for key (seed, index, sample, dim).
#[inline(always)]
pub fn hash_u32(seed: u32, index: u32, sample: u32, dim: u32) -> u32 {
    pcg4d([seed, index, sample, dim])[0]
}

/// u32 -> [0, 1) with 24 bits, exact in f32.
#[inline(always)]
pub fn to_unit_f32(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// A cursor over the dimensions of one sample: (seed, index, sample) fixed, `dim` advancing.
/// Stages reserve fixed dimension ranges (see `dims`) so a stage's k-th number never depends on branches taken.
#[derive(Clone, Copy, Debug)]
pub struct Rng {
    pub seed: u32,
    pub index: u32,
    pub sample: u32,
    pub dim: u32,
}

impl Rng {
    #[inline(always)]
    pub fn new(seed: u32, index: u32, sample: u32) -> Self {
        Rng { seed, index, sample, dim: 0 }
    }
    /// Jump to an absolute dimension.
    #[inline(always)]
    pub fn at(mut self, dim: u32) -> Self {
        self.dim = dim;
        self
    }
    #[inline(always)]
    pub fn next_u32(&mut self) -> u32 {
        let h = hash_u32(self.seed, self.index, self.sample, self.dim);
        self.dim = self.dim.wrapping_add(1);
        h
    }
    #[inline(always)]
    pub fn next_f32(&mut self) -> f32 {
        to_unit_f32(self.next_u32())
    }
    #[inline(always)]
    pub fn next_2d(&mut self) -> [f32; 2] {
        let a = self.next_f32();
        [a, self.next_f32()]
    }
}

/// Dimension layout of a path-tracing sample. Each path vertex owns `PER_BOUNCE` dimensions, so the
/// numbers used at bounce k are the same whichever lobes or lights earlier bounces picked.
pub mod dims {
    pub const PIXEL_JITTER: u32 = 0; // 2 dims
    pub const FIRST_BOUNCE: u32 = 2;
    pub const PER_BOUNCE: u32 = 8;
    // offsets within a bounce
    pub const LIGHT_SELECT: u32 = 0;
    pub const LIGHT_POINT: u32 = 1; // 2 dims
    pub const BSDF_LOBE: u32 = 3;
    pub const BSDF_DIR: u32 = 4; // 2 dims
    pub const ROULETTE: u32 = 6;
    #[inline(always)]
    pub const fn bounce(k: u32) -> u32 {
        FIRST_BOUNCE + k * PER_BOUNCE
    }
    /// Light samples 1.. of a vertex that takes several (the IC final render's cached vertex; sample 0 uses the
    /// bounce's own LIGHT_SELECT/LIGHT_POINT): 3 dims each, far above any bounce's range.
    pub const EXTRA_LIGHT: u32 = 1 << 20;
    #[inline(always)]
    pub const fn extra_light(k: u32) -> u32 {
        EXTRA_LIGHT + 3 * (k - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden vectors, computed by an independent Python transcription of PCG4D. The GPU twin
    /// (shaders/lib/rng.wgsl) must reproduce exactly these.
    pub const GOLDEN: [(u32, u32, u32, u32, u32); 8] = [
        (0, 0, 0, 0, 0x0f02f829),
        (1, 0, 0, 0, 0x0b3cefc3),
        (0, 1, 0, 0, 0x2a9d71a8),
        (0, 0, 1, 0, 0x2eda6c9d),
        (0, 0, 0, 1, 0x8d9effe2),
        (12345, 678, 9, 10, 0x74b74e04),
        (4294967295, 4294967295, 4294967295, 4294967295, 0x974ed892),
        (7, 16777215, 65535, 37, 0x091d9a6e),
    ];

    #[test]
    fn golden_vectors() {
        for &(s, i, n, d, want) in GOLDEN.iter() {
            assert_eq!(hash_u32(s, i, n, d), want, "pcg4d({s}, {i}, {n}, {d})");
        }
    }

    #[test]
    fn unit_floats_are_in_range_and_uniform() {
        // 64 bins over 2^16 draws: a chi-square far beyond its 99.9% point (~100 for 63 dof) fails.
        let n = 1 << 16;
        let mut bins = [0u32; 64];
        for i in 0..n {
            let x = Rng::new(3, i, 0).next_f32();
            assert!((0.0..1.0).contains(&x));
            bins[(x * 64.0) as usize] += 1;
        }
        let e = n as f64 / 64.0;
        let chi2: f64 = bins.iter().map(|&b| (b as f64 - e).powi(2) / e).sum();
        assert!(chi2 < 110.0, "chi2 = {chi2}");
        assert_eq!(to_unit_f32(u32::MAX), 16_777_215.0 / 16_777_216.0);
    }

    #[test]
    fn dimensions_are_decorrelated() {
        // Pearson correlation between consecutive dimensions of the same key must be ~0.
        let n = 20000;
        let (mut sx, mut sy, mut sxy, mut sxx, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let mut r = Rng::new(1, i, 5);
            let (x, y) = (r.next_f32() as f64, r.next_f32() as f64);
            sx += x; sy += y; sxy += x * y; sxx += x * x; syy += y * y;
        }
        let nf = n as f64;
        let cov = sxy / nf - sx * sy / nf / nf;
        let corr = cov / ((sxx / nf - (sx / nf).powi(2)) * (syy / nf - (sy / nf).powi(2))).sqrt();
        assert!(corr.abs() < 0.03, "corr = {corr}");
    }
}
