//! The irradiance cache's GPU stages, one module per stage as in `reference/src/ic/` (the world-space stage is
//! `crate::ic_world`), and `build`: the GPU backend of `irrcache_reference::ic::build::create_ic_with`.
pub mod build;
pub mod cache;
pub mod discontinuity;
pub mod evaluate;
pub mod interpolate;
pub mod primary;
