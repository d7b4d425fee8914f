//! The scene on the GPU: an obvhs BVH2 (uploaded as its own node bytes; measured simpler and, in WGSL with a short
//! stack, the layout we start from), the packed triangles (`surface::TriShading`), materials, textures, lights —
//! all as Pod twins of `shaders/lib/types.wgsl`, bound as group 0 of every stage.
use crate::context::GpuContext;
use crate::error::GpuError;
use crate::types::*;
use irrcache_reference::lights::{LightRef, Lights};
use irrcache_reference::scene::Scene;
use obvhs::{bvh2::builder::build_bvh2_from_tris, BvhBuildParams};
use std::time::Duration;
use wgpu::util::DeviceExt;

pub struct GpuScene {
    /// group 0 of every pipeline that traces rays (`layout::scene_group`)
    pub bind_group: wgpu::BindGroup,
    pub nodes: usize,
    pub bytes: u64,
    /// `Lights::one_delta_light(no_env)` for no_env = false, true (`Lights::cached_light_samples`)
    pub one_delta_light: [bool; 2],
}

impl GpuScene {
    /// `Lights::cached_light_samples` of the scene this was uploaded from.
    pub fn cached_light_samples(&self, asked: u32, cache_environment: bool) -> u32 {
        irrcache_reference::lights::light_samples_for(self.one_delta_light[cache_environment as usize], asked)
    }
}

/// A storage buffer with at least one element (zero-sized bindings are not allowed).
pub fn storage<T: bytemuck::Pod + Default>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer, GpuError> {
    let one = [T::default()];
    let d: &[T] = if data.is_empty() { &one } else { data };
    let bytes: &[u8] = bytemuck::cast_slice(d);
    ctx.check_size(label, bytes.len() as u64)?;
    Ok(ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage: wgpu::BufferUsages::STORAGE | usage,
    }))
}

pub fn uniform<T: bytemuck::Pod>(ctx: &GpuContext, label: &str, v: &T) -> wgpu::Buffer {
    ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::bytes_of(v),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    })
}

impl GpuScene {
    pub fn upload(ctx: &GpuContext, scene: &Scene) -> Result<GpuScene, GpuError> {
        let tris = irrcache_reference::accel::obvhs::triangles(scene);
        let bvh = build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        // the WGSL traversal's stack holds BVH_STACK far children: a deeper tree would lose subtrees silently
        check_bvh_depth(&bvh.nodes, crate::shaders::BVH_STACK)?;
        let mut nodes = bvh.nodes.clone();
        if nodes.is_empty() {
            nodes.push(Default::default());
        }
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial {
                base_color: m.base_color.to_array(),
                texture: m.base_color_texture.unwrap_or(u32::MAX),
                emission: m.emission.to_array(),
                metallic: m.metallic,
                roughness: m.roughness,
                ior: m.ior,
                ..Default::default()
            })
            .collect();
        let mut texels: Vec<[f32; 4]> = Vec::new();
        let mut texinfo = Vec::new();
        for t in &scene.textures {
            texinfo.push(GpuTexture { offset: texels.len() as u32, width: t.width, height: t.height, _pad: 0 });
            texels.extend(t.texels.iter().map(|c| [c.x, c.y, c.z, 0.0]));
        }
        let lights = Lights::new(scene);
        let glights: Vec<GpuLight> = lights
            .list
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let (kind, index) = match *l {
                    LightRef::Triangle(t) => (0, t),
                    LightRef::Sun(s) => (1, s),
                    LightRef::Point(p) => (2, p),
                    LightRef::Environment => (3, 0),
                };
                GpuLight { kind, index, cdf: lights.cdf[i], pmf: lights.pmf[i] }
            })
            .collect();
        let mut punctual: Vec<GpuPunctual> = scene
            .suns
            .iter()
            .map(|s| GpuPunctual { v: s.direction.to_array(), c: s.irradiance.to_array(), ..Default::default() })
            .collect();
        // a point light as a cone whose falloff is 1 everywhere: one code path in the shader
        punctual.extend(scene.points.iter().map(|p| {
            let (axis, cos_outer, scale) =
                p.spot.map_or(([0.0; 3], -2.0, 1.0), |c| (c.direction.to_array(), c.cos_outer, c.scale));
            GpuPunctual { v: p.position.to_array(), cos_outer, c: p.intensity.to_array(), scale, axis, _pad0: 0 }
        }));
        let info = GpuSceneInfo {
            environment: scene.environment.to_array(),
            n_lights: glights.len() as u32,
            scene_radius: lights.scene_radius,
            n_suns: scene.suns.len() as u32,
            env_light: lights.env_light.unwrap_or(u32::MAX),
            n_tris: scene.triangles.len() as u32,
            area_center: lights.area_bound.map_or([0.0; 3], |b| b.0.to_array()),
            area_radius: lights.area_bound.map_or(-1.0, |b| b.1),
        };
        let u = wgpu::BufferUsages::empty();
        let bufs = [
            storage(ctx, "bvh nodes", &nodes, u)?,
            storage(ctx, "primitive indices", &bvh.primitive_indices, u)?,
            storage(ctx, "triangles", &scene.shading, u)?,
            storage(ctx, "materials", &materials, u)?,
            storage(ctx, "texels", &texels, u)?,
            storage(ctx, "textures", &texinfo, u)?,
            storage(ctx, "lights", &glights, u)?,
            storage(ctx, "triangle lights", &lights.tri_light, u)?,
            storage(ctx, "punctual lights", &punctual, u)?,
        ];
        let ub = uniform(ctx, "scene info", &info);
        let colors = storage(ctx, "triangle vertex colours", &scene.tri_colors, u)?;
        let mut all: Vec<&wgpu::Buffer> = bufs.iter().collect();
        all.push(&ub);
        all.push(&colors);
        let bind_group = ctx.bind_group("scene", crate::layout::scene_group(), &all)?;
        let bytes = bufs.iter().map(|b| b.size()).sum::<u64>() + colors.size();
        Ok(GpuScene {
            bind_group,
            nodes: nodes.len(),
            bytes,
            one_delta_light: [lights.one_delta_light(false), lights.one_delta_light(true)],
        })
    }
}

