//! The irradiance-cache core (reference/src/ic): k-NN, clamping invariants, the octree against brute force, the
//! interpolation, and record evaluation against closed forms.
//!
//! `clamp` (ic/knn, ic/clamp: k-NN against brute force, validity and neighbour clamping), `interpolate` (ic/octree,
//! ic/interpolate: lookups against brute force, weights, gradients), `evaluate` (ic/evaluate: records against closed
//! forms, rounds, the error floor, gradients against finite differences), `nee` (the last vertex of a record's
//! paths), `cache` (insertion in batches, the translational gradient's fit).
mod cache;
mod clamp;
#[path = "../common/mod.rs"]
mod common;
mod evaluate;
mod interpolate;
mod nee;

use irrcache::reference::{
    accel::{self, CasterKind, Ray},
    glam::Vec3,
    ic::{
        clamp::{directional_neighbours, neighbour_clamp, validity_radius_clamp},
        evaluate::{evaluate, Content},
        interpolate::{interpolate, weight},
        knn::PointSet,
        octree::Octree,
        IcParams, IcRecord, IrradianceCache,
    },
    lights::Lights,
    pt::{PtContext, PtParams},
    rng::Rng,
    sampling::uniform_sphere,
    scene::Scene,
};

/// Random records: a cloud, plus a "wall" of records sharing x = 0 exactly (k-d trees dislike that).
fn random_records(n: u32, seed: u32) -> Vec<IcRecord> {
    (0..n)
        .map(|i| {
            let mut r = Rng::new(seed, i, 0);
            let mut p = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            if i % 3 == 0 {
                p.x = 0.0;
            }
            let nrm = uniform_sphere(r.next_2d());
            let mut rec = IcRecord::new(p, nrm, 0.01, 0.3);
            rec.r_unclamped = 0.02 + 0.2 * r.next_f32();
            rec.radius = rec.r_unclamped.clamp(rec.r_min, rec.r_max);
            rec.e = [1.0, 2.0, 3.0];
            rec
        })
        .collect()
}

fn ctx_parts(s: &Scene) -> (Box<dyn accel::RayCaster>, Lights) {
    (accel::build(s, CasterKind::default_kind()).unwrap(), Lights::new(s))
}
