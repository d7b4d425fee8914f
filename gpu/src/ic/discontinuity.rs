//! Stages `ic/discontinuity` (geometry and irradiance pyramids, blend) and `ic/dither` on the GPU
//! (`shaders/ic/discontinuity.wgsl`).
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::storage;
use crate::types::*;
use irrcache_reference::gbuffer::GBuffer;
use irrcache_reference::stage::Stage;

/// Stages `ic/discontinuity` (geometry pyramid and blend) and `ic/dither` on the GPU, from a G-buffer: returns the
/// pyramid, the blended map and the selection mask before eligibility (the CPU's `dither` applies `eligible`).
pub fn ic_geometry_dither(
    ctx: &GpuContext,
    g: &GBuffer,
    disc: &irrcache_reference::ic::discontinuity::DiscParams,
    dither: &irrcache_reference::ic::dither::DitherParams,
    seed: u32,
    pass: u32,
) -> Result<
    (irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>),
    GpuError,
> {
    let pos: Vec<[f32; 4]> = g
        .pixels
        .iter()
        .map(|p| {
            let v = p.p();
            [v.x, v.y, v.z, if p.hit() { 1.0 } else { 0.0 }]
        })
        .collect();
    let nrm: Vec<[f32; 4]> = g
        .pixels
        .iter()
        .map(|p| {
            let v = p.n();
            [v.x, v.y, v.z, p.footprint]
        })
        .collect();
    let input = PyramidInput {
        width: g.width,
        height: g.height,
        pos: &pos,
        nrm: &nrm,
        map_fn: "geometry",
        k: disc.k,
        brightness: (0.0, 0.0),
        levels: disc.levels,
    };
    pyramid_dither(ctx, &input, dither, seed, pass)
}

/// The same for the screen-space passes: the irradiance discontinuity of the cache's interpolated luminance `e`
/// (with `covered`: the lookup hit, `visible`: a Lambertian hit), then dithering.
pub fn ic_irradiance_dither(
    ctx: &GpuContext,
    img: &irrcache_reference::ic::IrradianceImage,
    disc: &irrcache_reference::ic::discontinuity::DiscParams,
    dither: &irrcache_reference::ic::dither::DitherParams,
    key: irrcache_reference::ic::PassKey,
) -> Result<
    (irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>),
    GpuError,
> {
    let pos: Vec<[f32; 4]> =
        img.e.iter().zip(img.visible).map(|(&v, &ok)| [v, 0.0, 0.0, if ok { 1.0 } else { 0.0 }]).collect();
    let nrm: Vec<[f32; 4]> =
        img.covered.iter().zip(img.visible).map(|(&c, &v)| [if v && !c { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0]).collect();
    let input = PyramidInput {
        width: img.width,
        height: img.height,
        pos: &pos,
        nrm: &nrm,
        map_fn: "irradiance",
        k: disc.irr_gain,
        brightness: (img.brightness, img.e_ref),
        levels: disc.levels,
    };
    pyramid_dither(ctx, &input, dither, key.seed, key.pass)
}

/// One discontinuity map's inputs at full resolution, from which `pyramid_dither` builds its pyramid.
struct PyramidInput<'a> {
    width: u32,
    height: u32,
    /// per pixel: the position and hit flag (geometry), or the luminance and visibility (irradiance)
    pos: &'a [[f32; 4]],
    /// per pixel: the normal and footprint (geometry), or 1 where a visible pixel's lookup missed (irradiance)
    nrm: &'a [[f32; 4]],
    /// the entry point that computes a level's map: `geometry` or `irradiance`
    map_fn: &'a str,
    /// the map's gain (`DiscParams::k` or `irr_gain`)
    k: f32,
    /// (b, Ē) of the irradiance map's brightness weighting
    brightness: (f32, f32),
    /// pyramid levels (`DiscParams::levels`)
    levels: u32,
}

fn pyramid_dither(
    ctx: &GpuContext,
    input: &PyramidInput,
    dither: &irrcache_reference::ic::dither::DitherParams,
    seed: u32,
    pass: u32,
) -> Result<
    (irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>),
    GpuError,
