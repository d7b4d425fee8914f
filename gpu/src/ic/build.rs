//! The GPU backend of `Create_IC` (`irrcache_reference::ic::backend::IcBackend`): the G-buffer, discontinuity +
//! dithering, the screen-space interpolation, the world-space stage and the record evaluation run as wgpu
//! pipelines; insertion stays on the CPU (the build loop in `irrcache_reference::ic::build`). A GPU error ends
//! the build with that error, named by stage: no stage falls back to the CPU mid-build. The cache stays on the
//! device through the build (`GpuCache::sync` writes what each insertion changed, not the whole cache per stage).
//!
//! The G-buffer's primary rays are traced on the GPU (`crate::gbuffer`); the pixels are then evaluated from the
//! hit triangles by the CPU's rule (`gbuffer::from_hits`: the distance to the hit triangle's plane). The GPU's own
//! pixels agree with the CPU's to 1e-4, but the build's thresholds turn such differences into other record sets
//! (the stability suite's GPU-vs-CPU images fell from 73-89 dB to 41-57 dB with them), and from the same
//! triangles both builds start from the same G-buffer.
use crate::cache::GpuCache;
use crate::context::GpuContext;
use crate::error::GpuError;
use crate::gbuffer::gbuffer;
use crate::ic::discontinuity::{ic_geometry_dither, ic_irradiance_dither};
use crate::ic::evaluate::{ic_evaluate, EvalInput};
use crate::ic::interpolate::ic_lookups;
use crate::ic::world::World;
use crate::scene::GpuScene;
use glam::Vec3;
use irrcache_reference::gbuffer::GBuffer;
use irrcache_reference::ic::backend::{IcBackend, Selection, StageError, StageResult};
use irrcache_reference::ic::cache::IrradianceCache;
use irrcache_reference::ic::discontinuity::DiscParams;
use irrcache_reference::ic::dither::DitherParams;
use irrcache_reference::ic::evaluate::{Content, EvalStats};
use irrcache_reference::ic::world::{WorldOutput, WorldParams};
use irrcache_reference::ic::{IcParams, IcRecord, IrradianceImage, PassKey, View};
use irrcache_reference::sampling::luminance;
use irrcache_reference::scene::Camera;
use irrcache_reference::stage::Stage;
use std::sync::Mutex;
use std::time::Instant;

pub struct GpuBackend<'a> {
    pub ctx: &'a GpuContext,
    /// the CPU side of the scene: the G-buffer's caster
    pub cpu: &'a irrcache_reference::pt::PtContext<'a>,
    pub scene: &'a GpuScene,
    /// the cache on the device through the build, brought up to date (`GpuCache::sync`: what insertion changed)
    /// before each stage that reads it
    resident: Mutex<Option<GpuCache>>,
    /// bytes written to the device cache by each sync, in order (uploads and deltas)
    pub cache_writes: Mutex<Vec<u64>>,
}

impl<'a> GpuBackend<'a> {
    pub fn new(
        ctx: &'a GpuContext,
        cpu: &'a irrcache_reference::pt::PtContext<'a>,
        scene: &'a GpuScene,
    ) -> GpuBackend<'a> {
        GpuBackend { ctx, cpu, scene, resident: Mutex::new(None), cache_writes: Mutex::new(vec![]) }
    }

    /// Run `f` with the resident cache brought to `cache`.
    fn with_cache<T>(
        &self,
        cache: &IrradianceCache,
        stage: Stage,
        f: impl FnOnce(&GpuCache) -> Result<T, GpuError>,
    ) -> StageResult<T> {
        let mut r = self.resident.lock().unwrap_or_else(|e| e.into_inner());
        let bytes = match r.as_mut() {
            Some(gc) => gc.sync(self.ctx, cache).map_err(fail(stage, "cache sync"))?.bytes,
            None => {
                let gc = GpuCache::upload(self.ctx, Some(cache)).map_err(fail(stage, "cache upload"))?;
                let b = gc.bytes_written;
                *r = Some(gc);
                b
            }
        };
        self.cache_writes.lock().unwrap_or_else(|e| e.into_inner()).push(bytes);
        f(r.as_ref().expect("set above")).map_err(fail(stage, ""))
    }
}

fn fail(stage: Stage, what: &'static str) -> impl Fn(GpuError) -> StageError {
    move |e| StageError {
        backend: "gpu",
        stage,
        msg: if what.is_empty() { e.to_string() } else { format!("{what}: {e}") },
    }
}

