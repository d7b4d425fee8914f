//! irrcache: the command line's library front — backend selection, render/compare/bench drivers, reports.
//! The renderers themselves live in `irrcache-reference` (CPU) and `irrcache-gpu` (wgpu).
pub mod audit;
pub mod backend;
pub mod bench;
pub mod charts;
pub mod cli;
pub mod denoise;
pub mod machine;
pub mod merge;
pub mod pipeline;
pub mod progress;
pub mod render;
pub mod report;

pub use irrcache_reference as reference;
