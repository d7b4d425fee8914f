//! The definition of every key: its meaning, unit and range ([`PARAMS`]), and how a value is checked against it.
use serde_json::Value;

/// A key's values.
#[derive(Clone, Copy, Debug)]
pub enum Range {
    /// an integer, lo ≤ x ≤ hi
    Int(i64, i64),
    /// one of these integers
    OneOf(&'static [i64]),
    /// a finite number, lo < x ≤ hi (`open`) or lo ≤ x ≤ hi
    Real {
        lo: f64,
        hi: f64,
        open: bool,
    },
    /// as `Real`, or the word "auto"
    RealOrAuto {
        lo: f64,
        hi: f64,
    },
    /// 1 to `max_len` finite numbers, each lo ≤ x ≤ hi
    RealList {
        lo: f64,
        hi: f64,
        max_len: usize,
    },
    Bool,
    /// one of these words
    Word(&'static [&'static str]),
}

/// One parameter's definition: the docs table, `--set` and `validate` read it.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    pub key: &'static str,
    pub range: Range,
    pub unit: &'static str,
    pub meaning: &'static str,
}

const fn def(key: &'static str, range: Range, unit: &'static str, meaning: &'static str) -> ParamDef {
    ParamDef { key, range, unit, meaning }
}

const fn real(lo: f64, hi: f64) -> Range {
    Range::Real { lo, hi, open: false }
}

/// lo < x ≤ hi
const fn above(lo: f64, hi: f64) -> Range {
    Range::Real { lo, hi, open: true }
}

/// The largest record ray count a key accepts (`ic.initial_rays`, `ic.max_round_rays`).
pub const MAX_RAYS: i64 = 1 << 20;