> {
    use irrcache_reference::ic::discontinuity::{Map, Pyramid};
    let PyramidInput { width, height, pos, nrm, map_fn, k, brightness, levels } = *input;
    let entry = "ic/discontinuity.wgsl";
    let (pd, pg, pb, pdi) = (
        ctx.pipeline(entry, "down")?,
        ctx.pipeline(entry, map_fn)?,
        ctx.pipeline(entry, "blend")?,
        ctx.pipeline(entry, "dither")?,
    );
    let levels = levels.max(1);
    // level sizes and offsets into one map buffer
    let mut info: Vec<[u32; 4]> = Vec::new();
    let (mut w, mut h, mut off) = (width, height, 0u32);
    for l in 0..levels {
        let t = dither.thresholds.get(l as usize).copied().unwrap_or(f32::INFINITY);
        info.push([off, w, h, t.to_bits()]);
        off += w * h;
        w = w.div_ceil(2);
        h = h.div_ceil(2);
    }
    let total = off as usize;
    let n0 = (width * height) as usize;
    let mut cur_p = storage(ctx, "positions", pos, rw())?;
    let mut cur_n = storage(ctx, "normals", nrm, rw())?;
    let maps = storage(ctx, "maps", &vec![0f32; total], rw())?;
    let info_b = storage(ctx, "levels", &info, rw())?;
    let out_u = storage(ctx, "mask", &vec![0u32; n0], rw())?;
    let out_f = storage(ctx, "blended", &vec![0f32; n0], rw())?;
    let params = |w: u32, h: u32, w2: u32, h2: u32, pi: u32| GpuDiscParams {
        w,
        h,
        w2,
        h2,
        levels,
        k,
        density: dither.density,
        seed,
        pass_index: pi,
        brightness: brightness.0,
        e_ref: brightness.1,
        ..Default::default()
    };
    for l in 0..levels {
        let [_, w, h, _] = info[l as usize];
        let pb_ = storage(ctx, "disc params", &[params(w, h, 0, 0, l)], rw())?;
        let (np, nn) =
            (storage(ctx, "positions", &[[0f32; 4]; 1], rw())?, storage(ctx, "normals", &[[0f32; 4]; 1], rw())?);
        let bg = ctx.bind(&pg, STAGE, &[&pb_, &cur_p, &cur_n, &np, &nn, &maps, &info_b, &out_u, &out_f])?;
        ctx.dispatch(&pg, &[&ctx.empty_group, &bg], (w.div_ceil(8), h.div_ceil(8), 1), Stage::Discontinuity.id())?;
        if l + 1 < levels {
            let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
            let np = storage(ctx, "positions", &vec![[0f32; 4]; (w2 * h2) as usize], rw())?;
            let nn = storage(ctx, "normals", &vec![[0f32; 4]; (w2 * h2) as usize], rw())?;
            let pb2 = storage(ctx, "disc params", &[params(w, h, w2, h2, l)], rw())?;
            let bg = ctx.bind(&pd, STAGE, &[&pb2, &cur_p, &cur_n, &np, &nn, &maps, &info_b, &out_u, &out_f])?;
            ctx.dispatch(
                &pd,
                &[&ctx.empty_group, &bg],
                (w2.div_ceil(8), h2.div_ceil(8), 1),
                Stage::Discontinuity.id(),
            )?;
            cur_p = np;
            cur_n = nn;
        }
    }
    let pfull = storage(ctx, "disc params", &[params(width, height, 0, 0, pass)], rw())?;
    let (d3, d4) = (storage(ctx, "unused", &[[0f32; 4]], rw())?, storage(ctx, "unused", &[[0f32; 4]], rw())?);
    let bg = ctx.bind(&pb, STAGE, &[&pfull, &cur_p, &cur_n, &d3, &d4, &maps, &info_b, &out_u, &out_f])?;
    let wg = (width.div_ceil(8), height.div_ceil(8), 1);
    ctx.dispatch(&pb, &[&ctx.empty_group, &bg], wg, Stage::Discontinuity.id())?;
    let bg = ctx.bind(&pdi, STAGE, &[&pfull, &cur_p, &cur_n, &d3, &d4, &maps, &info_b, &out_u, &out_f])?;
    ctx.dispatch(&pdi, &[&ctx.empty_group, &bg], wg, Stage::Dither.id())?;
    let all: Vec<f32> = ctx.read(&maps, total)?;
    let pyr = Pyramid {
        levels: info
            .iter()
            .map(|i| Map {
                width: i[1],
                height: i[2],
                data: all[i[0] as usize..(i[0] + i[1] * i[2]) as usize].to_vec(),
            })
            .collect(),
    };
    let blended = Map { width, height, data: ctx.read(&out_f, n0)? };
    let mask: Vec<u32> = ctx.read(&out_u, n0)?;
    Ok((pyr, blended, mask.into_iter().map(|m| m != 0).collect()))
}
