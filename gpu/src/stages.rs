//! The GPU stages under one name, each a function from plain data to plain data (upload, dispatch, read back), so
//! a test can feed one stage the CPU's input and compare its output with the CPU stage's. Each lives in the module
//! named after its stage (`raycast`, `gbuffer`, `pt`, `rng`, `ic::{primary, cache, evaluate, reuse,
//! interpolate, discontinuity}`; device plumbing in `dispatch`); this module re-exports them for other crates,
//! which want one path. The crate's own modules import from the defining module, so nothing inside leans on it.
pub use crate::cache::*;
pub use crate::dispatch::*;
pub use crate::gbuffer::*;
pub use crate::ic::discontinuity::*;
pub use crate::ic::evaluate::*;
pub use crate::ic::interpolate::*;
pub use crate::ic::primary::*;
pub use crate::ic::reuse::*;
pub use crate::pt::*;
pub use crate::raycast::*;
pub use crate::rng::*;
