// Shared GPU structs. Every struct here has a #[repr(C)] Pod twin in Rust (gpu/src/types.rs or the reference
// crate); tests/gpu_layout.rs checks member offsets and sizes with naga, no GPU needed.

struct Bvh2Node {          // obvhs::bvh2::node::Bvh2Node, uploaded as its own bytes (Vec3A = vec3 + pad)
    min_: vec4<f32>,
    max_: vec4<f32>,
    prim_count: u32,       // 0: inner node (children at first_index, first_index + 1)
    first_index: u32,
    meta1: u32,
    meta2: u32,
}

struct TriShading {        // reference::surface::TriShading
    p0: vec3<f32>,
    material: u32,
    e1: vec3<f32>,
    _pad0: u32,
    e2: vec3<f32>,
    _pad1: u32,
    n: array<f32, 9>,
    uv: array<f32, 6>,
    color: u32,            // vertex colours: tri_colors[3 color .. 3 color + 3], or NO_COLOR
}

struct Material {          // gpu::types::GpuMaterial
    base_color: vec3<f32>,
    texture: u32,          // 0xffffffff: none
    emission: vec3<f32>,
    metallic: f32,
    roughness: f32,
    ior: f32,
    _pad0: u32,
    _pad1: u32,
}

struct TexInfo {           // gpu::types::GpuTexture
    offset: u32,
    width: u32,
    height: u32,
    _pad: u32,
}

struct LightRef {          // gpu::types::GpuLight
    kind: u32,             // 0 triangle, 1 sun, 2 point, 3 environment
    index: u32,
    cdf: f32,
    pmf: f32,
}

struct Punctual {          // gpu::types::GpuPunctual: suns (direction, irradiance), then points and spots (position, intensity, cone)
    v: vec3<f32>,
    cos_outer: f32,        // scene::SpotCone; a point light: -2, scale 1, axis 0 (a falloff of exactly 1)
    c: vec3<f32>,
    scale: f32,
    axis: vec3<f32>,
    _pad0: u32,
}

struct SceneInfo {         // gpu::types::GpuSceneInfo (uniform)
    environment: vec3<f32>,
    n_lights: u32,
    scene_radius: f32,
    n_suns: u32,
    env_light: u32,        // index into lights, or 0xffffffff
    n_tris: u32,
    area_center: vec3<f32>, // Lights::area_bound: the emissive triangles' bounding sphere
    area_radius: f32,      // < 0: no area light
}

struct Camera {            // gpu::types::GpuCamera (uniform)
    position: vec3<f32>,
    tan_half_fov: f32,
    right: vec3<f32>,
    width: u32,
    up: vec3<f32>,
    height: u32,
    forward: vec3<f32>,
    _pad: u32,
}

struct PtParams {          // gpu::types::GpuPtParams (uniform)
    seed: u32,
    max_diffuse_bounces: u32,
    max_depth: u32,
    rr_start: u32,
    sample_begin: u32,
    sample_count: u32,
    light_samples: u32,
    primary: u32,
    stratified: u32,
    nee_only_last: u32,    // 1: the IC final render's last vertices lit by NEE alone (PtContext::final_nee_only_last)
    gather: u32,           // diffuse bounces path traced before the cache is read (IcParams::gather); ic/evaluate: the
                           // hemisphere paths start this many bounces deeper
    _pad2: u32,
}

struct RayIn {             // gpu::types::GpuRay
    origin: vec3<f32>,
    tmin: f32,
    dir: vec3<f32>,
    tmax: f32,
}

struct HitOut {            // gpu::types::GpuHit
    t: f32,
    prim: u32,             // 0xffffffff: miss
    occluded: u32,
    _pad: u32,
}

struct PrimaryIrradiance { // reference::ic::primary::PrimaryIrradiance
    pos: vec3<f32>,
    prim: u32,
    normal: vec3<f32>,
    footprint: f32,
    e: vec3<f32>,
    valid: u32,
    grad: array<vec4<f32>, 3>,
}

struct GPixel {            // reference::gbuffer::GPixel
    pos: vec3<f32>,
    footprint: f32,
    normal: vec3<f32>,
    material: u32,
    depth: f32,
    prim: u32,
    _pad: vec2<u32>,
}

struct IcRecord {          // reference::ic::record::IcRecord
    pos: vec3<f32>,
    radius: f32,
    normal: vec3<f32>,
    r_unclamped: f32,
    e: vec3<f32>,
    r_min: f32,
    grad_t: array<vec4<f32>, 3>,
    grad_r: array<vec4<f32>, 3>,
    r_max: f32,
    samples: u32,
    hmd: f32,
    error: f32,
}

struct OctNode {           // reference::ic::octree::OctNode
    child_base: u32,       // OCT_LEAF: no children
    rec_begin: u32,
    rec_count: u32,
    _pad: u32,
}

