//! Every parameter of a render, typed and documented in one place.
//!
//! [`Config`] holds the path tracer's, the irradiance cache's, the build's, the anytime cache's and the final
//! render's settings in sections whose keys are the engine structs' field names (`ic.kappa` is
//! `IcParams::kappa`, `build.r_min_px` is `BuildParams::r_min_px`), so a concept has one name in the config file,
//! in `--set`, in the code and in the docs. [`PARAMS`] defines each key once: its meaning, unit and range;
//! `validate` checks every key against it, and `reference_table` renders it (docs/parameters.md, tested).
//!
//! A config is made from a preset ([`PRESETS`]: `default`, the measured best; `paper`, Frolov et al.'s values;
//! `gather`, the final gather), then a TOML file (`--config`), then `key=value` settings (`--set`), each
//! overriding the one before. Keys are checked as they are read: an unknown key or a wrong type is an error that
//! names it, never silently ignored.
mod params;

use params::{in_range, range_text, type_name};
pub use params::{ParamDef, Range, MAX_RAYS, PARAMS};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The path tracer's settings (the plain render, the reference, the records' hemisphere paths and the IC final
/// render all use them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PtConfig {
    pub max_diffuse_bounces: u32,
    pub max_depth: u32,
    pub rr_start: u32,
    pub stratified: bool,
    pub caster: String,
}

/// The most and fewest samples per pixel of the adaptive budgets (`--time`, `--accuracy`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetConfig {
    pub max_spp: u32,
    pub min_spp: u32,
}

/// A value the renderer may choose itself: `"auto"` in a file, or a number.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Auto {
    Value(f32),
    Word(AutoWord),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    Auto,
}

impl Auto {
    pub const AUTO: Auto = Auto::Word(AutoWord::Auto);
    pub fn value(self) -> Option<f32> {
        match self {
            Auto::Value(v) => Some(v),
            Auto::Word(_) => None,
        }
    }
}

/// The records and their interpolation (`IcParams`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IcConfig {
    pub accuracy: f32,
    pub initial_rays: u32,
    pub max_round_rays: u32,
    pub round_growth: u32,
    pub error_floor: f32,
    pub cache_environment: bool,
    pub gather: u32,
    pub kappa: f32,
    pub radius_scale: f32,
    pub validity_clamping: bool,
    pub clamp_k: u32,
    pub clamp_angle_deg: f32,
    pub neighbour_clamping: bool,
    pub gradients: bool,
    pub translational_extrapolation: bool,
    pub translational_scale: Auto,
    pub reuse_group: u32,
    pub reuse_min_error: f32,
    pub brightness: f32,
    pub min_weight: f32,
}

/// The multipass build (`BuildParams`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildConfig {
    pub max_passes: u32,
    pub min_candidates: u32,
    pub r_min_px: f32,
    pub r_max_px: f32,
    pub resolution_scale: f32,
    /// the engine's own structs: their fields are the keys
    pub disc: crate::ic::discontinuity::DiscParams,
    pub geometry_dither: crate::ic::dither::DitherParams,
    pub irradiance_dither: crate::ic::dither::DitherParams,
    pub world: crate::ic::world::WorldParams,
}

/// The anytime cache: what share of the time after the build improves the cache.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnytimeConfig {
    pub build_share: f32,
    pub refine_share: f32,
    pub densify_share: f32,
    pub progressive: bool,
    pub balanced: bool,
}

/// The IC final render (`FinalParams`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalConfig {
    pub primary: bool,
    pub light_samples: u32,
}

/// Every parameter of a render; see the module's comment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub pt: PtConfig,
    pub budget: BudgetConfig,
    pub ic: IcConfig,
    pub build: BuildConfig,
    pub anytime: AnytimeConfig,
    pub final_render: FinalConfig,
}

