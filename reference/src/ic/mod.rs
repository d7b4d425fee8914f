//! The irradiance cache (Frolov et al. §3.5–3.7), CPU oracle. One module per stage, named as the paper's stages:
//! - [`evaluate`]: batched record evaluation by progressive Hammersley hemisphere sampling (§3.5);
//! - [`knn`]: the auxiliary point structure for k-nearest-neighbour and sphere queries (§3.6 phase 1);
//! - [`clamp`]: validity-radius clamping (the paper's heuristic) and Křivánek neighbour clamping (§3.6);
//! - [`octree`]: the main multiple-reference octree, flattened into Pod arrays, stackless lookup (§3.6–3.7);
//! - [`reuse`]: path reuse between a batch's records (Bekaert et al. 2002), after the evaluation;
//! - [`interpolate`]: Tabellion–Lamorlette weights with optional gradients (§3.7);
//! - [`primary`]: the cache interpolated once per pixel for the final render's primary hits (§3.9);
//! - [`refine`]: after the build, records keep sampling their hemispheres (the anytime cache);
//! - [`progressive`]: the final render's samples brought to a refined cache (passes alternating with refinement);
//! - [`cache`]: the paper's `Insert` procedure tying them together on a whole batch;
//! - [`discontinuity`], [`dither`], [`world`], [`build`]: the multipass construction (`Create_IC`, §3.1–3.2), and
//!   the densification of a built cache (the anytime cache's other lever);
//! - [`morton`]: the 3D Z-curve that the world stage, path reuse and refinement order points on;
//! - [`file`]: the versioned cache file.
//!
//! The final render (§3.3) is the path tracer with a cache (`pt::PtContext::cache`), which it reads through
//! `pt::FinalLookup` ([`primary::FinalCache`] implements it): the path tracer knows no type of the cache's.
//! Data are flat arrays of `#[repr(C)]` Pod structs with u32 indices and f32 values, reduced in a fixed order,
//! so the GPU stages can mirror them line by line.
pub mod backend;
pub mod build;
pub mod cache;
pub mod clamp;
pub mod discontinuity;
pub mod dither;
pub mod evaluate;
pub mod file;
pub mod hemisphere;
pub mod interpolate;
pub mod knn;
pub mod morton;
pub mod octree;
pub mod primary;
pub mod progressive;
pub mod record;
pub mod refine;
pub mod reuse;
pub mod world;

// the build's parts (`build` names their public items)
mod build_params;
mod densify;
mod dump;
mod passes;

pub use cache::IrradianceCache;

/// What a build pass looks through: the camera and the image size (the build's, `build::BuildParams::build_size`).
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub cam: &'a crate::scene::Camera,
    pub width: u32,
    pub height: u32,
}

impl<'a> View<'a> {
    pub fn new(cam: &'a crate::scene::Camera, width: u32, height: u32) -> View<'a> {
        View { cam, width, height }
    }
}

/// Which random streams a pass draws from: the build's seed and the pass index (dithering and world-space paths).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PassKey {
    pub seed: u32,
    pub pass: u32,
}

/// A screen-space pass's interpolated cache: the irradiance discontinuity's input (`ic/discontinuity`).
#[derive(Clone, Copy, Debug)]
pub struct IrradianceImage<'a> {
    pub width: u32,
    pub height: u32,
    /// luminance of the interpolated E per pixel
    pub e: &'a [f32],
    /// the lookup found records (Σw ≥ the minimum weight)
    pub covered: &'a [bool],
    /// a Lambertian primary hit
    pub visible: &'a [bool],
    /// `IcParams::brightness`, and the cache's `brightness_ref` Ē (0: none yet)
    pub brightness: f32,
    pub e_ref: f32,
}
pub use record::{IcParams, IcRecord};
