//! The cache record and the IC parameters.
use glam::Vec3;

/// One irradiance record. 160 bytes, vec3 + scalar pairs so the WGSL twin has the same layout.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IcRecord {
    pub pos: [f32; 3],
    /// validity radius used by the weights (after all clamping)
    pub radius: f32,
    pub normal: [f32; 3],
    /// radius before the [r_min, r_max] clamp (and before validity clamping): what neighbour clamping works on
    pub r_unclamped: f32,
    /// indirect irradiance, RGB [W/m²]
    pub e: [f32; 3],
    /// pixel-footprint bounds of the radius
    pub r_min: f32,
    /// translational gradient ∂E/∂x of the R, G, B channels (world space)
    pub grad_t: [[f32; 4]; 3],
    /// rotational gradient of the R, G, B channels (world space), E'(n) ≈ E + (n_i × n)·∇_r E
    pub grad_r: [[f32; 4]; 3],
    pub r_max: f32,
    /// hemisphere rays used
    pub samples: u32,
    /// harmonic mean hit distance (robust; see `evaluate`)
    pub hmd: f32,
    /// final odd/even relative error estimate
    pub error: f32,
}
const _: () = assert!(std::mem::size_of::<IcRecord>() == 160);

impl IcRecord {
    pub fn new(pos: Vec3, normal: Vec3, r_min: f32, r_max: f32) -> IcRecord {
        IcRecord { pos: pos.to_array(), normal: normal.to_array(), r_min, r_max, ..Default::default() }
    }
    #[inline]
    pub fn p(&self) -> Vec3 {
        Vec3::from(self.pos)
    }
    #[inline]
    pub fn n(&self) -> Vec3 {
        Vec3::from(self.normal)
    }
    #[inline]
    pub fn irradiance(&self) -> Vec3 {
        Vec3::from(self.e)
    }
    /// radius of the region where the T&L weight is positive: R/κ
    #[inline]
    pub fn support(&self, kappa: f32) -> f32 {
        self.radius / kappa
    }
}

