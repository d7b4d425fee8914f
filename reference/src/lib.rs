//! irrcache-reference: the CPU oracle. Scene model and loader, ray casting (Embree 4 + obvhs), the shared
//! counter-based RNG, sampling, BSDFs and lights, the reference path tracer (`pt`), images and metrics.
//! The irradiance-cache stages (`ic/`), one module per stage, named by `stage::Stage`.
// `!(x > 0.0)` is how this code says "not a positive number, NaN included": deliberate, not a slip
#![allow(clippy::neg_cmp_op_on_partial_ord)]
pub mod accel;
pub mod bsdf;
pub mod config;
pub mod files;
pub mod gbuffer;
pub mod ic;
pub mod image;
pub mod lights;
pub mod metrics;
pub mod pt;
pub mod ray;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod stage;
pub mod surface;

pub use glam;