/// Every key of [`Config`], once. `tests::every_key_is_defined_once` holds the two together.
pub const PARAMS: &[ParamDef] = &[
    def(
        "pt.max_diffuse_bounces",
        Range::Int(0, 64),
        "bounces",
        "light reaches the camera after the primary hit plus this many diffuse bounces",
    ),
    def("pt.max_depth", Range::Int(1, 1024), "vertices", "total path vertices (bounds specular chains)"),
    def("pt.rr_start", Range::Int(0, 1024), "bounce", "the first bounce at which Russian roulette may end a path"),
    def(
        "pt.stratified",
        Range::Bool,
        "",
        "a camera path's vertices from Owen-scrambled Sobol streams (Burley 2020); false: the independent PCG4D stream",
    ),
    def(
        "pt.caster",
        Range::Word(&["auto", "embree", "obvhs", "brute"]),
        "",
        "CPU ray caster (auto: Embree where built, else obvhs)",
    ),
    def("budget.max_spp", Range::Int(1, 1 << 20), "spp", "the most samples per pixel of --time and --accuracy"),
    def("budget.min_spp", Range::Int(1, 1 << 20), "spp", "the fewest samples per pixel of --accuracy"),
    def(
        "ic.accuracy",
        above(0.0, 1.0),
        "",
        "a record's evaluation stops when its odd/even relative error is below this",
    ),
    def(
        "ic.initial_rays",
        Range::Int(1, MAX_RAYS),
        "rays",
        "hemisphere rays of a record's first evaluation round (rounded up to a power of two, at least 64)",
    ),
    def("ic.max_round_rays", Range::Int(1, MAX_RAYS), "rays", "hemisphere rays of the largest evaluation round"),
    def(
        "ic.round_growth",
        Range::OneOf(&[2, 4, 8]),
        "×",
        "each evaluation round traces this many times the one before",
    ),
    def(
        "ic.error_floor",
        real(0.0, 100.0),
        "× Ē",
        "absolute floor of the evaluation's error test, a fraction of the first batch's mean irradiance (0: relative)",
    ),
    def(
        "ic.cache_environment",
        Range::Bool,
        "",
        "the records hold the sky's light too, and NEE at a cached vertex leaves the sky out",
    ),
    def(
        "ic.gather",
        Range::Int(0, crate::ic::record::MAX_GATHER as i64),
        "bounces",
        "final gather: path trace this many diffuse bounces, then read the cache (below pt.max_diffuse_bounces)",
    ),
    def("ic.kappa", above(0.0, 100.0), "", "Tabellion–Lamorlette κ: larger values use a record nearer its centre"),
    def("ic.radius_scale", above(0.0, 1000.0), "", "a record's radius: this × its harmonic mean distance"),
    def("ic.validity_clamping", Range::Bool, "", "validity-radius clamping against directional neighbours (§3.6)"),
    def("ic.clamp_k", Range::Int(1, 64), "records", "validity-radius clamping: directional neighbours considered"),
    def(
        "ic.clamp_angle_deg",
        real(0.0, 180.0),
        "degrees",
        "validity-radius clamping: the least angle between two neighbours' directions",
    ),
    def("ic.neighbour_clamping", Range::Bool, "", "Křivánek neighbour clamping, R_i ≤ R_j + d_ij"),
    def(
        "ic.gradients",
        Range::Bool,
        "",
        "irradiance gradients: evaluated, used in lookups (rotational) and to bound radii (translational)",
    ),
    def(
        "ic.translational_extrapolation",
        Range::Bool,
        "",
        "lookups also extrapolate along the translational gradient, × ic.translational_scale",
    ),
    def(
        "ic.translational_scale",
        Range::RealOrAuto { lo: 0.0, hi: 1.0 },
        "",
        "the factor s of (p − pᵢ)·s·∇ₜEᵢ (auto: fitted to the records at the end of the build)",
    ),
    def(
        "ic.reuse_group",
        Range::Int(0, 64),
        "records",
        "path reuse: a batch's records share hemisphere paths in groups of this many along the Z-curve (0, 1: off)",
    ),
    def(
        "ic.reuse_min_error",
        real(0.0, 1.0),
        "",
        "path reuse runs on a batch only where its mean relative standard error of E is above this",
    ),
    def(
        "ic.brightness",
        real(0.0, 2.0),
        "",
        "record density by brightness: radii × (E/Ē)^−b for records brighter than Ē, discontinuity × (E/Ē)^b",
    ),
    def("ic.min_weight", above(0.0, 1000.0), "", "a lookup whose records' weights sum below this is a miss"),
    def("build.max_passes", Range::Int(1, 1000), "passes", "the most insertion passes after the first"),
    def(
        "build.min_candidates",
        Range::Int(0, 1 << 24),
        "records",
        "the build stops when a pass finds fewer new records than this",
    ),
    def("build.r_min_px", above(0.0, 16384.0), "pixels", "the smallest record radius, in pixel footprints"),
    def("build.r_max_px", above(0.0, 16384.0), "pixels", "the largest record radius, in pixel footprints"),
    def(
        "build.resolution_scale",
        above(0.0, 1.0),
        "",
        "the build runs at this fraction of the image's width and height (fewer, larger records)",
    ),
    def("build.disc.levels", Range::Int(1, 16), "levels", "mip levels of the discontinuity pyramids"),
    def("build.disc.k", real(0.0, 100.0), "", "weight of the normal term in the geometry discontinuity"),
    def("build.disc.irr_gain", real(0.0, 1000.0), "", "gain of the irradiance discontinuity (before its clamp to 1)"),
    def(
        "build.geometry_dither.thresholds",
        Range::RealList { lo: 0.0, hi: 1e6, max_len: 16 },
        "",
        "the first pass's per-level thresholds, finest first: a 2^l block's centre gets a record at this discontinuity",
    ),
    def(
        "build.geometry_dither.density",
        real(0.0, 1.0),
        "",
        "the first pass's dithering: a pixel gets a record with this × its geometry discontinuity",
    ),
    def(
        "build.irradiance_dither.thresholds",
        Range::RealList { lo: 0.0, hi: 1e6, max_len: 16 },
        "",
        "the later passes' per-level thresholds of the irradiance discontinuity, finest first",
    ),
    def(
        "build.irradiance_dither.density",
        real(0.0, 1.0),
        "",
        "the later passes' dithering: a pixel gets a record with this × its irradiance discontinuity",
    ),
    def(
        "build.world.paths_per_pixel",
        above(0.0, 64.0),
        "paths",
        "eye paths per pixel of the world-space stage (ic/world)",
    ),
    def(
        "build.world.cluster_px",
        above(0.0, 16384.0),
        "pixels",
        "a world-space cluster's box may not exceed this many pixel footprints of its first point",
    ),
    def(
        "build.world.normal_angle_deg",
        real(0.0, 180.0),
        "degrees",
        "candidates' normals within this angle count as the same",
    ),
    def("build.world.per_cluster", Range::Int(1, 64), "records", "at most this many candidates per cluster"),
    def(
        "build.world.max_cluster",
        Range::Int(1, 1 << 16),
        "points",
        "a cluster closes after this many members (bounds one GPU invocation's work)",
    ),
    def(
        "anytime.build_share",
        above(0.0, 1.0),
        "",
        "under --time T the build's passes stop by this share of T, so that a short budget leaves the final render time",
    ),
    def(
        "anytime.refine_share",
        real(0.0, 0.9),
        "",
        "this share of the time after the build refines the records (with --spp: share/(1 − share) × spp rays/pixel)",
    ),
    def(
        "anytime.densify_share",
        real(0.0, 0.9),
        "",
        "with --time: densify the cache (κ × √2, the passes again) while one more fits this share of the refinement",
    ),
    def(
        "anytime.progressive",
        Range::Bool,
        "",
        "with --time: refinement alternates with passes of the final render, earlier samples brought to the refined cache (false: refine, then render)",
    ),
    def(
        "anytime.balanced",
        Range::Bool,
        "",
        "the progressive render refines while a generation removes more of the image's squared error per second than rendering (false: refine_share of every cycle)",
    ),
    def(
        "final_render.primary",
        Range::Bool,
        "",
        "camera samples reuse their pixel's interpolation (ic/primary) instead of one lookup each",
    ),
    def("final_render.light_samples", Range::Int(1, 1024), "rays", "shadow rays at a vertex that reads the cache"),
];

