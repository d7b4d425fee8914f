//! The irradiance cache's GPU stages, one module per stage as in `reference/src/ic/` and `shaders/ic/`, and
//! `build`: the GPU backend of `irrcache_reference::ic::build::create_ic_with`.
pub mod build;
pub mod discontinuity;
pub mod evaluate;
pub mod interpolate;
pub mod primary;
pub mod reuse;
pub mod world;
