//! Stage `pt`: the reference path tracer (the oracle every later claim is measured against).
//!
//! Unidirectional path tracing with next-event estimation (area lights by power then by area, suns, point lights,
//! the constant environment) combined with BSDF sampling by the power heuristic, Russian roulette from
//! `rr_start` on. Bounce limits: light reaches the camera after at most the primary hit plus
//! `max_diffuse_bounces` non-delta scattering events (default 2 = Mitsuba's `max_depth` 4 for diffuse scenes);
//! delta (mirror) bounces only count against `max_depth`. Every random number comes from the counter-based
//! stream keyed by (seed, pixel, sample, dimension) with a fixed dimension layout (`rng::dims`), so an image is
//! bit-identical at any thread count, and the GPU twin draws the same numbers.
//!
//! `integrator.rs` traces one path ([`PtContext::trace`]); `render.rs` renders an image of camera paths under a
//! [`Budget`] ([`render`], [`render_window`]).
mod integrator;
mod render;

pub use integrator::{Cached, Counters, Deferred, FinalLookup, FirstHit, PathStart, PtContext, PtParams};
pub use render::{render, render_window, Accum, Budget, Progress, PtStats, RenderOutput, Sums, Window};
