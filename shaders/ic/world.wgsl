// Stage: ic/world · Twin: reference/src/ic/world.rs (§3.2, the world-space stage). Host side: gpu/src/ic/world.rs.
// `candidates` traces the pass's eye paths (delta bounces) to the first vertex with a diffuse lobe and appends the vertices whose cache
// lookup misses (atomic counter, any order); the host puts them in canonical (path) order with the radix sort
// (`init_key_sort`, sort.wgsl, `gather`), reads their bounds (`bounds`) to fix the Z-curve frame, and sorts the
// `morton` codes. The paper's greedy clustering is a chain of cuts 0 → next(0) → …, each cut a function of where
// its cluster opened: `cluster_next` finds next(i) for every sorted position at once, `jump` doubles it
// (next^(2^r)), and `mark` walks the chain from 0 in log n rounds; a scan of the marks compacts them into cluster
// `starts`. `select` picks distinct normals per cluster, a scan of the counts and `gather_chosen` compact them.
//#include "lib/types.wgsl"
//#include "lib/rng.wgsl"
//#include "lib/sampling.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"
//#include "lib/bsdf.wgsl"
//#include "lib/camera.wgsl"
//#include "lib/cache.wgsl"

@group(1) @binding(0) var<storage, read> world: WorldInfo;
@group(1) @binding(1) var<uniform> cam: Camera;
// appended candidates (capacity: one per eye path)
@group(1) @binding(2) var<storage, read_write> cands: array<Candidate>;
@group(1) @binding(3) var<storage, read_write> counter: array<atomic<u32>>;
// sort values: candidate indices
@group(1) @binding(4) var<storage, read_write> order: array<u32>;
// group 2: the cache (lib/cache.wgsl)
// sort keys: path keys, then Morton codes
@group(1) @binding(5) var<storage, read_write> keys: array<u32>;
// next^(2^r)(i) at [r * (n + 1) + i]; position n is the end (a fixed point)
@group(1) @binding(6) var<storage, read_write> jumps: array<u32>;
// cluster openings (then their exclusive scan, total at [n])
@group(1) @binding(7) var<storage, read_write> marks: array<atomic<u32>>;
@group(1) @binding(8) var<storage, read_write> starts: array<u32>;
// per cluster: the chosen candidates' sorted indices, per_cluster slots each
@group(1) @binding(9) var<storage, read_write> slots: array<u32>;
@group(1) @binding(10) var<storage, read_write> chosen: array<Candidate>;
// candidates in canonical order
@group(1) @binding(11) var<storage, read_write> sorted: array<Candidate>;
@group(1) @binding(12) var<storage, read_write> bounds: array<vec4<f32>>;
// per cluster: how many were chosen (then their exclusive scan, total at [n])
@group(1) @binding(13) var<storage, read_write> sel_counts: array<u32>;
@group(3) @binding(0) var<uniform> step: Step;

fn linear_id(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * 65535u * 64u;
}

@compute @workgroup_size(64)
fn candidates(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = linear_id(gid);
    if (k >= world.n_paths) {
        return;
    }
    let npix = cam.width * cam.height;
    var r = rng_new(world.seed ^ 0x57530000u, k, world.pass_index);
    let pix = u32(rng_next(&r) * f32(npix)) % npix;
    let jx = rng_next(&r);
    let jy = rng_next(&r);
    let rng = rng_new(world.seed ^ 0x57530001u, k, world.pass_index);
    var o = cam.position;
    var d = camera_dir(cam, f32(pix % cam.width) + jx, f32(pix / cam.width) + jy);
    var dist = 0.0;
    var bounces = 0u;
    for (var depth = 0u; depth < world.max_depth; depth++) {
        let hit = closest(o, d, 0.0, f32_inf());
        if (hit.prim == NO_HIT) {
            return;
        }
        dist += hit.t;
        let sh = surface(o, d, hit.t, hit.prim);
        let mat = materials[sh.material];
        let wo_w = -d;
        let fs = facing(sh, wo_w);
        let ng = fs.ng;
        let ns = fs.ns;
        // world.rs: Material::has_diffuse
        if (mat.metallic < 1.0 && bounces == world.gather) {
            // the final render looks the cache up here: a miss is a candidate
            let lk = ic_lookup(sh.p, ng);
            if (lk.w >= cache_info.min_weight) {
                return;
            }
            // gbuffer::footprint over the path's length
            let fp = dist * 2.0 * cam.tan_half_fov / f32(cam.height) / max(abs(dot(ng, d)), 0.2);
            let slot = atomicAdd(&counter[0], 1u);
            if (slot < arrayLength(&cands)) {
                cands[slot] = Candidate(sh.p, fp, ng, k);
            }
            return;
        }
        let frame = frame_new(ns);
        let bsdf = bsdf_new(albedo(mat, sh), mat.metallic, mat.roughness, mat.ior);
        var rb = rng_at(rng, dim_bounce(depth) + DIM_BSDF_LOBE);
        let u_lobe = rng_next(&rb);
        let u0 = rng_next(&rb);
        let u1 = rng_next(&rb);
        let s = bsdf_sample(bsdf, to_local(frame, wo_w), u_lobe, vec2<f32>(u0, u1));
        // world.rs: the final render looks the cache up only at the vertex after `gather` non-delta bounces
        if (!s.ok) {
            return;
        }
        if (!s.delta) {
            bounces += 1u;
            if (bounces > world.gather) {
                return;
            }
        }
        let wi = to_world(frame, s.wi);
        if (dot(wi, ng) <= 0.0) {
            return;
        }
        o = offset_ray_origin(sh.p, ng);
        d = wi;
    }
}

