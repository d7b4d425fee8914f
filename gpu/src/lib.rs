//! irrcache-gpu: the renderer's stages as wgpu compute pipelines over the WGSL in `shaders/`, each checked against
//! its CPU twin in `irrcache-reference` (tests/gpu_*.rs). Vulkan only: a real GPU, or Mesa's lavapipe in CI.
pub mod cache;
pub mod context;
pub mod dispatch;
pub mod error;
pub mod gbuffer;
pub mod ic;
pub mod layout;
pub mod pt;
pub mod raycast;
pub mod rng;
pub mod scene;
pub mod shaders;
pub mod sort;
pub mod stages;
pub mod types;

pub use context::GpuContext;
pub use error::GpuError;
pub use naga;
pub use scene::GpuScene;
pub use wgpu;
