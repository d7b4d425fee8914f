//! `#[repr(C)]` Pod twins of the WGSL structs in `shaders/lib/types.wgsl`. `FIELDS` lists each struct's members
//! with their Rust offsets; `tests/gpu_layout.rs` compares them with naga's layout of the WGSL.
use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    pub base_color: [f32; 3],
    pub texture: u32,
    pub emission: [f32; 3],
    pub metallic: f32,
    pub roughness: f32,
    pub ior: f32,
    pub _pad0: u32,
    pub _pad1: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTexture {
    pub offset: u32,
    pub width: u32,
    pub height: u32,
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub kind: u32,
    pub index: u32,
    pub cdf: f32,
    pub pmf: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPunctual {
    /// a sun's direction of travel, a point's or spot's position
    pub v: [f32; 3],
    /// a spot's cone, `scene::SpotCone` (a point light: −2, 1 and a zero axis, a falloff of exactly 1)
    pub cos_outer: f32,
    pub c: [f32; 3],
    pub scale: f32,
    pub axis: [f32; 3],
    pub _pad0: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSceneInfo {
    pub environment: [f32; 3],
    pub n_lights: u32,
    pub scene_radius: f32,
    pub n_suns: u32,
    pub env_light: u32,
    pub n_tris: u32,
    /// `Lights::area_bound`: the emissive triangles' bounding sphere (radius < 0: none)
    pub area_center: [f32; 3],
    pub area_radius: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCamera {
    pub position: [f32; 3],
    pub tan_half_fov: f32,
    pub right: [f32; 3],
    pub width: u32,
    pub up: [f32; 3],
    pub height: u32,
    pub forward: [f32; 3],
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPtParams {
    pub seed: u32,
    pub max_diffuse_bounces: u32,
    pub max_depth: u32,
    pub rr_start: u32,
    pub sample_begin: u32,
    pub sample_count: u32,
    /// light samples at a cached vertex (ic::primary::FinalCache::light_samples)
    pub light_samples: u32,
    /// 1: camera samples reuse the pixel's ic/primary interpolation
    pub primary: u32,
    /// 1: a camera path's or a record's first vertex from rng::qmc (PtParams::stratified)
    pub stratified: u32,
    /// 1: the IC final render's last path vertices lit by NEE alone (`PtContext::final_nee_only_last`)
    pub nee_only_last: u32,
    /// diffuse bounces path traced before the cache is read (`IcParams::gather`); in `ic/evaluate`, the records'
    /// hemisphere paths start this many bounces deeper
    pub gather: u32,
    pub _pad2: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuRay {
    pub origin: [f32; 3],
    pub tmin: f32,
    pub dir: [f32; 3],
    pub tmax: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuHit {
    pub t: f32,
    pub prim: u32,
    pub occluded: u32,
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCacheInfo {
    pub origin: [f32; 3],
    pub size: f32,
    pub kappa: f32,
    pub min_weight: f32,
    /// bit 0: rotational gradient, bit 1: translational extrapolation too (`cache::gradient_flags`)
    pub gradients: u32,
    pub enabled: u32,
    /// the records hold the environment's light (`IcParams::cache_environment`)
    pub environment: u32,
    /// s of the translational extrapolation (`IcParams::translational_scale`)
    pub translational_scale: f32,
    pub _pad1: u32,
    pub _pad2: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuEvalParams {
    pub seed: u32,
    pub first_id: u32,
    pub ray_base: u32,
    pub half: u32,
    pub n_active: u32,
    pub count_first_emission: u32,
    pub tmin0: f32,
    pub eps_d: f32,
    pub k_begin: u32,
    pub k_count: u32,
    /// rays per record this round (both sets), for `converge`
    pub round_rays: u32,
    /// the odd/even error below which a record leaves the active list
    pub accuracy: f32,
    /// chunks per record this round: chunk c traces the rays of cells [c, c + 1) · NCELL / n_chunks
    pub n_chunks: u32,
    /// the per-ray luminance floor of the error test (`ic::evaluate::error_floor`)
    pub error_floor: f32,
    /// `converge`: 1 adds the round's partials, 0 only judges (the first round, once the floor is known)
    pub add_partials: u32,
    /// count the environment where a hemisphere ray misses (`PathStart::count_first_environment`)
    pub count_first_env: u32,
    /// 1: `main` writes each ray's first hit for `ic/reuse` (`IcParams::reuse_group` > 1)
    pub keep_paths: u32,
}

/// `GpuReuseSample::kind` (the shaders' REUSE_* constants: here, below the prelude that writes them).
pub mod reuse_kind {
    /// a path with zero radiance: no record counts it
    pub const NONE: u32 = 0;
    pub const OWN: u32 = 1;
    pub const POINT: u32 = 2;
    pub const SKY: u32 = 3;
}

/// One hemisphere path as `ic/reuse` sees it (`reference::ic::reuse::ReuseSample`; `kind` one of
/// `reuse_kind`): `x` the Lambertian first hit (POINT) or the ray's world direction (SKY).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuReuseSample {
    pub x: [f32; 3],
    pub kind: u32,
    pub ng: [f32; 3],
    pub _pad0: u32,
    pub ns: [f32; 3],
    pub _pad1: u32,
    pub l: [f32; 3],
    pub _pad2: u32,
}

/// One `ic/reuse.wgsl` dispatch's parameters.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuReuseParams {
    pub n_records: u32,
    /// sample slots per active record in this round
    pub round_rays: u32,
    /// active records (rows) this round
    pub n_active: u32,
    /// `connect`: the first group position of this dispatch; `gather`: the one whose samples it adds
    pub member: u32,
    /// `connect`: group positions [member, member + m_count)
    pub m_count: u32,
    /// `gather`: slots [rid_begin, rid_begin + rid_count) of each row
    pub rid_begin: u32,
    pub rid_count: u32,
    /// the shadow rays' tmin
    pub tmin: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuEvalAcc {
    pub s0: [f32; 3],
    pub hmd_n: u32,
    pub s1: [f32; 3],
    pub hmd_inv: f32,
    pub rot0: [f32; 3],
    /// rays traced so far
    pub n: u32,
    pub rot1: [f32; 3],
    /// the odd/even error after the last round
    pub error: f32,
    pub rot2: [f32; 3],
    /// 1 while active
    pub live: u32,
    /// Σ luminance(L)² (`ic::evaluate::mean_rel_error`)
    pub s2: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// The world-space stage's parameters (`ic/world.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuWorldInfo {
    pub lo: [f32; 3],
    pub inv: f32,
    pub seed: u32,
    pub pass_index: u32,
    pub n_paths: u32,
    pub max_depth: u32,
    pub cluster_px: f32,
    pub cos_max: f32,
    pub per_cluster: u32,
    pub max_cluster: u32,
    /// the eye paths take this many diffuse bounces before the lookup (`IcParams::gather`)
    pub gather: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// One dispatch's share of a multi-dispatch stage (radix sort passes, scans, pointer-jumping rounds).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuStep {
    pub n: u32,
    pub shift: u32,
    pub nblocks: u32,
    pub m: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuDiscParams {
    pub w: u32,
    pub h: u32,
    pub w2: u32,
    pub h2: u32,
    pub levels: u32,
    pub k: f32,
    pub density: f32,
    pub seed: u32,
    pub pass_index: u32,
    /// the irradiance map's brightness weighting (b, Ē): `discontinuity::brightness_weight`
    pub brightness: f32,
    pub e_ref: f32,
    pub _pad2: u32,
}

/// One twin's layout: (WGSL struct name, size, [(member, offset)]).
pub type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

/// The layout of every twin.
pub fn fields() -> Vec<Layout> {
    use irrcache_reference::gbuffer::GPixel;
    use irrcache_reference::ic::{octree::OctNode, primary::PrimaryIrradiance, world::Candidate, IcRecord};
    use irrcache_reference::surface::TriShading;
    use obvhs::bvh2::node::Bvh2Node;
    macro_rules! t {
        ($wgsl:literal, $ty:ty, [$($f:ident => $name:literal),*]) => {
            ($wgsl, size_of::<$ty>(), vec![$(($name, offset_of!($ty, $f))),*])
        };
    }
    vec![
        // Bvh2Node's Aabb is two Vec3A (16 bytes each): min_ / max_ are vec4 in WGSL
        (
            "Bvh2Node",
            size_of::<Bvh2Node>(),
            vec![
                ("min_", offset_of!(Bvh2Node, aabb)),
                ("max_", offset_of!(Bvh2Node, aabb) + 16),
                ("prim_count", offset_of!(Bvh2Node, prim_count)),
                ("first_index", offset_of!(Bvh2Node, first_index)),
                ("meta1", offset_of!(Bvh2Node, meta1)),
                ("meta2", offset_of!(Bvh2Node, meta2)),
            ],
        ),
        t!("TriShading", TriShading, [p0 => "p0", material => "material", e1 => "e1", _pad0 => "_pad0", e2 => "e2", _pad1 => "_pad1", n => "n", uv => "uv", color => "color"]),
        t!("Material", GpuMaterial, [base_color => "base_color", texture => "texture", emission => "emission", metallic => "metallic", roughness => "roughness", ior => "ior", _pad0 => "_pad0", _pad1 => "_pad1"]),
        t!("TexInfo", GpuTexture, [offset => "offset", width => "width", height => "height", _pad => "_pad"]),
        t!("LightRef", GpuLight, [kind => "kind", index => "index", cdf => "cdf", pmf => "pmf"]),
        t!("Punctual", GpuPunctual, [v => "v", cos_outer => "cos_outer", c => "c", scale => "scale", axis => "axis", _pad0 => "_pad0"]),
        t!("SceneInfo", GpuSceneInfo, [environment => "environment", n_lights => "n_lights", scene_radius => "scene_radius", n_suns => "n_suns", env_light => "env_light", n_tris => "n_tris", area_center => "area_center", area_radius => "area_radius"]),
        t!("Camera", GpuCamera, [position => "position", tan_half_fov => "tan_half_fov", right => "right", width => "width", up => "up", height => "height", forward => "forward", _pad => "_pad"]),
        t!("PtParams", GpuPtParams, [seed => "seed", max_diffuse_bounces => "max_diffuse_bounces", max_depth => "max_depth", rr_start => "rr_start", sample_begin => "sample_begin", sample_count => "sample_count", light_samples => "light_samples", primary => "primary", stratified => "stratified", nee_only_last => "nee_only_last", gather => "gather", _pad2 => "_pad2"]),
        t!("RayIn", GpuRay, [origin => "origin", tmin => "tmin", dir => "dir", tmax => "tmax"]),
        t!("HitOut", GpuHit, [t => "t", prim => "prim", occluded => "occluded", _pad => "_pad"]),
        t!("IcRecord", IcRecord, [pos => "pos", radius => "radius", normal => "normal", r_unclamped => "r_unclamped", e => "e", r_min => "r_min", grad_t => "grad_t", grad_r => "grad_r", r_max => "r_max", samples => "samples", hmd => "hmd", error => "error"]),
        t!("OctNode", OctNode, [child_base => "child_base", rec_begin => "rec_begin", rec_count => "rec_count", _pad => "_pad"]),
        t!("CacheInfo", GpuCacheInfo, [origin => "origin", size => "size", kappa => "kappa", min_weight => "min_weight", gradients => "gradients", enabled => "enabled", environment => "environment", translational_scale => "translational_scale", _pad1 => "_pad1", _pad2 => "_pad2"]),
        t!("EvalParams", GpuEvalParams, [seed => "seed", first_id => "first_id", ray_base => "ray_base", half => "half", n_active => "n_active", count_first_emission => "count_first_emission", tmin0 => "tmin0", eps_d => "eps_d", k_begin => "k_begin", k_count => "k_count", round_rays => "round_rays", accuracy => "accuracy", n_chunks => "n_chunks", error_floor => "error_floor", add_partials => "add_partials", count_first_env => "count_first_env", keep_paths => "keep_paths"]),
        t!("ReuseSample", GpuReuseSample, [x => "x", kind => "kind", ng => "ng", _pad0 => "_pad0", ns => "ns", _pad1 => "_pad1", l => "l", _pad2 => "_pad2"]),
        t!("ReuseParams", GpuReuseParams, [n_records => "n_records", round_rays => "round_rays", n_active => "n_active", member => "member", m_count => "m_count", rid_begin => "rid_begin", rid_count => "rid_count", tmin => "tmin"]),
        t!("EvalAcc", GpuEvalAcc, [s0 => "s0", hmd_n => "hmd_n", s1 => "s1", hmd_inv => "hmd_inv", rot0 => "rot0", n => "n", rot1 => "rot1", error => "error", rot2 => "rot2", live => "live", s2 => "s2", _pad0 => "_pad0", _pad1 => "_pad1", _pad2 => "_pad2"]),
        t!("DiscParams", GpuDiscParams, [w => "w", h => "h", w2 => "w2", h2 => "h2", levels => "levels", k => "k", density => "density", seed => "seed", pass_index => "pass_index", brightness => "brightness", e_ref => "e_ref", _pad2 => "_pad2"]),
        t!("Candidate", Candidate, [pos => "pos", footprint => "footprint", normal => "normal", key => "key"]),
        t!("WorldInfo", GpuWorldInfo, [lo => "lo", inv => "inv", seed => "seed", pass_index => "pass_index", n_paths => "n_paths", max_depth => "max_depth", cluster_px => "cluster_px", cos_max => "cos_max", per_cluster => "per_cluster", max_cluster => "max_cluster", gather => "gather", _pad0 => "_pad0", _pad1 => "_pad1", _pad2 => "_pad2"]),
        t!("Step", GpuStep, [n => "n", shift => "shift", nblocks => "nblocks", m => "m"]),
        t!("PrimaryIrradiance", PrimaryIrradiance, [pos => "pos", prim => "prim", normal => "normal", footprint => "footprint", e => "e", valid => "valid", grad => "grad"]),
        t!("GPixel", GPixel, [pos => "pos", footprint => "footprint", normal => "normal", material => "material", depth => "depth", prim => "prim", _pad => "_pad"]),
    ]
}
