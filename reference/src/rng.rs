//! The shared counter-based random stream. Every random number is a pure function of
//! (seed, pixel or record index, sample index, dimension), so the CPU oracle and the GPU compute the same
//! samples no matter how work is scheduled. The mixer is PCG4D (Jarzynski & Olano, "Hash Functions for GPU
//! Rendering", JCGT 2020): u32 multiply/add/xor/shift only, so `shaders/lib/rng.wgsl` is a line-by-line twin.
//! Floats are `(h >> 8) * 2^-24`, exact in f32 on both sides and strictly below 1.
//! One PCG4D call yields four u32: dimensions 4k..4k+3 of a key are the four lanes of PCG4D(seed, index, sample,
//! 4k), so the path tracer draws a vertex's 8 numbers with two calls (`Rng::unit4`) instead of eight — the RNG was
//! ~16 % of the CPU path tracer's instructions (BENCHMARKS.md).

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

/// The random u32 for key (seed, index, sample, dim): lane dim mod 4 of PCG4D(seed, index, sample, dim − dim mod 4).
#[inline(always)]
pub fn hash_u32(seed: u32, index: u32, sample: u32, dim: u32) -> u32 {
    pcg4d([seed, index, sample, dim & !3])[(dim & 3) as usize]
}

/// Dimensions dim..dim+3 of a key at once (dim a multiple of 4): one PCG4D call.
#[inline(always)]
pub fn hash4(seed: u32, index: u32, sample: u32, dim: u32) -> [u32; 4] {
    debug_assert_eq!(dim & 3, 0, "hash4 takes a 4-aligned dimension");
    pcg4d([seed, index, sample, dim])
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
    /// Dimensions dim..dim+3 (dim a multiple of 4) as floats in [0, 1): one PCG4D call, the same numbers as
    /// `at(dim)` and four `next_f32`.
    #[inline(always)]
    pub fn unit4(&self, dim: u32) -> [f32; 4] {
        hash4(self.seed, self.index, self.sample, dim).map(to_unit_f32)
    }
}

/// Dimension layout of a path-tracing sample. Each path vertex owns `PER_BOUNCE` dimensions, so the
/// numbers used at bounce k are the same whichever lobes or lights earlier bounces picked.
pub mod dims {
    pub const PIXEL_JITTER: u32 = 0; // 2 dims
    /// 4-aligned, as is every bounce: a vertex's numbers are the lanes of two PCG4D calls (`Rng::unit4`)
    pub const FIRST_BOUNCE: u32 = 4;
    pub const PER_BOUNCE: u32 = 8;
    // offsets within a bounce: the first call's lanes are light select, light point (2), BSDF lobe; the second's
    // BSDF direction (2), roulette
    pub const LIGHT_SELECT: u32 = 0;
    pub const LIGHT_POINT: u32 = 1; // 2 dims
    pub const BSDF_LOBE: u32 = 3;
    pub const BSDF_DIR: u32 = 4; // 2 dims
    pub const ROULETTE: u32 = 6;
    // the layout the two calls per vertex rely on (pt.rs, lib/pt.wgsl)
    const _: () = assert!(
        FIRST_BOUNCE % 4 == 0
            && PER_BOUNCE == 8
            && LIGHT_POINT + 1 < 4
            && BSDF_LOBE < 4
            && BSDF_DIR == 4
            && ROULETTE < 8
            && EXTRA_LIGHT % 4 == 0
    );
    #[inline(always)]
    pub const fn bounce(k: u32) -> u32 {
        FIRST_BOUNCE + k * PER_BOUNCE
    }
    /// Light samples 1.. of a vertex that takes several (the IC final render's cached vertex; sample 0 uses the
    /// bounce's own LIGHT_SELECT/LIGHT_POINT): one 4-aligned block each (select, point), far above any bounce's range.
    pub const EXTRA_LIGHT: u32 = 1 << 20;
    #[inline(always)]
    pub const fn extra_light(k: u32) -> u32 {
        EXTRA_LIGHT + 4 * (k - 1)
    }
}

/// Stratified samples for a camera path's vertices (pixel jitter, the light samples and the BSDF direction at each
/// vertex; a record's hemisphere path: its first vertex): a Sobol (0,2)-sequence over a pixel's sample index, one
/// independent stream per use and vertex, each with its index shuffled and its points Owen-scrambled by hashes of
/// (seed, pixel, stream) (Burley, "Practical Hash-based Owen Scrambling", JCGT 2020). Every power-of-two prefix of
/// a pixel's samples is stratified in each 2D stream; the streams are decorrelated from each other (padding).
/// Russian roulette keeps the PCG4D stream. Same u32 operations as `shaders/lib/rng.wgsl`.
pub mod qmc {
    use super::hash4;

