//! The irradiance cache's GPU side: `build` is the GPU backend of `irrcache_reference::ic::build::create_ic_with`
//! (the stages themselves are in `stages.rs` and `ic_world.rs`, one WGSL entry file each under `shaders/`).
pub mod build;
