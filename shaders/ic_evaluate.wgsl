// Stage: ic/evaluate · Twin: reference/src/ic/evaluate.rs (one round of the progressive evaluation)
// One invocation per active record and dispatch: a slice [k_begin, k_begin + k_count) of both scrambled Hammersley
// sets of the round (tangent space, shared by the batch), rotated into the record's frame, each ray path traced as
// on the CPU (same random stream), summed into the record's accumulators and gradient cells in ray order. The host
// slices a round into several dispatches — long per-invocation loops of path tracing stopped early on Mesa 22.3's
// lavapipe (after ~285 paths). After the round, `converge` applies the odd/even test to every active record and
// `compact` (after an exclusive scan of the flags, sort.wgsl) writes the next round's active list: the host reads
// back only its length. The host finishes the records (gradients, radius) once, after the last round.
//#include "lib/types.wgsl"
//#include "lib/rng.wgsl"
//#include "lib/sampling.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"
//#include "lib/bsdf.wgsl"
//#include "lib/lights.wgsl"
//#include "lib/cache.wgsl"
//#include "lib/pt.wgsl"

@group(1) @binding(0) var<uniform> pt_params: PtParams;
@group(1) @binding(1) var<storage, read> eval: EvalParams;
@group(1) @binding(2) var<storage, read> records: array<IcRecord>;
@group(1) @binding(3) var<storage, read> active_list: array<u32>;
// both sets: xyz = tangent-space direction, w = bitcast gradient cell
@group(1) @binding(4) var<storage, read> dirs: array<vec4<f32>>;
// bindings 5..8: the cache (unused here; lib/pt.wgsl declares it)
@group(1) @binding(9) var<storage, read_write> accs: array<EvalAcc>;
// per record and cell: Σ L (xyz), min hit distance (w)
@group(1) @binding(10) var<storage, read_write> cells: array<vec4<f32>>;
@group(1) @binding(11) var<storage, read_write> cell_counts: array<u32>;
// converge / compact only: the flags (n_active + 1; exclusive scan in place between the two) and the next list
@group(2) @binding(0) var<storage, read_write> keep: array<u32>;
@group(2) @binding(1) var<storage, read_write> active_out: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= eval.n_active) {
        return;
    }
    let i = active_list[gid.x];
    let rec = records[i];
    let frame = frame_new(rec.normal);
    let origin = offset_ray_origin(rec.pos, rec.normal);
    let id = eval.first_id + i;
    var a = accs[i];
    var s = array<vec3<f32>, 2>(a.s0, a.s1);
    var rot = array<vec3<f32>, 3>(a.rot0, a.rot1, a.rot2);
    for (var si = 0u; si < 2u; si++) {
        for (var k = eval.k_begin; k < min(eval.k_begin + eval.k_count, eval.half); k++) {
            let dv = dirs[si * eval.half + k];
            let d = dv.xyz;
            let cell = bitcast<u32>(dv.w);
            let ray_index = eval.ray_base + si * eval.half + k;
            let r = trace_path(origin, to_world(frame, d), eval.tmin0, rng_new(eval.seed, id, ray_index), 1u, eval.count_first_emission != 0u);
            s[si] += r.l;
            let ci = i * NCELL + cell;
            var c = cells[ci];
            c = vec4<f32>(c.xyz + r.l, c.w);
            if (r.first_t > eval.eps_d) {
                c.w = min(c.w, r.first_t);
            }
            cells[ci] = c;
            cell_counts[ci] += 1u;
            if (d.z > HMD_MIN_COS) {
                a.hmd_n += 1u;
                if (r.first_t < 3.0e38 && r.first_t > eval.eps_d) {
                    a.hmd_inv += 1.0 / r.first_t;
                }
            }
            let v = vec3<f32>(-d.y, d.x, 0.0) / d.z;
            rot[0] += v * r.l.x;
            rot[1] += v * r.l.y;
            rot[2] += v * r.l.z;
        }
    }
    a.s0 = s[0];
    a.s1 = s[1];
    a.rot0 = rot[0];
    a.rot1 = rot[1];
    a.rot2 = rot[2];
    accs[i] = a;
}

// The odd/even convergence test of ic::evaluate::Acc::update_error (f32 here, f64 there: they can differ only for
// an error within rounding of `accuracy`).
@compute @workgroup_size(64)
fn converge(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= eval.n_active) {
        return;
    }
    let i = active_list[gid.x];
    var a = accs[i];
    a.n += eval.round_rays;
    let la = luminance(a.s0);
    let lb = luminance(a.s1);
    var err = 0.0;
    if (la + lb > 0.0) {
        err = abs(la - lb) / (la + lb);
    }
    a.error = err;
    a.live = select(0u, 1u, err > eval.accuracy);
    accs[i] = a;
    keep[gid.x] = a.live;
}

// Stream compaction: a record still active moves to its scanned offset (order kept: ascending record index).
@compute @workgroup_size(64)
fn compact(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= eval.n_active) {
        return;
    }
    let o = keep[gid.x];
    if (keep[gid.x + 1u] > o) {
        active_out[o] = active_list[gid.x];
    }
}
