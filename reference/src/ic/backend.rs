//! Who runs the heavy stages of `Create_IC` (§3.1): the G-buffer, the geometry and irradiance discontinuity
//! pyramids with their dithering, the screen-space interpolation, the world-space stage and the record
//! evaluation. Insertion (k-NN, clamping, octree) stays on the CPU on every backend, as in the paper.
//!
//! [`CpuBackend`] is the oracle; the GPU's (`irrcache_gpu::ic::build::GpuBackend`) implements the same trait.
//! Every stage returns a `Result`: a failing stage ends the build with its error (named by stage), so a build is
//! never half GPU, half CPU fallback.
use super::cache::{interpolate_image, IrradianceCache};
use super::discontinuity::{blend, geometry_pyramid, irradiance_pyramid, DiscParams, Map, Pyramid};
use super::dither::{dither, DitherParams};
use super::evaluate::{evaluate, Content, EvalStats};
use super::record::{IcParams, IcRecord};
use super::world::{world_stage, WorldOutput, WorldParams};
use super::{IrradianceImage, PassKey, View};
use crate::gbuffer::{gbuffer, GBuffer};
use crate::pt::PtContext;
use crate::scene::Camera;
use crate::stage::Stage;

/// A stage of the build that failed on its backend.
#[derive(Debug, thiserror::Error)]
#[error("{backend} stage {stage}: {msg}")]
pub struct StageError {
    pub backend: &'static str,
    pub stage: Stage,
    pub msg: String,
}

pub type StageResult<T> = Result<T, StageError>;

/// A discontinuity pyramid, its blend and the dithered selection (pixel indices, ascending).
pub type Selection = (Pyramid, Map, Vec<u32>);

pub trait IcBackend: Sync {
    /// "cpu" or "gpu", for errors and statistics.
    fn name(&self) -> &'static str;

    /// Stage `gbuffer`: the primary hit at every pixel centre.
    fn gbuffer(&self, cam: &Camera, w: u32, h: u32) -> StageResult<GBuffer>;

    /// Stages `ic/discontinuity` (geometry) + `ic/dither` of the first pass: the selected pixels among `eligible`.
    fn geometry_dither(
        &self,
        g: &GBuffer,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        seed: u32,
    ) -> StageResult<Selection>;

    /// Stages `ic/discontinuity` (irradiance) + `ic/dither` of screen-space pass `key.pass`.
    fn irradiance_dither(
        &self,
        img: &IrradianceImage,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        key: PassKey,
    ) -> StageResult<Selection>;

    /// Stage `ic/interpolate` of a screen-space pass: (luminance of E, lookup hit) per pixel; `(0, false)` where
    /// `visible` is false.
    fn interpolate_image(
        &self,
        cache: &IrradianceCache,
        g: &GBuffer,
        visible: &[bool],
    ) -> StageResult<Vec<(f32, bool)>>;

    /// Stage `ic/world` of pass `key.pass`: candidates, Z-curve clusters, the chosen records.
    fn world(&self, cache: &IrradianceCache, view: View, wp: &WorldParams, key: PassKey) -> StageResult<WorldOutput>;

    /// Stage `ic/evaluate`: irradiance, gradients and harmonic-mean distances of a batch (ids from `first_id`);
    /// `floor`: the build's error floor, None for its first batch (which derives it, `EvalStats::floor`).
    fn evaluate(
        &self,
        records: &mut [IcRecord],
        first_id: u32,
        params: &IcParams,
        floor: Option<f64>,
    ) -> StageResult<EvalStats>;
}

/// The CPU oracle's stages (rayon, the CPU ray caster). It never fails.
pub struct CpuBackend<'a, 'b>(pub &'a PtContext<'b>);

impl IcBackend for CpuBackend<'_, '_> {
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn gbuffer(&self, cam: &Camera, w: u32, h: u32) -> StageResult<GBuffer> {
        Ok(gbuffer(self.0.scene, self.0.caster, cam, w, h))
    }
    fn geometry_dither(
        &self,
        g: &GBuffer,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        seed: u32,
    ) -> StageResult<Selection> {
        let pyr = geometry_pyramid(g, disc);
        let b = blend(&pyr);
        let sel = dither(&pyr, &b, dp, eligible, seed, 0);
        Ok((pyr, b, sel))
    }
    fn irradiance_dither(
        &self,
        img: &IrradianceImage,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        key: PassKey,
    ) -> StageResult<Selection> {
        let pyr = irradiance_pyramid(img, disc);
        let b = blend(&pyr);
        let sel = dither(&pyr, &b, dp, eligible, key.seed, key.pass);
        Ok((pyr, b, sel))
    }
    fn interpolate_image(
        &self,
        cache: &IrradianceCache,
        g: &GBuffer,
        visible: &[bool],
    ) -> StageResult<Vec<(f32, bool)>> {
        Ok(interpolate_image(cache, g, visible))
    }
    fn world(&self, cache: &IrradianceCache, view: View, wp: &WorldParams, key: PassKey) -> StageResult<WorldOutput> {
        Ok(world_stage(self.0, cache, view, wp, key))
    }
    fn evaluate(
        &self,
        records: &mut [IcRecord],
        first_id: u32,
        params: &IcParams,
        floor: Option<f64>,
    ) -> StageResult<EvalStats> {
        Ok(evaluate(records, first_id, self.0, params, Content::Indirect, floor))
    }
}
