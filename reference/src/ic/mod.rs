//! The irradiance cache (Frolov et al. §3.5–3.7), CPU oracle. One module per stage, named as the paper's stages:
//! - [`evaluate`]: batched record evaluation by progressive Hammersley hemisphere sampling (§3.5);
//! - [`knn`]: the auxiliary point structure for k-nearest-neighbour and sphere queries (§3.6 phase 1);
//! - [`clamp`]: validity-radius clamping (the paper's heuristic) and Křivánek neighbour clamping (§3.6);
//! - [`octree`]: the main multiple-reference octree, flattened into Pod arrays, stackless lookup (§3.6–3.7);
//! - [`interpolate`]: Tabellion–Lamorlette weights with optional gradients (§3.7);
//! - [`primary`]: the cache interpolated once per pixel for the final render's primary hits (§3.9);
//! - [`cache`]: the paper's `Insert` procedure tying them together on a whole batch;
//! - [`discontinuity`], [`dither`], [`world`], [`build`]: the multipass construction (`Create_IC`, §3.1–3.2);
//! - [`file`]: the versioned cache file.
//! The final render (§3.3) is the path tracer with a cache (`pt::PtContext::cache`).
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
pub mod octree;
pub mod primary;
pub mod record;
pub mod world;

pub use cache::IrradianceCache;
pub use record::{IcParams, IcRecord};
