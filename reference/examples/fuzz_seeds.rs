//! Writes the fuzz seeds that are not fixtures (README, "Fuzzing"): `cargo run -p irrcache-reference --example
//! fuzz_seeds -- fuzz/corpus`. cache_file/: a real IC cache of the built-in Cornell box (16×16, one pass), whole
//! and without its CRC trailer (the body the target checksums itself); exr_read/: an 8×8 Cornell render as the
//! renderer writes it, and the same pixels in every compression the exr crate writes, as f32 and f16, scan lines
//! and tiles, so the fuzzer starts inside each decompressor.
use irrcache_reference::ic::View;
use irrcache_reference::{
    accel::{self, CasterKind},
    ic::build::{create_ic, BuildParams},
    lights::Lights,
    pt::{self, Budget, PtContext, PtParams},
    scene::Scene,
};
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).expect("usage: fuzz_seeds OUT_DIR (fuzz/corpus)"));
    let s = Scene::cornell_box();
    let c = accel::build(&s, CasterKind::Obvhs).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let ctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };

    let dir = out.join("cache_file");
    std::fs::create_dir_all(&dir).unwrap();
    let (cache, _, _) =
        create_ic(&ctx, View::new(&cam, 16, 16), &BuildParams { max_passes: 1, ..Default::default() }, None, &());
    let b = irrcache_reference::ic::file::to_bytes(&cache, s.hash);
    std::fs::write(dir.join("seed-cornell-16.icache"), &b).unwrap();
    std::fs::write(dir.join("seed-cornell-16-body"), &b[..b.len() - 4]).unwrap();
    println!("cache: {} records, {} bytes", cache.records.len(), b.len());

    let dir = out.join("exr_read");
    std::fs::create_dir_all(&dir).unwrap();
    let img = pt::render(&ctx, &cam, 8, 8, Budget::Spp(4), &()).image;
    img.write_exr(&dir.join("seed-render-8.exr")).unwrap();
    use exr::prelude::*;
    let px = |p: Vec2<usize>| img.data[p.y() * 8 + p.x()];
    let comps = [
        ("none", Compression::Uncompressed),
        ("rle", Compression::RLE),
        ("zip1", Compression::ZIP1),
        ("zip16", Compression::ZIP16),
        ("piz", Compression::PIZ),
        ("pxr24", Compression::PXR24),
        ("b44", Compression::B44),
        ("b44a", Compression::B44A),
    ];
    for (name, compression) in comps {
        for (bname, blocks) in [("lines", Blocks::ScanLines), ("tiles", Blocks::Tiles(Vec2(4, 4)))] {
            let enc = Encoding { compression, blocks, line_order: LineOrder::Increasing };
            let f32_layer = Layer::new(
                (8, 8),
                LayerAttributes::named("rgb"),
                enc,
                SpecificChannels::rgb(|p: Vec2<usize>| {
                    let v = px(p);
                    (v.x, v.y, v.z)
                }),
            );
            let f16_layer = Layer::new(
                (8, 8),
                LayerAttributes::named("rgba"),
                enc,
                SpecificChannels::rgba(|p: Vec2<usize>| {
                    let v = px(p);
                    (f16::from_f32(v.x), f16::from_f32(v.y), f16::from_f32(v.z), f16::ONE)
                }),
            );
            let p32 = dir.join(format!("seed-{name}-{bname}-f32.exr"));
            let p16 = dir.join(format!("seed-{name}-{bname}-f16.exr"));
            if let Err(e) = Image::from_layer(f32_layer).write().to_file(&p32) {
                println!("{name} {bname} f32: not written ({e})");
            }
            if let Err(e) = Image::from_layer(f16_layer).write().to_file(&p16) {
                println!("{name} {bname} f16: not written ({e})");
            }
        }
    }
}