pub(super) fn in_range(r: Range, v: &Value) -> bool {
    let real = |v: &Value, lo: f64, hi: f64, open: bool| {
        v.as_f64().is_some_and(|x| x.is_finite() && x <= hi && if open { x > lo } else { x >= lo })
    };
    match r {
        Range::Int(lo, hi) => v.as_i64().is_some_and(|x| (lo..=hi).contains(&x)),
        Range::OneOf(set) => v.as_i64().is_some_and(|x| set.contains(&x)),
        Range::Real { lo, hi, open } => real(v, lo, hi, open),
        Range::RealOrAuto { lo, hi } => v.as_str() == Some("auto") || real(v, lo, hi, false),
        Range::RealList { lo, hi, max_len } => v
            .as_array()
            .is_some_and(|a| !a.is_empty() && a.len() <= max_len && a.iter().all(|x| real(x, lo, hi, false))),
        Range::Bool => v.is_boolean(),
        Range::Word(words) => v.as_str().is_some_and(|s| words.contains(&s)),
    }
}

pub(super) fn range_text(r: Range) -> String {
    match r {
        Range::Int(lo, hi) => format!("{lo} to {hi}"),
        Range::OneOf(set) => set.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "),
        Range::Real { lo, hi, open: true } => format!("above {lo}, at most {hi}"),
        Range::Real { lo, hi, open: false } => format!("{lo} to {hi}"),
        Range::RealOrAuto { lo, hi } => format!("auto, or {lo} to {hi}"),
        Range::RealList { lo, hi, max_len } => format!("1 to {max_len} numbers, each {lo} to {hi}"),
        Range::Bool => "true, false".into(),
        Range::Word(words) => words.join(", "),
    }
}

pub(super) fn type_name(r: Range) -> &'static str {
    match r {
        Range::Int(..) | Range::OneOf(_) => "a whole number",
        Range::Real { .. } => "a number",
        Range::RealOrAuto { .. } => "a number or \"auto\"",
        Range::RealList { .. } => "a list of numbers",
        Range::Bool => "true or false",
        Range::Word(_) => "a word",
    }
}
