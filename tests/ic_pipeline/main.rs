//! The multipass cache construction and the IC final render (reference/src/ic/build.rs, pt.rs with a cache).
//!
//! `build` (the passes, a failing stage, the pixels a pass re-interpolates, the build scale), `render` (the final
//! render against the converged reference and the path tracer, the sky in the cache, cached glossy mixtures, light
//! samples), `cli` (stats, dump, save and load from the command line).
mod build;
mod cli;
#[path = "../common/mod.rs"]
mod common;
mod render;

use irrcache::reference::ic::View;
use irrcache::reference::{
    accel::{self, CasterKind},
    gbuffer::gbuffer,
    ic::build::{create_ic, BuildParams},
    ic::discontinuity::{blend, geometry_pyramid},
    ic::primary::{final_render, FinalParams},
    image::Image,
    lights::Lights,
    metrics,
    pt::{self, Budget, PtContext, PtParams},
};
use std::process::Command;
