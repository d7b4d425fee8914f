//! Backend selection (`--backend cpu|gpu|auto`). The GPU backend arrives with the GPU issues; until then `gpu`
//! is a clear error and `auto` falls back to the CPU renderer with a message.
use anyhow::{bail, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Backend {
    Cpu,
    Gpu,
    Auto,
}

/// Resolve `auto`; returns the backend that will run.
pub fn resolve(b: Backend, quiet: bool) -> Result<Backend> {
    match b {
        Backend::Cpu => Ok(Backend::Cpu),
        Backend::Gpu => bail!("the GPU backend is not available in this build yet (use --backend cpu or auto)"),
        Backend::Auto => {
            if !quiet {
                eprintln!("backend auto: no GPU backend in this build; using the CPU renderer");
            }
            Ok(Backend::Cpu)
        }
    }
}
