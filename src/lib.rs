//! irrcache: the command line's library front — backend selection, render/compare/bench drivers, reports.
//! The renderers themselves live in `irrcache-reference` (CPU) and `irrcache-gpu` (wgpu).
// `!(x > 0.0)` is how this code says "not a positive number, NaN included": deliberate, not a slip
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// Standard output that ends quietly when the reader has gone (`irrcache compare … | head`).
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write;
        writeln!(std::io::stdout().lock(), $($t)*).map_err(anyhow::Error::from)?
    }};
}

pub mod audit;
pub mod backend;
pub mod bench;
pub mod cli;
pub mod denoise;
pub mod machine;
pub mod merge;
pub mod pipeline;
pub mod progress;
pub mod render;
pub mod report;
pub mod research;

pub use irrcache_reference as reference;