/// The presets: a name and what it is.
pub const PRESETS: &[(&str, &str)] = &[
    ("default", "the measured best: path reuse, brightness weighting, the anytime cache"),
    ("paper", "Frolov et al.'s settings: 1,024-ray records at 10 %, rounds ×4, relative criteria, no refinement"),
    ("gather", "the final gather: one path-traced bounce, then a coarser cache (128-ray records); best with --denoise"),
];

impl Default for Config {
    /// The measured best (the `default` preset): what `render`, `audit` and the tests use.
    fn default() -> Self {
        use crate::ic::build::BuildParams;
        let b = BuildParams::default();
        let ic = b.ic;
        let fin = crate::ic::primary::FinalParams::default();
        let pt = crate::pt::PtParams::default();
        Config {
            pt: PtConfig {
                max_diffuse_bounces: pt.max_diffuse_bounces,
                max_depth: pt.max_depth,
                rr_start: pt.rr_start,
                stratified: pt.stratified,
                caster: "auto".into(),
            },
            budget: BudgetConfig { max_spp: 4096, min_spp: 16 },
            ic: IcConfig {
                accuracy: ic.accuracy,
                initial_rays: ic.initial_rays,
                max_round_rays: ic.max_round_rays,
                round_growth: ic.round_growth,
                error_floor: ic.error_floor,
                cache_environment: ic.cache_environment,
                gather: ic.gather,
                kappa: ic.kappa,
                radius_scale: ic.radius_scale,
                validity_clamping: ic.validity_clamping,
                clamp_k: ic.clamp_k,
                clamp_angle_deg: ic.clamp_angle_deg,
                neighbour_clamping: ic.neighbour_clamping,
                gradients: ic.gradients,
                translational_extrapolation: ic.translational_extrapolation,
                translational_scale: Auto::AUTO,
                // the engine's own default is the paper's plain evaluation (its closed-form tests are written
                // for it); the product's is path reuse and brightness weighting (BENCHMARKS.md, the ablation)
                reuse_group: crate::ic::record::REUSE_GROUP,
                reuse_min_error: ic.reuse_min_error,
                brightness: crate::ic::record::BRIGHTNESS,
                min_weight: ic.min_weight,
            },
            build: BuildConfig {
                max_passes: b.max_passes,
                min_candidates: b.min_candidates,
                r_min_px: b.r_min_px,
                r_max_px: b.r_max_px,
                resolution_scale: b.resolution_scale,
                disc: b.disc,
                geometry_dither: b.geometry_dither.clone(),
                irradiance_dither: b.irradiance_dither.clone(),
                world: b.world,
            },
            anytime: AnytimeConfig {
                build_share: crate::ic::build::TIME_BUILD_SHARE as f32,
                refine_share: crate::ic::refine::REFINE_SHARE,
                densify_share: crate::ic::refine::DENSIFY_SHARE,
                progressive: true,
                balanced: false,
            },
            final_render: FinalConfig { primary: fin.primary, light_samples: fin.light_samples },
        }
    }
}

/// A config error: the key (or file) and what is wrong, in one line.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

fn err(s: impl Into<String>) -> ConfigError {
    ConfigError(s.into())
}

impl Config {
    /// A preset by name ([`PRESETS`]).
    pub fn preset(name: &str) -> Result<Config, ConfigError> {
        let mut c = Config::default();
        match name {
            "default" => {}
            "paper" => {
                let ic = &mut c.ic;
                ic.accuracy = 0.1;
                ic.initial_rays = 1024;
                ic.round_growth = 4;
                ic.error_floor = 0.0;
                ic.cache_environment = false;
                ic.translational_extrapolation = false;
                ic.reuse_group = 0;
                ic.brightness = 0.0;
                c.anytime.refine_share = 0.0;
                c.anytime.densify_share = 0.0;
                c.final_render.light_samples = 4;
            }
            "gather" => c = c.with_gather(1),
            _ => {
                let names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
                return Err(err(format!("unknown preset {name:?} (one of: {})", names.join(", "))));
            }
        }
        Ok(c)
    }