    /// streams of a camera sample's first vertex
    pub const JITTER: u32 = 0;
    pub const BSDF_LOBE: u32 = 1;
    pub const BSDF_DIR: u32 = 2;
    /// light sample k: select (1D) at `light_select(k)`, point (2D) at `light_point(k)`
    #[inline(always)]
    pub const fn light_select(k: u32) -> u32 {
        3 + 2 * k
    }
    #[inline(always)]
    pub const fn light_point(k: u32) -> u32 {
        4 + 2 * k
    }
    /// the hash's dimension slot for QMC seeds, far from the path dimensions
    pub const SEED_DIM: u32 = 0x5142_0000;
    /// vertex d's streams are `vertex(d) + s` (the streams above, padded per vertex: each vertex's 2D points are
    /// stratified over a pixel's samples and decorrelated from the other vertices'); the stride holds the light
    /// streams of the most light samples a vertex takes (`final_render.light_samples` ≤ 1024)
    pub const VERTEX_STRIDE: u32 = 4096;
    const _: () = assert!(light_point(1023) + 1 < VERTEX_STRIDE);
    #[inline(always)]
    pub const fn vertex(depth: u32) -> u32 {
        depth * VERTEX_STRIDE
    }

    #[inline(always)]
    pub fn laine_karras(mut x: u32, seed: u32) -> u32 {
        x = x.wrapping_add(seed);
        x ^= x.wrapping_mul(0x6c50_b47c);
        x ^= x.wrapping_mul(0xb82f_1e52);
        x ^= x.wrapping_mul(0xc7af_e638);
        x ^= x.wrapping_mul(0x8d22_f6e6);
        x
    }

    /// Owen scrambling of a base-2 fraction (bit 31 first)
    #[inline(always)]
    pub fn owen(x: u32, seed: u32) -> u32 {
        laine_karras(x.reverse_bits(), seed).reverse_bits()
    }

    /// Sobol dimensions 0 and 1 of index i, as 32-bit fractions
    #[inline(always)]
    pub fn sobol2(i: u32) -> (u32, u32) {
        // dimension 1 is linear over GF(2) in the bits of i: XOR of four byte tables. The index is a scrambled
        // full-width u32, so the bit loop (`sobol2_loop`, as lib/rng.wgsl computes it) ran 32 rounds per point: ~6 %
        // of the CPU path tracer's instructions
        let y = SOBOL1_BYTES[0][(i & 0xff) as usize]
            ^ SOBOL1_BYTES[1][((i >> 8) & 0xff) as usize]
            ^ SOBOL1_BYTES[2][((i >> 16) & 0xff) as usize]
            ^ SOBOL1_BYTES[3][(i >> 24) as usize];
        (i.reverse_bits(), y)
    }

    /// Sobol dimensions 0 and 1 by the direction-number loop (the WGSL twin's form; `sobol2` must equal it)
    pub fn sobol2_loop(i: u32) -> (u32, u32) {
        let x = i.reverse_bits();
        let (mut y, mut v, mut i) = (0u32, 1u32 << 31, i);
        while i != 0 {
            if i & 1 != 0 {
                y ^= v;
            }
            i >>= 1;
            v ^= v >> 1;
        }
        (x, y)
    }

    /// SOBOL1_BYTES[k][b]: Sobol dimension 1 of the index b << 8k
    const SOBOL1_BYTES: [[u32; 256]; 4] = {
        let mut dir = [0u32; 32];
        let mut v = 1u32 << 31;
        let mut k = 0;
        while k < 32 {
            dir[k] = v;
            v ^= v >> 1;
            k += 1;
        }
        let mut t = [[0u32; 256]; 4];
        let mut byte = 0;
        while byte < 4 {
            let mut b = 0;
            while b < 256 {
                let mut y = 0u32;
                let mut bit = 0;
                while bit < 8 {
                    if b & (1 << bit) != 0 {
                        y ^= dir[8 * byte + bit];
                    }
                    bit += 1;
                }
                t[byte][b] = y;
                b += 1;
            }
            byte += 1;
        }
        t
    };

    #[inline(always)]
    fn unit(x: u32) -> f32 {
        super::to_unit_f32(x)
    }

