//! Backend selection (`--backend cpu|gpu|auto`): `gpu` needs a GPU adapter (a clear error otherwise); `auto` uses
//! the GPU when there is one and says so, else the CPU renderer, with a message.
use anyhow::{Context, Result};
use irrcache_gpu::GpuContext;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Backend {
    Cpu,
    Gpu,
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

pub fn resolve(b: Backend, adapter: Option<&str>, quiet: bool) -> Result<Resolved> {
    match b {
        Backend::Cpu => Ok(Resolved::Cpu),
        Backend::Gpu => {
            let c = GpuContext::new(adapter).context("--backend gpu")?;
            if !quiet {
                eprintln!("backend gpu: {}", c.describe());
            }
            Ok(Resolved::Gpu(Box::new(c)))
        }
        Backend::Auto => match GpuContext::new(adapter) {
            Ok(c) => {
                if !quiet {
                    eprintln!("backend auto: using the GPU {}", c.describe());
                }
                Ok(Resolved::Gpu(Box::new(c)))
            }
            Err(e) => {
                if !quiet {
                    eprintln!("backend auto: no GPU ({e}); using the CPU renderer");
                }
                Ok(Resolved::Cpu)
            }
        },
    }
}
