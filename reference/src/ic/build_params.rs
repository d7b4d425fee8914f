//! What a build is asked for ([`BuildParams`], the pass rule, the build's share of a time budget) and what it
//! reports ([`BuildStats`], one [`PassStats`] a pass).
use super::cache::InsertStats;
use super::discontinuity::DiscParams;
use super::dither::DitherParams;
use super::record::IcParams;
use super::world::WorldParams;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuildParams {
    pub ic: IcParams,
    pub disc: DiscParams,
    pub geometry_dither: DitherParams,
    pub irradiance_dither: DitherParams,
    pub world: WorldParams,
    /// the most passes after the first, and the fewest new records a pass must add for the next to run; both for a
    /// build at the image's full size (`pass_rule` scales them)
    pub max_passes: u32,
    pub min_candidates: u32,
    /// radius bounds in pixel footprints
    pub r_min_px: f32,
    pub r_max_px: f32,
    /// the build runs at this fraction of the image's width and height (G-buffer, discontinuities, dithering,
    /// interpolation and world-space stage, and the pixel footprints of the radius bounds); the final render stays
    /// at full size. Records come from world positions, so any view of the scene can use them. At 0.5 a 512-px
    /// Sponza gets ~4,100 records instead of ~11,600, for a lower PSNR sooner (BENCHMARKS.md, "Ablation").
    /// Default 1, as in the paper
    #[serde(default = "default_resolution_scale")]
    pub resolution_scale: f32,
    /// stop the passes (never the first, geometric one) where the next would end more than this many seconds after
    /// the build (or densification) began, judged by the pass before: `render --time T` gives the build half of T,
    /// so that a short budget still leaves time for the final render (Sibenik at 256 px, --time 4: the full build
    /// took 3.9 s and left the final render nothing). None: no deadline, as in the paper
    #[serde(default)]
    pub max_seconds: Option<f64>,
}

/// Under a time budget T the build's passes stop by `TIME_BUILD_SHARE` × T (`BuildParams::max_seconds`).
pub const TIME_BUILD_SHARE: f64 = 0.5;

/// ... and by `GATHER_BUILD_SHARE` × T for a final gather, whose image gains from every final-render sample and
/// whose records' errors are averaged over a hemisphere. Sponza 256 px, gather 1 + OIDN, at --time 4: 0.5 gave
/// 39.5 dB, FLIP 0.0474; 0.25 gave 40.7 dB, 0.0431; 0.12 gave 40.3 dB, 0.0448 (at --time 16 the build ends first)
pub const GATHER_BUILD_SHARE: f64 = 0.25;

/// The build's share of a time budget for a cache read after `gather` path-traced bounces.
pub fn time_build_share(gather: u32) -> f64 {
    if gather > 0 {
        GATHER_BUILD_SHARE
    } else {
        TIME_BUILD_SHARE
    }
}

fn default_resolution_scale() -> f32 {
    1.0
}

impl BuildParams {
    /// The build's image size for a `w` × `h` image (`resolution_scale`; at least 1 × 1).
    pub fn build_size(&self, w: u32, h: u32) -> (u32, u32) {
        let s = if self.resolution_scale.is_finite() && self.resolution_scale > 0.0 {
            self.resolution_scale.min(1.0)
        } else {
            1.0
        };
        (((w as f32 * s).round() as u32).max(1), ((h as f32 * s).round() as u32).max(1))
    }

    /// `(max_passes, min_candidates)` for a build of a `w` × `h` image at `build_size`: a build with a share a of
    /// the image's pixels finds about a as many candidates per pass (its paths and dithering are per build pixel),
    /// so it stops below a·`min_candidates` new records (at least 1, unless 0), after at most `max_passes`/a passes
    /// (at most 4 × `max_passes`). At full size the two are as given. Stopping by the full size's count instead
    /// cut a 0.55× Sibenik build at 512 px off after 11 passes with 155k of its 9.4M camera samples missing the
    /// cache, 1.3 dB below the 33 passes of this rule (BENCHMARKS.md, "Ablation").
    pub fn pass_rule(&self, w: u32, h: u32) -> (u32, u32) {
        let (bw, bh) = self.build_size(w, h);
        let a = ((bw as f64 * bh as f64) / (w.max(1) as f64 * h.max(1) as f64)).min(1.0);
        if a >= 1.0 {
            return (self.max_passes, self.min_candidates);
        }
        let passes = ((self.max_passes as f64 / a).round() as u32).min(self.max_passes.saturating_mul(4));
        let cands = if self.min_candidates == 0 { 0 } else { ((self.min_candidates as f64 * a).round() as u32).max(1) };
        (passes, cands)
    }
}

