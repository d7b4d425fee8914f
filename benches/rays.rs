//! `cargo bench`: Mrays/s of Embree vs obvhs (primary and diffuse rays) and PT samples/s, on the Cornell box and,
//! when the shared benchmark scenes are present (../shared/scenes), on Sponza and Sibenik. Criterion reports
//! elements/s = rays/s (or samples/s); compare the two casters' lines within one run.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use irrcache::bench::ray_sets;
use irrcache::reference::{
    accel::{self, CasterKind},
    lights::Lights,
    pt::{self, Budget, PtContext, PtParams},
    scene::Scene,
};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Duration;

fn scenes() -> Vec<(String, Scene)> {
    let mut v = vec![("cornell".to_string(), Scene::cornell_box())];
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes");
    for (name, rel) in [("sponza", "dabrovic-sponza/sponza-notex.glb"), ("sibenik", "sibenik/sibenik-notex.glb")] {
        let p = shared.join(rel);
        if p.exists() {
            match Scene::load(&p) {
                Ok(s) => v.push((name.to_string(), s)),
                Err(e) => eprintln!("skipping {name}: {e}"),
            }
        }
    }
    v
}

fn casters() -> Vec<CasterKind> {
    if cfg!(feature = "embree") {
        vec![CasterKind::Embree, CasterKind::Obvhs]
    } else {
        vec![CasterKind::Obvhs]
    }
}

fn bench_rays(c: &mut Criterion) {
    for (name, scene) in scenes() {
        let cam = scene.camera(None).unwrap();
        let (w, h) = (320, 200);
        let reference = accel::build(&scene, CasterKind::Obvhs).unwrap();
        let (primary, diffuse) = ray_sets(&scene, &cam, w, h, reference.as_ref());
        let mut g = c.benchmark_group(format!("rays/{name}"));
        g.sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500));
        for k in casters() {
            let caster = accel::build(&scene, k).unwrap();
            g.throughput(Throughput::Elements(primary.len() as u64));
            g.bench_function(format!("{}/primary", caster.name()), |b| {
                b.iter(|| primary.par_iter().filter(|r| caster.closest(r).is_some()).count())
            });
            g.throughput(Throughput::Elements(diffuse.len() as u64));
            g.bench_function(format!("{}/diffuse", caster.name()), |b| {
                b.iter(|| diffuse.par_iter().filter(|r| caster.closest(r).is_some()).count())
            });
        }
        g.finish();
        let mut g = c.benchmark_group(format!("pt/{name}"));
        g.sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500));
        let lights = Lights::new(&scene);
        for k in casters() {
            let caster = accel::build(&scene, k).unwrap();
            let ctx = PtContext {
                scene: &scene,
                lights: &lights,
                caster: caster.as_ref(),
                params: PtParams::default(),
                cache: None,
            };
            let (pw, ph) = (160, 100);
            g.throughput(Throughput::Elements((pw * ph) as u64));
            g.bench_function(format!("{}/1spp", caster.name()), |b| {
                b.iter(|| pt::render(&ctx, &cam, pw, ph, Budget::Spp(1), &()).image.data.len())
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench_rays);
criterion_main!(benches);