    /// 2D point `sample` of `stream` for `pixel`.
    #[inline(always)]
    pub fn sample_2d(seed: u32, pixel: u32, sample: u32, stream: u32) -> [f32; 2] {
        // the three scrambling seeds: lanes of one PCG4D call (SEED_DIM is 4-aligned)
        let h = hash4(seed, pixel, stream, SEED_DIM);
        // = [unit(owen(x, h1)), unit(owen(y, h2))] with (x, y) = sobol2(owen(sample, h0)) (`sample_2d_literal`),
        // with the bit reversals that cancel left out: 4 instead of 7, each a dozen instructions on x86 (a
        // camera path's first vertex draws 5 such points; with sample_1d's, −1.1 % of the PT's instructions on the
        // Cornell box)
        let t = laine_karras(sample.reverse_bits(), h[0]); // owen(sample, h0) = rev(t), and Sobol dimension 0 of it is t
        let i = t.reverse_bits();
        [unit(laine_karras(i, h[1]).reverse_bits()), unit(laine_karras(sobol1_reversed(i), h[2]).reverse_bits())]
    }

    /// Sobol dimension 1 of index i, bit-reversed (XOR of the byte tables' reversed entries)
    #[inline(always)]
    fn sobol1_reversed(i: u32) -> u32 {
        SOBOL1_BYTES_REV[0][(i & 0xff) as usize]
            ^ SOBOL1_BYTES_REV[1][((i >> 8) & 0xff) as usize]
            ^ SOBOL1_BYTES_REV[2][((i >> 16) & 0xff) as usize]
            ^ SOBOL1_BYTES_REV[3][(i >> 24) as usize]
    }

    const SOBOL1_BYTES_REV: [[u32; 256]; 4] = {
        let mut t = SOBOL1_BYTES;
        let mut k = 0;
        while k < 4 {
            let mut b = 0;
            while b < 256 {
                t[k][b] = t[k][b].reverse_bits();
                b += 1;
            }
            k += 1;
        }
        t
    };

    /// `sample_2d` as the plain composition of its steps (the WGSL twin's form; `sample_2d` must equal it)
    pub fn sample_2d_literal(seed: u32, pixel: u32, sample: u32, stream: u32) -> [f32; 2] {
        let h = hash4(seed, pixel, stream, SEED_DIM);
        let (x, y) = sobol2(owen(sample, h[0]));
        [unit(owen(x, h[1])), unit(owen(y, h[2]))]
    }

    /// 1D point `sample` of `stream` for `pixel` (the first coordinate of the 2D stream).
    #[inline(always)]
    pub fn sample_1d(seed: u32, pixel: u32, sample: u32, stream: u32) -> f32 {
        let h = hash4(seed, pixel, stream, SEED_DIM);
        // = unit(owen(owen(sample, h0).reverse_bits(), h1)) (`sample_1d_literal`), 3 bit reversals instead of 5
        let i = laine_karras(sample.reverse_bits(), h[0]).reverse_bits();
        unit(laine_karras(i, h[1]).reverse_bits())
    }