impl Default for BuildParams {
    fn default() -> Self {
        BuildParams {
            ic: IcParams::default(),
            disc: DiscParams::default(),
            // F1 never fires at levels 0–1 (> 1): one record per 4×4 block on strong edges, per 8×8 block on
            // moderate ones, and one in every 16×16 block; F2 adds single pixels along discontinuities
            geometry_dither: DitherParams { thresholds: vec![2.0, 2.0, 0.75, 0.5, 0.0], density: 0.05 },
            irradiance_dither: DitherParams { thresholds: vec![2.0, 2.0, 0.6, 0.4, 0.3], density: 0.05 },
            world: WorldParams::default(),
            max_passes: 20,
            min_candidates: 100,
            r_min_px: 1.5,
            r_max_px: 20.0,
            resolution_scale: default_resolution_scale(),
            max_seconds: None,
        }
    }
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PassStats {
    pub pass: u32,
    pub screen_selected: usize,
    pub screen_records: usize,
    pub world_candidates: usize,
    pub world_clusters: usize,
    pub world_records: usize,
    pub candidates: usize,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct BuildStats {
    /// the passes stopped at `BuildParams::max_seconds`
    pub stopped_by_deadline: bool,
    pub records: usize,
    /// the record pairs of the translational scale's fit (the scale itself: the cache's `IcParams`)
    pub gradient_fit_pairs: u64,
    pub first_pass_records: usize,
    /// the pass rule this build ran under (`BuildParams::pass_rule`): at most this many passes, each to add at least
    /// this many records for the next to run
    pub max_passes: u32,
    pub min_candidates: u32,
    pub passes: Vec<PassStats>,
    pub seconds_total: f64,
    pub seconds_evaluate: f64,
    /// the part of `seconds_evaluate` spent in `ic/reuse`, and its shadow rays (0 without path reuse)
    pub seconds_reuse: f64,
    pub reuse_rays: u64,
    /// batches that reused their paths, and those skipped as quieter than `IcParams::reuse_min_error`
    pub reuse_batches: usize,
    pub reuse_batches_skipped: usize,
    pub seconds_insert: f64,
    pub seconds_other: f64,
    /// parts of `seconds_other`: the G-buffer, the discontinuity pyramids + dithering, the screen-space
    /// interpolation of every pass, the world-space stage
    pub seconds_gbuffer: f64,
    pub seconds_dither: f64,
    pub seconds_interpolate: f64,
    pub seconds_world: f64,
    /// pixels looked up again by the screen-space passes after the first (a full pass looks up `pixels_visible`)
    pub pixels_relooked: usize,
    pub pixels_visible: usize,
    pub mean_samples_per_record: f64,
    pub pixels: usize,
    pub inserts: Vec<InsertStats>,
    /// the GPU build: bytes written to the device's resident cache by each sync before a stage that reads it (the
    /// first is the whole upload), and what one whole upload of the finished cache writes; empty and 0 on the CPU
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub device_cache_bytes: Vec<u64>,
    #[serde(skip_serializing_if = "is_zero")]
    pub device_cache_full_bytes: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pass_rule_scales_with_the_build_size() {
        let bp = BuildParams::default();
        assert_eq!(bp.pass_rule(512, 288), (20, 100), "full size: as given");
        // 0.5 × 0.5: a quarter of the pixels
        let half = BuildParams { resolution_scale: 0.5, ..BuildParams::default() };
        assert_eq!(half.pass_rule(512, 288), (80, 25));
        // 0.55: 282 × 158 of 512 × 288, a = 0.3022
        let b55 = BuildParams { resolution_scale: 0.55, ..BuildParams::default() };
        assert_eq!(b55.build_size(512, 288), (282, 158));
        assert_eq!(b55.pass_rule(512, 288), (66, 30));
        // the pass cap at most 4 ×, a candidate count at least 1 unless 0
        let tiny = BuildParams { resolution_scale: 0.1, min_candidates: 3, ..BuildParams::default() };
        assert_eq!(tiny.pass_rule(512, 288), (80, 1));
        assert_eq!(BuildParams { min_candidates: 0, ..tiny }.pass_rule(512, 288).1, 0);
    }
}