fn default_round_growth() -> u32 {
    2
}
fn default_error_floor() -> f32 {
    1.0
}
fn default_translational_scale() -> f32 {
    1.0
}
/// `ic.reuse_group`'s default, on both backends (`IcParams::reuse_group`; the library's default stays 0, the paper's
/// plain evaluation, which the closed-form and stage tests are written for)
pub const REUSE_GROUP: u32 = 16;
/// `IcParams::reuse_min_error` of a new build
pub const REUSE_MIN_ERROR: f32 = 0.1;
/// `IcParams::translational_scale` of a new build
pub const TRANSLATIONAL_SCALE: f32 = 0.7;
/// the most diffuse bounces a final gather may path trace before it reads the cache (`IcParams::gather`)
pub const MAX_GATHER: u32 = 8;
/// `IcParams::brightness` of the CLI (`ic.brightness`)
pub const BRIGHTNESS: f32 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IcParams {
    /// record evaluation stops when the odd/even relative error estimate is below this (paper: 10 %; here 20 %:
    /// a lookup averages ~10 records, and on Sibenik 10 % cost 3× the build for +0.5 dB at equal spp, on the
    /// Cornell box 0.2 dB)
    pub accuracy: f32,
    /// rays of the first round (paper: 1024; here 512). Once the cache held the sky and glossy mixtures, record
    /// noise became Sibenik's largest error. At 512 px and equal time, 256 → 512 rays moved the three scenes
    /// differently (BENCHMARKS.md, "Ablation"):
    /// - Sibenik: 5.5 → 6.2× sooner than PT.
    /// - Sponza: 9.1 → 9.6×.
    /// - the Cornell box (256²): 4.3 → 3.7×; 1024 rays would take it to 2.7×.
    ///
    /// Records that need more still get them from the later rounds (`round_growth`).
    pub initial_rays: u32,
    /// the largest round (paper's sequence 1024, 4096, 16384, 65536)
    pub max_round_rays: u32,
    /// each round traces this many times the rays of the one before (the paper: 4; here 2, so a record stops
    /// nearer the samples it needs: on Sibenik and Sponza at 256 px, 2 took 31 % fewer samples per record at +0.2 dB)
    #[serde(default = "default_round_growth")]
    pub round_growth: u32,
    /// absolute error floor, as a fraction of the first batch's mean indirect irradiance (0: the paper's purely
    /// relative test): a record stops when |S_A − S_B| < accuracy · max(S_A + S_B, floor · n), so dim records, whose
    /// relative error is costly and whose absolute error is small, stop sooner. 1.0 took Sibenik and Sponza at 256 px
    /// from ~1,000 to ~400 samples per record for −0.1 dB at 64 spp (BENCHMARKS.md, "Ablation")
    #[serde(default = "default_error_floor")]
    pub error_floor: f32,
    /// the records hold the environment's light too (hemisphere rays that miss count the environment), and the
    /// final render's NEE at a cached vertex leaves the environment out (Radiance's way with glow sources; off with
    /// `ic.cache_environment=false`). On by default: once Sponza's vault was cached it took Sponza 512 px from 40.05 to
    /// 42.26 dB at 64 spp, in less time, and Sibenik +0.25 dB. The cost: a sky seen through a roof opening (the
    /// skylight fixture with a sky) interpolates 3.4 % too bright at 64 px, against 0.7 % without. Caches written
    /// before this field hold indirect light only (serde default false)
    #[serde(default)]
    pub cache_environment: bool,
    /// final gather: the final render path traces this many diffuse bounces before it reads the cache (0: the
    /// paper's, the cache at the first diffuse vertex), and the records hold the light of the bounces left after
    /// that many (their hemisphere paths start `gather` bounces deeper), so that the image sums the same bounces as
    /// the path tracer. A gathered cache's error is averaged over a hemisphere before it reaches a pixel; what
    /// reaches it is the gather's noise, which a denoiser removes (`ic.gather`). Caches written before
    /// this field read 0
    #[serde(default)]
    pub gather: u32,
    /// rays per sector group: 32·k (coherent groups on the GPU)
    pub group_rays: u32,
    /// T&L quality κ: weight w = 1 − κ·max(d/R, angle term)
    pub kappa: f32,
    /// T&L radius = radius_scale × harmonic mean distance, before clamping
    pub radius_scale: f32,
    /// validity-radius clamping (the paper's heuristic)
    pub validity_clamping: bool,
    /// k of the directional nearest neighbours (paper: 4–7)
    pub clamp_k: u32,
    /// a neighbour is skipped when its direction is within this angle of one already taken [degrees]
    pub clamp_angle_deg: f32,
    /// Křivánek neighbour clamping (R_i ≤ R_j + d_ij). Off by default (`ic.neighbour_clamping` turns it on). Once
    /// the records were less noisy (512-ray first round), it only cut radii and let the world passes fill holes.
    /// At 512 px, interleaved, dropping it gave:
    /// - Sibenik: 17,232 → 15,150 records, 38.24 → 38.65 dB, total 19.6 → 15.4 s;
    /// - Sponza: 14,085 → 11,637 records, −0.38 dB in 22 % less time;
    /// - the Cornell box: −0.12 dB in 6 % less time.
    pub neighbour_clamping: bool,
    /// gradients in evaluation (the translational one also limits the radius, R ≤ E/|∇ₜE|) and the rotational
    /// one in interpolation
    pub gradients: bool,
    /// interpolation also extrapolates along the translational gradient, scaled: (p − pᵢ)·s·∇ₜEᵢ with
    /// s = `translational_scale` (Ward–Heckbert, with `gradients`). On by default: with the
    /// 512-ray first round and the gradient cap, s = 0.7 gained 1.6 dB on the Cornell box (256², 64 spp; FLIP
    /// 0.028 → 0.020) and 0.3–0.5 dB on Sponza and Sibenik at 512 px, −0.3 dB on Sibenik at 256 px (BENCHMARKS.md).
    /// Caches written before this field (when it was off by default) read false
    #[serde(default)]
    pub translational_extrapolation: bool,
    /// s above: the cell-boundary estimate on GRAD_M × GRAD_N cells overestimates in clutter (against
    /// common-random-number finite differences at 4,096 rays: regression slope 0.47, correlation 0.63 on Sibenik;
    /// slope 0.84, correlation 0.89 on the Cornell box), so the extrapolation shrinks it. Measured: s = 1 is best on
    /// the Cornell box, 0.5 on Sibenik and Sponza; a fixed 0.7 is within 0.15 dB of the best on all three at 512 px.
    /// With `translational_fit` the end of the build (`IrradianceCache::apply_gradient_fit`) sets it from the records
    /// themselves. Caches written before this field
    /// extrapolated with s = 1
    #[serde(default = "default_translational_scale")]
    pub translational_scale: f32,
    /// fit `translational_scale` to the cache (`ic::cache::GradientFit`): the least-squares slope of the records'
    /// differences E_j − E_i' against their predictions (p_j − p_i)·∇ₜE_i, over the pairs where j lies in i's
    /// support, clamped to [0, 1], set at the end of the build (`IrradianceCache::apply_gradient_fit`; the build's
    /// own passes interpolate with `TRANSLATIONAL_SCALE`). On by default; a fixed
    /// `ic.translational_scale` turns it off. Caches written before this field read false
    #[serde(default)]
    pub translational_fit: bool,
    /// `ic/reuse`: the records of a batch share their hemisphere paths in groups of this many along the Z-curve
    /// (path reuse, balance heuristic; 0 or 1: off), on the CPU and the GPU; `REUSE_GROUP` is the CLI's default.
    /// At 256 px, 64 spp, 16 took Sponza's FLIP from 0.0533 to 0.0471 and Sibenik's from 0.0642 to 0.0523, +0.5 and
    /// +0.9 dB, for 15–25 % more build time (BENCHMARKS.md, "Ablation"). Caches written before this field read 0
    #[serde(default)]
    pub reuse_group: u32,
    /// `ic/reuse` runs on a batch only where its records are noisier than this: the batch's mean relative standard
    /// error of E (`evaluate::mean_rel_error`). One figure per batch, not per group: a per-group choice would
    /// depend on the very samples it keeps (a group that missed a rare bright path looks quiet and keeps its
    /// underestimate: Sibenik lost 0.7 dB that way). Measured at 256 px, 512 rays: Cornell box 0.078 (reuse there
    /// cost more than it gave), Sponza 0.20, Sibenik 0.17 (BENCHMARKS.md, "Ablation"). Caches written before this
    /// field read 0 (reuse wherever `reuse_group` asks)
    #[serde(default)]
    pub reuse_min_error: f32,
    /// weight the density of records by brightness, for an absolute error (the one PSNR measures): a new record
    /// brighter than Ē has its radius × (lum E / Ē)^−b (at least 1/4; darker ones keep theirs:
    /// `cache::brightness_radius_factor`), and the passes' irradiance discontinuity is × ((E + E′) / 2Ē)^b; Ē is
    /// the mean luminance of E over the build's first batch (`IrradianceCache::brightness_ref`). The paper's
    /// criteria are relative, yet a record's interpolation error grows with its E: on Sibenik at 512 px 1 % of the
    /// pixels, all in the lit apse, held 53 % of the squared error. If that error goes as E·R, b = 1/2 minimises
    /// Σ (E·R)² for a given record count (∝ Σ 1/R²). 0: the paper's criteria; the CLI's default is `BRIGHTNESS`
    /// (BENCHMARKS.md, "Ablation"). Caches written before this field read 0
    #[serde(default)]
    pub brightness: f32,
    /// Σw below this is a lookup miss
    pub min_weight: f32,
    pub seed: u32,
}