    /// `sample_1d` as the plain composition (`sample_1d` must equal it)
    pub fn sample_1d_literal(seed: u32, pixel: u32, sample: u32, stream: u32) -> f32 {
        let h = hash4(seed, pixel, stream, SEED_DIM);
        unit(owen(owen(sample, h[0]).reverse_bits(), h[1]))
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
            assert_eq!(pcg4d([s, i, n, d])[0], want, "pcg4d({s}, {i}, {n}, {d})");
        }
        // dimension d is lane d mod 4 of the call at d − d mod 4; hash4 and unit4 are the same numbers
        for &(s, i, n, d, want) in GOLDEN.iter().filter(|g| g.3 % 4 == 0) {
            assert_eq!(hash_u32(s, i, n, d), want);
        }
        for d in 0..64u32 {
            let (b, l) = (d & !3, (d & 3) as usize);
            assert_eq!(hash_u32(12345, 678, 9, d), pcg4d([12345, 678, 9, b])[l]);
            assert_eq!(hash4(12345, 678, 9, b)[l], hash_u32(12345, 678, 9, d));
            assert_eq!(Rng::new(12345, 678, 9).unit4(b)[l], Rng::new(12345, 678, 9).at(d).next_f32());
        }
    }

    #[test]
    fn sobol_tables_equal_the_direction_number_loop() {
        for i in (0..1u32 << 16).chain((0..100_000u32).map(|k| hash_u32(5, k, 0, 0))).chain([u32::MAX, 1 << 31]) {
            assert_eq!(qmc::sobol2(i), qmc::sobol2_loop(i), "index {i:#x}");
        }
    }

    #[test]
    fn qmc_samples_equal_the_plain_composition_of_their_steps() {
        for k in 0..200_000u32 {
            let h = hash4(9, k, 3, 0);
            let (seed, pixel, sample, stream) = (h[0] & 0xff, h[1], if k < 70_000 { k } else { h[2] }, h[3] % 12);
            assert_eq!(
                qmc::sample_2d(seed, pixel, sample, stream).map(f32::to_bits),
                qmc::sample_2d_literal(seed, pixel, sample, stream).map(f32::to_bits),
                "2D ({seed}, {pixel}, {sample}, {stream})"
            );
            assert_eq!(
                qmc::sample_1d(seed, pixel, sample, stream).to_bits(),
                qmc::sample_1d_literal(seed, pixel, sample, stream).to_bits(),
                "1D ({seed}, {pixel}, {sample}, {stream})"
            );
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
    fn qmc_prefixes_are_stratified_and_streams_decorrelated() {
        // every power-of-two prefix of a 2D stream puts one point in each cell of a 2^a × 2^b grid, a + b = k
        for n_log in [2u32, 4, 6, 8] {
            let n = 1u32 << n_log;
            for a in 0..=n_log {
                let (gx, gy) = (1u32 << a, 1u32 << (n_log - a));
                let mut cells = vec![0u32; n as usize];
                for s in 0..n {
                    let [x, y] = qmc::sample_2d(7, 1234, s, qmc::light_point(0));
                    assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                    cells[((x * gx as f32) as u32 * gy + (y * gy as f32) as u32) as usize] += 1;
                }
                assert!(cells.iter().all(|&c| c == 1), "{n} points, {gx}x{gy} grid: {cells:?}");
            }
            let mut strata = vec![0u32; n as usize];
            for s in 0..n {
                strata[(qmc::sample_1d(7, 99, s, qmc::BSDF_LOBE) * n as f32) as usize] += 1;
            }
            assert!(strata.iter().all(|&c| c == 1), "1D prefix of {n}");
        }
        // two streams of one pixel: uncorrelated over 4096 samples
        let n = 4096;
        let (mut sx, mut sy, mut sxy, mut sxx, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for s in 0..n {
            let x = qmc::sample_2d(3, 5, s, qmc::JITTER)[0] as f64;
            let y = qmc::sample_2d(3, 5, s, qmc::light_point(0))[0] as f64;
            sx += x;
            sy += y;
            sxy += x * y;
            sxx += x * x;
            syy += y * y;
        }
        let nf = n as f64;
        let corr =
            (sxy / nf - sx * sy / nf / nf) / ((sxx / nf - (sx / nf).powi(2)) * (syy / nf - (sy / nf).powi(2))).sqrt();
        assert!(corr.abs() < 0.05, "corr = {corr}");
        // and two pixels get different points
        assert_ne!(qmc::sample_2d(3, 5, 0, qmc::JITTER), qmc::sample_2d(3, 6, 0, qmc::JITTER));
        // a later vertex's stream is stratified too, and is not the first vertex's (padding, not reuse)
        let n = 64u32;
        let mut cells = vec![0u32; n as usize];
        for s in 0..n {
            let [x, y] = qmc::sample_2d(7, 1234, s, qmc::vertex(2) + qmc::BSDF_DIR);
            cells[((x * 8.0) as u32 * 8 + (y * 8.0) as u32) as usize] += 1;
            assert_ne!([x, y], qmc::sample_2d(7, 1234, s, qmc::BSDF_DIR));
        }
        assert!(cells.iter().all(|&c| c == 1), "vertex 2's BSDF directions, 8x8 grid: {cells:?}");
    }

    #[test]
    fn dimensions_are_decorrelated() {
        // Pearson correlation between consecutive dimensions of the same key must be ~0.
        let n = 20000;
        let (mut sx, mut sy, mut sxy, mut sxx, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let mut r = Rng::new(1, i, 5);
            let (x, y) = (r.next_f32() as f64, r.next_f32() as f64);
            sx += x;
            sy += y;
            sxy += x * y;
            sxx += x * x;
            syy += y * y;
        }
        let nf = n as f64;
        let cov = sxy / nf - sx * sy / nf / nf;
        let corr = cov / ((sxx / nf - (sx / nf).powi(2)) * (syy / nf - (sy / nf).powi(2))).sqrt();
        assert!(corr.abs() < 0.03, "corr = {corr}");
    }
}
