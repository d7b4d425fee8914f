//! The pipeline's stages, one name each. A stage's id (`ic/evaluate`) is its module path under `reference/src/`,
//! and where it has one its GPU twin's under `gpu/src/` and its shader's under `shaders/`; the same id names its
//! GPU timings (`gpu.stage_seconds` in `--stats`), its build errors (`ic::backend::StageError`) and, as
//! [`Stage::dir`], the folder a failing differential test dumps to (`target/diff/ic_evaluate/…`).
//! `tests/gpu_layout.rs` checks that every file [`Stage::files`] names exists.
use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Stage {
    /// closest-hit and occlusion queries (CPU: `accel/`, Embree or obvhs)
    Raycast,
    /// the primary hit at every pixel centre
    Gbuffer,
    /// the path tracer (and the IC final render's paths)
    Pt,
    /// ic/discontinuity: geometry and irradiance discontinuity pyramids (§3.2–3.3)
    Discontinuity,
    /// ic/dither: binary dithering of a blended pyramid (§3.4)
    Dither,
    /// ic/interpolate: Tabellion–Lamorlette lookups over the octree (§3.7)
    Interpolate,
    /// ic/world: world-space candidates, Z-curve clusters, distinct normals (§3.6)
    World,
    /// ic/evaluate: progressive hemisphere sampling of a batch of records (§3.5)
    Evaluate,
    /// ic/insert: k-NN, validity-radius and neighbour clamping, octree (§3.7–3.8); on the CPU on every backend
    Insert,
    /// ic/reuse: path reuse between a batch's records (Bekaert et al. 2002), after the evaluation
    Reuse,
    /// ic/primary: screen-space IC for primary hits (§3.9)
    Primary,
    /// ic/refine: after the build, records keep sampling their hemispheres (merged estimates)
    Refine,
    /// the GPU radix sort and scan that the world stage and the evaluation use
    Sort,
}

/// Where a stage lives: its CPU module, its GPU module and its shader (paths from the repository root; None where
/// the stage has no such twin, with the reason in `Stage::files`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StageFiles {
    pub cpu: Option<&'static str>,
    pub gpu: Option<&'static str>,
    pub shader: Option<&'static str>,
}

impl Stage {
    pub const ALL: [Stage; 13] = [
        Stage::Raycast,
        Stage::Gbuffer,
        Stage::Pt,
        Stage::Discontinuity,
        Stage::Dither,
        Stage::Interpolate,
        Stage::World,
        Stage::Evaluate,
        Stage::Insert,
        Stage::Reuse,
        Stage::Primary,
        Stage::Refine,
        Stage::Sort,
    ];

    pub const fn id(self) -> &'static str {
        match self {
            Stage::Raycast => "raycast",
            Stage::Gbuffer => "gbuffer",
            Stage::Pt => "pt",
            Stage::Discontinuity => "ic/discontinuity",
            Stage::Dither => "ic/dither",
            Stage::Interpolate => "ic/interpolate",
            Stage::World => "ic/world",
            Stage::Evaluate => "ic/evaluate",
            Stage::Insert => "ic/insert",
            Stage::Reuse => "ic/reuse",
            Stage::Primary => "ic/primary",
            Stage::Refine => "ic/refine",
            Stage::Sort => "sort",
        }
    }

    /// The id as one path component, for dump folders: `ic_evaluate`.
    pub fn dir(self) -> String {
        self.id().replace('/', "_")
    }

    /// The stage whose id this is.
    pub fn from_id(id: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.id() == id)
    }

    pub fn files(self) -> StageFiles {
        let f = |cpu, gpu, shader| StageFiles { cpu: Some(cpu), gpu: Some(gpu), shader: Some(shader) };
        match self {
            Stage::Raycast => f("reference/src/accel/mod.rs", "gpu/src/raycast.rs", "shaders/raycast.wgsl"),
            Stage::Gbuffer => f("reference/src/gbuffer.rs", "gpu/src/gbuffer.rs", "shaders/gbuffer.wgsl"),
            Stage::Pt => f("reference/src/pt.rs", "gpu/src/pt.rs", "shaders/pt.wgsl"),
            Stage::Discontinuity => {
                f("reference/src/ic/discontinuity.rs", "gpu/src/ic/discontinuity.rs", "shaders/ic/discontinuity.wgsl")
            }
            // the GPU dithers in the discontinuity pass that blends the pyramid (one dispatch chain, one file)
            Stage::Dither => {
                f("reference/src/ic/dither.rs", "gpu/src/ic/discontinuity.rs", "shaders/ic/discontinuity.wgsl")
            }
            Stage::Interpolate => {
                f("reference/src/ic/interpolate.rs", "gpu/src/ic/interpolate.rs", "shaders/ic/interpolate.wgsl")
            }
            Stage::World => f("reference/src/ic/world.rs", "gpu/src/ic/world.rs", "shaders/ic/world.wgsl"),
            Stage::Evaluate => f("reference/src/ic/evaluate.rs", "gpu/src/ic/evaluate.rs", "shaders/ic/evaluate.wgsl"),
            // insertion stays on the CPU on every backend, as in the paper (k-NN, clamping and the octree rebuild)
            Stage::Insert => StageFiles { cpu: Some("reference/src/ic/cache.rs"), gpu: None, shader: None },
            Stage::Reuse => f("reference/src/ic/reuse.rs", "gpu/src/ic/reuse.rs", "shaders/ic/reuse.wgsl"),
            Stage::Primary => f("reference/src/ic/primary.rs", "gpu/src/ic/primary.rs", "shaders/ic/primary.wgsl"),
            // the GPU refines by its own evaluation on the generation's stream; the merge is the CPU's on both
            // backends, as the evaluation's `finish` is
            Stage::Refine => f("reference/src/ic/refine.rs", "gpu/src/ic/evaluate.rs", "shaders/ic/evaluate.wgsl"),
            // a GPU building block: the CPU sorts with the standard library
            Stage::Sort => StageFiles { cpu: None, gpu: Some("gpu/src/sort.rs"), shader: Some("shaders/sort.wgsl") },
        }
    }
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_round_trip() {
        let mut ids: Vec<&str> = Stage::ALL.iter().map(|s| s.id()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), Stage::ALL.len());
        for s in Stage::ALL {
            assert_eq!(Stage::from_id(s.id()), Some(s));
            assert!(!s.dir().contains('/'));
        }
        assert_eq!(Stage::from_id("ic/nothing"), None);
    }
}