/// A first-round ray count as the evaluation takes it: rounded up to a power of two, at least 64 (`ic.initial_rays`, the
/// audit's rung RAYS, `bench lookups --rays`).
pub fn first_round_rays(n: u32) -> u32 {
    n.max(64).next_power_of_two()
}

/// A final gather's first-round rays: its records' noise is averaged over a hemisphere, and cheaper records let
/// the build's world passes reach the surfaces the gather rays see before its deadline (256 px, --time 8, gather 1:
/// 512 → 128 rays took Sibenik's misses at the gathered vertices from 35 % to 9 % and FLIP 0.0591 → 0.0564;
/// Sponza's FLIP 0.0418 at 256 rays, 0.0405 at 128, 0.0423 at 64)
pub const GATHER_FIRST_ROUND_RAYS: u32 = 128;

/// The first round's default rays for a cache read after `gather` bounces.
pub fn default_first_round_rays(gather: u32) -> u32 {
    if gather > 0 {
        GATHER_FIRST_ROUND_RAYS
    } else {
        IcParams::default().initial_rays
    }
}

impl IcParams {
    /// Lookups extrapolate along the translational gradient (both flags: `gradients` and
    /// `translational_extrapolation`).
    #[inline]
    pub fn extrapolates_translation(&self) -> bool {
        self.gradients && self.translational_extrapolation
    }

    /// The build fits `translational_scale` to the records (`translational_fit`, and an extrapolation to scale).
    #[inline]
    pub fn fits_translation(&self) -> bool {
        self.translational_fit && self.extrapolates_translation()
    }
}

impl Default for IcParams {
    fn default() -> Self {
        IcParams {
            accuracy: 0.2,
            initial_rays: 512,
            max_round_rays: 65536,
            round_growth: default_round_growth(),
            error_floor: default_error_floor(),
            cache_environment: true,
            gather: 0,
            group_rays: 32,
            kappa: 1.0,
            radius_scale: 0.5,
            validity_clamping: true,
            clamp_k: 5,
            clamp_angle_deg: 30.0,
            neighbour_clamping: false,
            gradients: true,
            translational_extrapolation: true,
            translational_scale: TRANSLATIONAL_SCALE,
            translational_fit: true,
            reuse_group: 0,
            reuse_min_error: REUSE_MIN_ERROR,
            brightness: 0.0,
            min_weight: 0.1,
            seed: 0,
        }
    }
}
