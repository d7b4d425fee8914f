//! What can go wrong on the GPU, as one error type every stage returns.

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found (Vulkan; in CI this is Mesa lavapipe from mesa-vulkan-drivers)")]
    NoAdapter,
    #[error("no GPU adapter matches {name:?} (available: {available})")]
    AdapterNotFound { name: String, available: String },
    #[error("no hardware GPU adapter (only software ones: {available}; name one with --adapter to use it)")]
    OnlySoftware { available: String },
    #[error("cannot open the GPU device: {0}")]
    Device(String),
    /// an error no stage caught (out of memory) or the device's loss (`GpuContext::check_faults`)
    #[error("{0}")]
    Fault(String),
    #[error("shader: {0}")]
    Shader(String),
    #[error("GPU validation error in {0}")]
    Validation(String),
    #[error("GPU readback failed: {0}")]
    Map(String),
    #[error("too big for this GPU: {what} needs {size} bytes, {device} allows {limit} per buffer (a smaller scene or image, build.resolution_scale, or --backend cpu)")]
    TooLarge { what: String, size: u64, limit: u64, device: String },
    #[error("the scene's BVH is {depth} levels deep; the GPU traversal's stack holds {limit} (render it with --backend cpu)")]
    BvhTooDeep { depth: usize, limit: usize },
}