    /// This config with a final gather of `g` bounces and, for g > 0, the settings a gather is measured best with
    /// (the `gather` preset, and the audit's gather rungs): 128-ray records, no refinement, and the build stopped by
    /// a quarter of a time budget.
    pub fn with_gather(mut self, g: u32) -> Config {
        self.ic.gather = g;
        if g > 0 {
            self.ic.initial_rays = crate::ic::record::GATHER_FIRST_ROUND_RAYS;
            self.anytime.refine_share = crate::ic::refine::refine_share_for(g);
            self.anytime.build_share = crate::ic::build::time_build_share(g) as f32;
        }
        self
    }

    /// The definition of a key; an unknown key is an error naming the nearest known one.
    pub fn def(key: &str) -> Result<&'static ParamDef, ConfigError> {
        PARAMS.iter().find(|d| d.key == key).ok_or_else(|| {
            let near = PARAMS.iter().min_by_key(|d| edit_distance(d.key, key)).map(|d| d.key).unwrap_or("");
            err(format!("unknown parameter {key:?} (did you mean {near}? `irrcache config --list` lists them)"))
        })
    }

    /// `--set KEY=VALUE`: the value parsed as the key's type (a list: comma-separated numbers).
    pub fn set(&mut self, assignment: &str) -> Result<(), ConfigError> {
        let Some((key, text)) = assignment.split_once('=') else {
            return Err(err(format!("--set {assignment:?}: expected KEY=VALUE, e.g. ic.kappa=2")));
        };
        let (key, text) = (key.trim(), text.trim());
        let d = Config::def(key)?;
        let bad = |what: &str| err(format!("{key}={text}: {what}"));
        let v = match d.range {
            Range::Int(..) | Range::OneOf(_) => {
                Value::from(text.parse::<i64>().map_err(|_| bad("expected a whole number"))?)
            }
            Range::Real { .. } => number(text).ok_or_else(|| bad("expected a finite number"))?,
            Range::RealOrAuto { .. } if text == "auto" => Value::from("auto"),
            Range::RealOrAuto { .. } => number(text).ok_or_else(|| bad("expected a finite number or auto"))?,
            Range::RealList { .. } => Value::Array(
                text.split(',')
                    .map(|t| number(t.trim()))
                    .collect::<Option<_>>()
                    .ok_or_else(|| bad("expected comma-separated finite numbers"))?,
            ),
            Range::Bool => Value::from(match text {
                "true" | "on" | "yes" | "1" => true,
                "false" | "off" | "no" | "0" => false,
                _ => return Err(bad("expected true or false")),
            }),
            Range::Word(_) => Value::from(text),
        };
        let mut tree = self.tree();
        put(&mut tree, d, v, key)?;
        self.replace_with(tree, key)
    }

    /// A TOML file's settings over this config (`--config`): every key must be known and of its type.
    pub fn overlay_toml(&mut self, text: &str, source: &str) -> Result<(), ConfigError> {
        let t: toml::Table = toml::from_str(text).map_err(|e| err(format!("{source}: not valid TOML: {e}")))?;
        let tree = serde_json::to_value(t).map_err(|e| err(format!("{source}: {e}")))?;
        let mut leaves = Vec::new();
        flatten("", &tree, &mut leaves);
        // every key into one tree, read back once: a file with a bad key changes nothing
        let mut into = self.tree();
        for (key, v) in leaves {
            let d = Config::def(&key).map_err(|e| err(format!("{source}: {e}")))?;
            put(&mut into, d, v, &format!("{source}: {key}"))?;
        }
        self.replace_with(into, source)
    }

    /// The config as the JSON tree the keys address.
    fn tree(&self) -> Value {
        serde_json::to_value(self).expect("a Config serializes")
    }

    /// The config read back from `tree` (each value already checked against its key's type by `put`).
    fn replace_with(&mut self, tree: Value, what: &str) -> Result<(), ConfigError> {
        *self = serde_json::from_value(tree).map_err(|e| err(format!("{what}: {e}")))?;
        Ok(())
    }

    /// Every key within its range, and the rules between keys.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let tree = self.tree();
        for d in PARAMS {
            let v = lookup(&tree, d.key).expect("every PARAMS key is in Config");
            if !in_range(d.range, v) {
                return Err(err(format!("{}={} is out of range: {}", d.key, show(v), range_text(d.range))));
            }
        }
        if self.build.r_max_px < self.build.r_min_px {
            return Err(err(format!(
                "build.r_max_px={} is below build.r_min_px={}",
                self.build.r_max_px, self.build.r_min_px
            )));
        }
        if self.ic.gather > 0 && self.ic.gather >= self.pt.max_diffuse_bounces {
            return Err(err(format!(
                "ic.gather={} must be below pt.max_diffuse_bounces={}: the cache would add light the path tracer \
                 leaves out",
                self.ic.gather, self.pt.max_diffuse_bounces
            )));
        }
        if self.ic.translational_scale.value().is_some() && !(self.ic.gradients && self.ic.translational_extrapolation)
        {
            return Err(err(format!(
                "ic.translational_scale={} needs ic.gradients=true and ic.translational_extrapolation=true (it scales \
                 their extrapolation)",
                show(&serde_json::to_value(self.ic.translational_scale).expect("serializes"))
            )));
        }
        // (budget.min_spp ≤ budget.max_spp is checked where --accuracy uses them: the default min_spp must not be
        // blamed for a max_spp the user chose for --time)
        Ok(())
    }

    /// The keys whose values differ from `base`'s, in `PARAMS` order.
    pub fn changed_from(&self, base: &Config) -> Vec<&'static str> {
        let (a, b) = (self.tree(), base.tree());
        PARAMS.iter().filter(|d| lookup(&a, d.key) != lookup(&b, d.key)).map(|d| d.key).collect()
    }

    /// A key's value as the docs and `irrcache config` print it.
    pub fn value_text(&self, key: &str) -> Option<String> {
        lookup(&self.tree(), key).map(show)
    }

    /// Every key's value as [`Self::value_text`] gives it, in `PARAMS` order.
    pub fn values(&self) -> Vec<(&'static ParamDef, String)> {
        let tree = self.tree();
        PARAMS.iter().map(|d| (d, lookup(&tree, d.key).map(show).unwrap_or_default())).collect()
    }

    /// The config as a TOML file `--config` reads back.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a Config is TOML")
    }

    /// The path tracer's parameters.
    pub fn pt_params(&self, seed: u32) -> crate::pt::PtParams {
        crate::pt::PtParams {
            max_diffuse_bounces: self.pt.max_diffuse_bounces,
            max_depth: self.pt.max_depth,
            rr_start: self.pt.rr_start,
            seed,
            stratified: self.pt.stratified,
        }
    }

    /// The cache build's parameters (seed: the render's).
    pub fn build_params(&self, seed: u32) -> crate::ic::build::BuildParams {
        let mut b = crate::ic::build::BuildParams::default();
        let (c, ic) = (&self.ic, &mut b.ic);
        ic.accuracy = c.accuracy;
        ic.initial_rays = crate::ic::record::first_round_rays(c.initial_rays);
        ic.max_round_rays = c.max_round_rays.max(ic.initial_rays);
        ic.round_growth = c.round_growth;
        ic.error_floor = c.error_floor;
        ic.cache_environment = c.cache_environment;
        ic.gather = c.gather;
        ic.kappa = c.kappa;
        ic.radius_scale = c.radius_scale;
        ic.validity_clamping = c.validity_clamping;
        ic.clamp_k = c.clamp_k;
        ic.clamp_angle_deg = c.clamp_angle_deg;
        ic.neighbour_clamping = c.neighbour_clamping;
        ic.gradients = c.gradients;
        ic.translational_extrapolation = c.translational_extrapolation;
        match c.translational_scale.value() {
            Some(s) => {
                ic.translational_scale = s;
                ic.translational_fit = false;
            }
            None => ic.translational_fit = true,
        }
        ic.reuse_group = c.reuse_group;
        ic.reuse_min_error = c.reuse_min_error;
        ic.brightness = c.brightness;
        ic.min_weight = c.min_weight;
        ic.seed = seed;
        let c = &self.build;
        b.max_passes = c.max_passes;
        b.min_candidates = c.min_candidates;
        b.r_min_px = c.r_min_px;
        b.r_max_px = c.r_max_px;
        b.resolution_scale = c.resolution_scale;
        b.disc = c.disc;
        b.geometry_dither = c.geometry_dither.clone();
        b.irradiance_dither = c.irradiance_dither.clone();
        b.world = c.world;
        b
    }

    /// The IC final render's parameters.
    pub fn final_params(&self) -> crate::ic::primary::FinalParams {
        crate::ic::primary::FinalParams {
            primary: self.final_render.primary,
            light_samples: self.final_render.light_samples,
        }
    }

    /// docs/parameters.md: every key with its meaning, unit, range, default and paper value, generated from
    /// [`PARAMS`] and the presets (`tests/config.rs` checks the committed file against it).
    pub fn reference_table() -> String {
        let (d, p) = (Config::default(), Config::preset("paper").expect("a preset"));
        let mut s = String::from(
            "# Parameters\n\nEvery parameter of `irrcache render` and `irrcache audit`, set by `--preset NAME`, then \
             `--config FILE.toml`, then `--set KEY=VALUE` (repeatable), each over the one before. `irrcache config` \
             prints the resulting file. Generated from `reference/src/config/` (`irrcache config --markdown`).\n\n\
             Presets:\n\n",
        );
        for (name, what) in PRESETS {
            s += &format!("- `{name}`: {what}\n");
        }
        s += "\n| key | meaning | unit | range | default | paper |\n|---|---|---|---|---|---|\n";
        for ((def, dv), (_, pv)) in d.values().into_iter().zip(p.values()) {
            s += &format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                def.key,
                def.meaning,
                def.unit,
                range_text(def.range),
                dv,
                if pv == dv { "=".to_string() } else { pv }
            );
        }
        s
    }
}

