//! Backend selection (`--backend cpu|gpu|auto`): `gpu` needs a GPU adapter (a clear error otherwise); `auto` uses
//! a hardware GPU when there is one and says so, else the CPU renderer, with a message; a software adapter
//! (llvmpipe) only when named with `--adapter`.
use anyhow::{Context, Result};
use irrcache_gpu::GpuContext;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Backend {
    /// the CPU renderer (rayon, Embree)
    Cpu,
    /// the wgpu renderer; an error without a GPU adapter
    Gpu,
    /// a hardware GPU if there is one, else the CPU renderer (software adapters only when named with --adapter)
    Auto,
}

/// The backend that will run, with its device.
pub enum Resolved {
    Cpu,
    Gpu(Box<GpuContext>),
}

impl Resolved {
    pub fn backend(&self) -> Backend {
        match self {
            Resolved::Cpu => Backend::Cpu,
            Resolved::Gpu(_) => Backend::Gpu,
        }
    }
}

/// Open the backend. Unless `quiet`, the first line printed names the device that will run the work.
pub fn resolve(b: Backend, adapter: Option<&str>, quiet: bool) -> Result<Resolved> {
    let cpu_line = || {
        let m = crate::machine::describe();
        format!("CPU {} ({} threads)", m.cpu, m.threads)
    };
    match b {
        Backend::Cpu => {
            if !quiet {
                eprintln!("device: {}", cpu_line());
            }
            Ok(Resolved::Cpu)
        }
        Backend::Gpu => {
            // (a software adapter only when named, as with auto: llvmpipe is far slower than the CPU renderer)
            let c = GpuContext::open(adapter, false).context("--backend gpu")?;
            if !quiet {
                eprintln!(
                    "device: GPU {}{}",
                    c.describe(),
                    if irrcache_gpu::context::is_software(&c.info) { " (a software adapter)" } else { "" }
                );
            }
            Ok(Resolved::Gpu(Box::new(c)))
        }
        // software adapters only when named: llvmpipe is a GPU to wgpu but far slower than the CPU renderer
        Backend::Auto => match GpuContext::open(adapter, false) {
            Ok(c) => {
                if !quiet {
                    eprintln!("device: GPU {} (backend auto)", c.describe());
                }
                Ok(Resolved::Gpu(Box::new(c)))
            }
            Err(e) if adapter.is_some() => Err(anyhow::Error::from(e).context("--backend auto --adapter")),
            Err(e) => {
                if !quiet {
                    eprintln!("device: {} (backend auto: {e})", cpu_line());
                }
                Ok(Resolved::Cpu)
            }
        },
    }
}
