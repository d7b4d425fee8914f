//! What machine produced a figure (goes into every stats JSON and report).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Machine {
    pub cpu: String,
    pub logical_cpus: usize,
    pub threads: usize,
    pub os: String,
}

pub fn describe() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()))
        .unwrap_or_else(|| "unknown".into());
    Machine {
        cpu,
        logical_cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        threads: rayon::current_num_threads(),
        os: std::env::consts::OS.to_string(),
    }
}

/// Bytes per pixel a render plans: the PT's accumulators, image, variance, sample counts and outputs; the IC
/// adds its G-buffer, discontinuity pyramids, dither masks and interpolation maps.
pub const PT_BYTES_PER_PIXEL: u64 = 64;
pub const IC_BYTES_PER_PIXEL: u64 = 192;

/// Refuse an image whose planned memory is over the limit (`--max-memory`, default from the machine) before
/// anything is allocated.
pub fn check_render_memory(width: u32, height: u32, ic: bool) -> anyhow::Result<()> {
    use irrcache_reference::files::{human_bytes, memory_limit};
    let per = PT_BYTES_PER_PIXEL + if ic { IC_BYTES_PER_PIXEL } else { 0 };
    let need = width as u64 * height as u64 * per;
    let limit = memory_limit();
    if need > limit {
        anyhow::bail!("a {width}x{height} render needs about {}, over the memory limit of {} (--max-memory)", human_bytes(need), human_bytes(limit));
    }
    Ok(())
}