struct CacheInfo {         // gpu::types::GpuCacheInfo (uniform): octree header + interpolation parameters
    origin: vec3<f32>,
    size: f32,
    kappa: f32,
    min_weight: f32,
    gradients: u32,        // bit 0: rotational gradient, bit 1: translational extrapolation too
    enabled: u32,          // 0: no cache (plain path tracing)
    environment: u32,      // 1: the records hold the environment's light (IcParams::cache_environment)
    translational_scale: f32, // s of (p − pᵢ)·s·∇ₜEᵢ (IcParams::translational_scale)
    _pad1: u32,
    _pad2: u32,
}

struct EvalParams {        // gpu::types::GpuEvalParams
    seed: u32,             // the evaluation stream's seed (ic::evaluate::stream_seed)
    first_id: u32,         // global id of record 0 of the batch
    ray_base: u32,         // index of this round's first ray in each record's stream
    half: u32,             // rays per set (two sets per round)
    n_active: u32,
    count_first_emission: u32,
    tmin0: f32,
    eps_d: f32,
    k_begin: u32,          // this dispatch traces rays [k_begin, k_begin + k_count) of each set
    k_count: u32,
    round_rays: u32,       // rays per record this round (both sets)
    accuracy: f32,         // odd/even error below which a record converges
    n_chunks: u32,         // chunks per record: chunk c traces the rays of its NCELL / n_chunks cells
    error_floor: f32,      // per-ray luminance floor of the error test (ic::evaluate::error_floor)
    add_partials: u32,     // converge: 1 adds the round's partials; 0 only judges (the first round, once the floor is known)
    count_first_env: u32,  // count the environment where a hemisphere ray misses (IcParams::cache_environment)
    keep_paths: u32,       // 1: write each ray's first hit to `reuse_samples` for ic/reuse (IcParams::reuse_group > 1)
}

struct EvalAcc {           // gpu::types::GpuEvalAcc: a record's sums (ic::evaluate::Acc)
    s0: vec3<f32>,
    hmd_n: u32,
    s1: vec3<f32>,
    hmd_inv: f32,
    rot0: vec3<f32>,
    n: u32,                // rays traced so far
    rot1: vec3<f32>,
    error: f32,            // odd/even error after the last round
    rot2: vec3<f32>,
    live: u32,             // 1 while active
    s2: f32,               // Σ luminance(L)² (ic::evaluate::mean_rel_error)
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct ReuseSample {       // gpu::types::GpuReuseSample: one hemisphere path as ic/reuse sees it (ic::reuse::ReuseSample)
    x: vec3<f32>,          // REUSE_POINT: the Lambertian first hit; REUSE_SKY: the ray's world direction
    kind: u32,             // REUSE_NONE (zero radiance: no record counts it), REUSE_OWN, REUSE_POINT, REUSE_SKY
    ng: vec3<f32>,         // REUSE_POINT: the geometric normal on the side the path came from
    _pad0: u32,
    ns: vec3<f32>,         // REUSE_POINT: its shading normal
    _pad1: u32,
    l: vec3<f32>,          // the path's radiance
    _pad2: u32,
}

struct ReuseParams {       // gpu::types::GpuReuseParams (ic/reuse.wgsl, one per dispatch)
    n_records: u32,        // records of the batch
    round_rays: u32,       // sample slots per active record in this round
    n_active: u32,         // active records (rows) this round
    member: u32,           // connect: the first group position of this dispatch; gather: the one it adds
    m_count: u32,          // connect: group positions [member, member + m_count) in this dispatch
    rid_begin: u32,        // gather: this dispatch adds slots [rid_begin, rid_begin + rid_count) of each row
    rid_count: u32,
    tmin: f32,             // the shadow rays' tmin (the hemisphere rays')
}

struct Candidate {         // reference::ic::world::Candidate
    pos: vec3<f32>,
    footprint: f32,
    normal: vec3<f32>,
    key: u32,              // the eye path that made it: the canonical order
}

struct WorldInfo {         // gpu::types::GpuWorldInfo
    lo: vec3<f32>,         // the Z-curve frame (ic::world::morton_frame, computed on the host)
    inv: f32,
    seed: u32,
    pass_index: u32,
    n_paths: u32,
    max_depth: u32,
    cluster_px: f32,
    cos_max: f32,          // cos of the distinct-normal angle
    per_cluster: u32,
    max_cluster: u32,
    gather: u32,           // the cache is read after this many diffuse bounces (IcParams::gather)
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Step {              // gpu::types::GpuStep (uniform): what one dispatch of a multi-dispatch stage works on
    n: u32,
    shift: u32,            // radix sort: the digit's bit offset; pointer jumping: the level
    nblocks: u32,
    m: u32,                // scan: the array length
}