// sort by path key: keys = the candidates' keys, values = their append slots
@compute @workgroup_size(64)
fn init_key_sort(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    if (i < step.n) {
        keys[i] = cands[i].key;
        order[i] = i;
    }
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    if (i < step.n) {
        sorted[i] = cands[order[i]];
    }
}

var<workgroup> wg_lo: array<vec3<f32>, 256>;
var<workgroup> wg_hi: array<vec3<f32>, 256>;

// one workgroup: min and max of the candidates' positions (exact in any order)
@compute @workgroup_size(256)
fn bounds_of(@builtin(local_invocation_index) lid: u32) {
    var lo = vec3<f32>(3.4028235e38);
    var hi = vec3<f32>(-3.4028235e38);
    for (var i = lid; i < step.n; i += 256u) {
        lo = min(lo, sorted[i].pos);
        hi = max(hi, sorted[i].pos);
    }
    wg_lo[lid] = lo;
    wg_hi[lid] = hi;
    workgroupBarrier();
    for (var off = 128u; off > 0u; off >>= 1u) {
        if (lid < off) {
            wg_lo[lid] = min(wg_lo[lid], wg_lo[lid + off]);
            wg_hi[lid] = max(wg_hi[lid], wg_hi[lid + off]);
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        bounds[0] = vec4<f32>(wg_lo[0], 0.0);
        bounds[1] = vec4<f32>(wg_hi[0], 0.0);
    }
}

fn split_by_3(a: u32) -> u32 {
    var x = a & 0x3ffu;
    x = (x | (x << 16u)) & 0x30000ffu;
    x = (x | (x << 8u)) & 0x300f00fu;
    x = (x | (x << 4u)) & 0x30c30c3u;
    x = (x | (x << 2u)) & 0x9249249u;
    return x;
}

// ic::world::morton: quantize with the host's frame (a subtraction and a product: exact), interleave
@compute @workgroup_size(64)
fn morton(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    if (i < step.n) {
        let q = clamp((sorted[i].pos - world.lo) * world.inv, vec3<f32>(0.0), vec3<f32>(1023.0));
        keys[i] = split_by_3(u32(q.x)) | (split_by_3(u32(q.y)) << 1u) | (split_by_3(u32(q.z)) << 2u);
        order[i] = i;
    }
}

// ic::world::cluster_next for every sorted position i (jumps level 0); the end n is a fixed point
@compute @workgroup_size(64)
fn cluster_next(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    let n = step.n;
    if (i > n) {
        return;
    }
    if (i == n) {
        jumps[n] = n;
        return;
    }
    let first = sorted[order[i]];
    let limit = world.cluster_px * first.footprint;
    var lo = first.pos;
    var hi = first.pos;
    let end = min(n, i + max(world.max_cluster, 1u));
    var j = i + 1u;
    for (; j < end; j++) {
        let p = sorted[order[j]].pos;
        lo = min(lo, p);
        hi = max(hi, p);
        let e = hi - lo;
        if (max(e.x, max(e.y, e.z)) > limit) {
            break;
        }
    }
    jumps[i] = j;
}

// jumps level r from level r − 1 (step.shift = r)
@compute @workgroup_size(64)
fn jump(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    let n1 = step.n + 1u;
    if (i < n1) {
        let prev = (step.shift - 1u) * n1;
        jumps[step.shift * n1 + i] = jumps[prev + jumps[prev + i]];
    }
}

@compute @workgroup_size(1)
fn mark_first() {
    atomicStore(&marks[0], 1u);
}

// every marked position marks its next^(2^r); rounds r = R − 1 … 0 mark next^m(0) for every m < 2^R. A position
// marked during a round may already propagate in it: that marks only chain positions, so the result is the same.
@compute @workgroup_size(64)
fn mark(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    let n = step.n;
    if (i < n && atomicLoad(&marks[i]) != 0u) {
        let t = jumps[step.shift * (n + 1u) + i];
        if (t < n) {
            atomicOr(&marks[t], 1u);
        }
    }
}

// after the scan: marks[i] = clusters opened before i
@compute @workgroup_size(64)
fn starts_of(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = linear_id(gid);
    let n = step.n;
    if (i < n) {
        let c = atomicLoad(&marks[i]);
        if (atomicLoad(&marks[i + 1u]) > c) {
            starts[c] = i;
        }
    }
    if (i == 0u) {
        starts[atomicLoad(&marks[n])] = n;
    }
}

// ic::world::select_indices: up to per_cluster (≤ 8) candidates with pairwise distinct normals, in sorted order
@compute @workgroup_size(64)
fn select_normals(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = linear_id(gid);
    let n = step.n;
    if (c >= n) {
        return;
    }
    if (c >= atomicLoad(&marks[n])) {
        sel_counts[c] = 0u;
        return;
    }
    var taken: array<vec3<f32>, 8>;
    var count = 0u;
    let pc = min(world.per_cluster, 8u);
    for (var j = starts[c]; j < starts[c + 1u] && count < pc; j++) {
        let nj = sorted[order[j]].normal;
        var distinct = true;
        for (var t = 0u; t < count; t++) {
            if (dot(taken[t], nj) >= world.cos_max) {
                distinct = false;
            }
        }
        if (distinct) {
            taken[count] = nj;
            slots[c * pc + count] = order[j];
            count += 1u;
        }
    }
    sel_counts[c] = count;
}

// after the scan of sel_counts: cluster c's choices go to [sel_counts[c], sel_counts[c + 1])
@compute @workgroup_size(64)
fn gather_chosen(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = linear_id(gid);
    let n = step.n;
    if (c >= n) {
        return;
    }
    let off = sel_counts[c];
    let cnt = sel_counts[c + 1u] - off;
    let pc = min(world.per_cluster, 8u);
    for (var j = 0u; j < cnt; j++) {
        chosen[off + j] = sorted[slots[c * pc + j]];
    }
}