/// The BVH2's depth: interior nodes on the longest root-to-leaf path (the traversal pushes at most one far child
/// per interior level, so this is the most stack entries a ray needs).
pub fn bvh2_depth(nodes: &[obvhs::bvh2::node::Bvh2Node]) -> usize {
    if nodes.is_empty() {
        return 0;
    }
    let (mut deepest, mut stack) = (0, vec![(0usize, 0usize)]);
    while let Some((i, d)) = stack.pop() {
        let n = &nodes[i];
        if n.prim_count > 0 {
            deepest = deepest.max(d);
        } else {
            let c = n.first_index as usize;
            stack.extend([(c, d + 1), (c + 1, d + 1)]);
        }
    }
    deepest
}

/// Refuse a tree deeper than the traversal's stack, naming both.
pub fn check_bvh_depth(nodes: &[obvhs::bvh2::node::Bvh2Node], stack: u32) -> Result<(), GpuError> {
    let depth = bvh2_depth(nodes);
    if depth > stack as usize {
        return Err(GpuError::BvhTooDeep { depth, limit: stack as usize });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::triangle::Triangle;

    fn tris(n: usize, ratio: f32) -> Vec<Triangle> {
        // small triangles at geometrically shrinking distances from the origin: SAH peels one off per level
        (0..n)
            .map(|k| {
                let x = ratio.powi(k as i32);
                let s = x * 0.01;
                let v = |dx: f32, dy: f32| glam::Vec3A::new(x + dx, dy, 0.0);
                Triangle { v0: v(0.0, 0.0), v1: v(s, 0.0), v2: v(0.0, s) }
            })
            .collect()
    }

    #[test]
    fn the_depth_check_names_a_tree_deeper_than_the_stack() {
        let bvh = build_bvh2_from_tris(&tris(250, 0.75), BvhBuildParams::medium_build(), &mut Duration::default());
        let depth = bvh2_depth(&bvh.nodes);
        assert!(depth > 64, "this scene was built to be deep: depth {depth}");
        let e = check_bvh_depth(&bvh.nodes, crate::shaders::BVH_STACK).unwrap_err().to_string();
        assert!(e.contains(&format!("{depth} levels")) && e.contains("64"), "{e}");
        assert!(check_bvh_depth(&bvh.nodes, depth as u32).is_ok());
        // an ordinary tree passes, and its depth is about log2 of its leaves
        let flat: Vec<Triangle> = (0..1024)
            .map(|k| {
                let (x, y) = ((k % 32) as f32, (k / 32) as f32);
                let v = |dx: f32, dy: f32| glam::Vec3A::new(x + dx, y + dy, 0.0);
                Triangle { v0: v(0.0, 0.0), v1: v(0.5, 0.0), v2: v(0.0, 0.5) }
            })
            .collect();
        let bvh = build_bvh2_from_tris(&flat, BvhBuildParams::medium_build(), &mut Duration::default());
        let d = bvh2_depth(&bvh.nodes);
        assert!((8..=24).contains(&d), "depth {d}");
        assert!(check_bvh_depth(&bvh.nodes, crate::shaders::BVH_STACK).is_ok());
    }
}