/// One key's value into `tree`, checked against the key's type (the range is `validate`'s). Every whole-number key
/// is a u32.
fn put(tree: &mut Value, d: &ParamDef, v: Value, what: &str) -> Result<(), ConfigError> {
    let ok = match d.range {
        Range::Int(..) | Range::OneOf(_) => v.as_u64().is_some_and(|x| x <= u32::MAX as u64),
        Range::Real { .. } => v.is_number(),
        Range::RealOrAuto { .. } => v.is_number() || v.as_str() == Some("auto"),
        Range::RealList { .. } => v.as_array().is_some_and(|a| a.iter().all(Value::is_number)),
        Range::Bool => v.is_boolean(),
        Range::Word(_) => v.is_string(),
    };
    if !ok {
        return Err(err(format!("{what}: expected {}, got {v}", type_name(d.range))));
    }
    *d.key.split('.').try_fold(tree, |t, k| t.get_mut(k)).expect("every PARAMS key is in Config") = v;
    Ok(())
}

/// A finite number (JSON has no NaN or infinity: they would read as null).
fn number(text: &str) -> Option<Value> {
    text.parse::<f64>().ok().filter(|x| x.is_finite()).map(Value::from)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&key, v, out);
            }
        }
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

fn lookup<'a>(tree: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(tree, |t, k| t.get(k))
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(show).collect::<Vec<_>>().join(","),
        Value::Number(n) => match n.as_f64() {
            // an f32 through f64 prints its shortest f32 form (0.3, not 0.30000001192092896)
            Some(f) if n.is_f64() => format!("{}", f as f32),
            _ => n.to_string(),
        },
        _ => v.to_string(),
    }
}

/// Levenshtein distance, for the nearest key to a misspelt one.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests;