/// The mask restricted to the eligible pixels, as the CPU's `dither` returns it (ascending indices).
fn selected(mask: &[bool], eligible: &[bool]) -> Vec<u32> {
    mask.iter().zip(eligible).enumerate().filter(|(_, (m, e))| **m && **e).map(|(i, _)| i as u32).collect()
}

impl IcBackend for GpuBackend<'_> {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn gbuffer(&self, cam: &Camera, w: u32, h: u32) -> StageResult<GBuffer> {
        // the GPU traces; the pixels come from its hits by the CPU's rule (`gbuffer::from_hits`), so both builds
        // see the same G-buffer wherever the two casters find the same triangle
        let (g, _) = gbuffer(self.ctx, self.scene, cam, w, h).map_err(fail(Stage::Gbuffer, ""))?;
        let hits: Vec<(u32, f32)> = g.pixels.iter().map(|p| (p.prim, p.depth)).collect();
        Ok(irrcache_reference::gbuffer::from_hits(self.cpu.scene, cam, w, h, &hits))
    }

    fn geometry_dither(
        &self,
        g: &GBuffer,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        seed: u32,
    ) -> StageResult<Selection> {
        let (pyr, b, mask) =
            ic_geometry_dither(self.ctx, g, disc, dp, seed, 0).map_err(fail(Stage::Dither, "geometry"))?;
        Ok((pyr, b, selected(&mask, eligible)))
    }

    fn irradiance_dither(
        &self,
        img: &IrradianceImage,
        disc: &DiscParams,
        dp: &DitherParams,
        eligible: &[bool],
        key: PassKey,
    ) -> StageResult<Selection> {
        let (pyr, b, mask) =
            ic_irradiance_dither(self.ctx, img, disc, dp, key).map_err(fail(Stage::Dither, "irradiance"))?;
        Ok((pyr, b, selected(&mask, eligible)))
    }

    /// The current cache uploaded, one GPU lookup per visible pixel.
    fn interpolate_image(
        &self,
        cache: &IrradianceCache,
        g: &GBuffer,
        visible: &[bool],
    ) -> StageResult<Vec<(f32, bool)>> {
        let idx: Vec<usize> = (0..g.pixels.len()).filter(|&i| visible[i]).collect();
        let q: Vec<(Vec3, Vec3)> = idx.iter().map(|&i| (g.pixels[i].p(), g.pixels[i].n())).collect();
        let (res, _) = self.with_cache(cache, Stage::Interpolate, |gc| ic_lookups(self.ctx, gc, &q, 1))?;
        let mut out = vec![(0.0, false); g.pixels.len()];
        for (&i, v) in idx.iter().zip(&res) {
            out[i] = (luminance(Vec3::new(v[0], v[1], v[2])), v[3] >= cache.params.min_weight);
        }
        Ok(out)
    }

    /// Candidates, Z-curve sort, clusters and distinct normals (`ic/world.rs`).
    fn world(&self, cache: &IrradianceCache, view: View, wp: &WorldParams, key: PassKey) -> StageResult<WorldOutput> {
        let (chosen, st) = self.with_cache(cache, Stage::World, |gc| {
            World::new(self.ctx, Some(self.scene), Some(gc))?.run_pass(
                view,
                wp,
                self.cpu.params.max_depth,
                cache.params.gather,
                key,
            )
        })?;
        Ok(WorldOutput { chosen, candidates: st.candidates, clusters: st.clusters })
    }

    fn evaluate(
        &self,
        records: &mut [IcRecord],
        first_id: u32,
        params: &IcParams,
        floor: Option<f64>,
    ) -> StageResult<EvalStats> {
        let t = Instant::now();
        let input = EvalInput {
            first_id,
            params,
            pt: &self.cpu.params,
            scene_radius: self.cpu.lights.scene_radius,
            content: Content::Indirect,
            floor,
        };
        let st = ic_evaluate(self.ctx, self.scene, records, &input).map_err(fail(Stage::Evaluate, ""))?;
        Ok(EvalStats {
            records: st.records,
            rays_hemisphere: st.rays_hemisphere,
            seconds: t.elapsed().as_secs_f64(),
            mean_samples_per_record: st.rays_hemisphere as f64 / st.records.max(1) as f64,
            floor: st.floor,
            reuse: st.reuse,
            ..Default::default()
        })
    }
}
