// Stage: ic/evaluate · Twin: reference/src/ic/evaluate.rs (one round of the progressive evaluation)
// Both scrambled Hammersley sets of the round (tangent space, shared by the batch) come sorted by gradient cell,
// then set, then index. Each record's cells are split into `n_chunks` chunks of whole cells, and one invocation
// traces one chunk of one active record: it owns those cells (no atomics) and sums its share of the record's
// totals into its own partial. Every ray is path traced as on the CPU (same random stream). The host slices a
// chunk's rays into several dispatches ([k_begin, k_begin + k_count) of it) — long invocations of path tracing
// are cut short on Mesa 22.3's lavapipe; the host checks every planned ray was traced. After the round,
// `converge` adds each record's partials in chunk order and applies the odd/even test, and `compact` (after an
// exclusive scan of the flags, sort.wgsl) writes the next round's active list: the host reads back its length.
// The host finishes the records (gradients, radius) once, after the last round.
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
// both sets sorted by (cell, set, index): xyz = tangent-space direction, w = bitcast gradient cell
@group(1) @binding(4) var<storage, read> dirs: array<vec4<f32>>;
// group 2: the cache (lib/pt.wgsl reads it; record paths run with it disabled)
@group(1) @binding(5) var<storage, read_write> accs: array<EvalAcc>;
// per record and cell: Σ L (xyz), min hit distance (w)
@group(1) @binding(6) var<storage, read_write> cells: array<vec4<f32>>;
@group(1) @binding(7) var<storage, read_write> cell_counts: array<u32>;
// per sorted ray: its index in the round's stream (set · half + index)
@group(1) @binding(8) var<storage, read> ray_ids: array<u32>;
// the sorted rays of cell c: [cell_off[c], cell_off[c + 1])
@group(1) @binding(9) var<storage, read> cell_off: array<u32>;
// per active record and chunk: the chunk's share of the sums (EvalAcc's n / error / live unused)
@group(1) @binding(10) var<storage, read_write> parts: array<EvalAcc>;
// with eval.keep_paths: per active record (row j of this round) and ray of the round (its stream index rid), the
// path's first hit for ic/reuse (ic/reuse.wgsl reads the rows after the last round)
@group(1) @binding(11) var<storage, read_write> reuse_samples: array<ReuseSample>;
// converge / compact only: the flags (n_active + 1; exclusive scan in place between the two) and the next list
@group(3) @binding(0) var<storage, read_write> keep: array<u32>;
@group(3) @binding(1) var<storage, read_write> active_out: array<u32>;

// lib/pt.wgsl's ic/primary hook: hemisphere paths are not camera paths
fn primary_reuse(pixel: u32, prim: u32, p: vec3<f32>, ng: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(0.0);
}
fn primary_pos(pixel: u32) -> vec3<f32> {
    return vec3<f32>(0.0);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let inv = gid.x + gid.y * 65535u * 64u;
    if (inv >= eval.n_active * eval.n_chunks) {
        return;
    }
    let j = inv / eval.n_chunks;
    let ch = inv % eval.n_chunks;
    let cpc = NCELL / eval.n_chunks;
    let r_end = cell_off[(ch + 1u) * cpc];
    let r_begin = cell_off[ch * cpc] + eval.k_begin;
    if (r_begin >= r_end) {
        return;
    }
    let i = active_list[j];
    let rec = records[i];
    let frame = frame_new(rec.normal);
    let origin = offset_ray_origin(rec.pos, rec.normal);
    let id = eval.first_id + i;
    var a = parts[inv];
    for (var r = r_begin; r < min(r_begin + eval.k_count, r_end); r++) {
        let dv = dirs[r];
        let d = dv.xyz;
        let cell = bitcast<u32>(dv.w);
        let rid = ray_ids[r];
        let dir = to_world(frame, d);
        let res = trace_path(origin, dir, eval.tmin0, rng_new(eval.seed, id, eval.ray_base + rid), 1u + pt_params.gather, eval.count_first_emission != 0u, eval.count_first_env != 0u, NO_HIT, true, true);
        if (eval.keep_paths != 0u) {
            // as evaluate.rs keeps them: a Lambertian hit past the self-hit distance, an escape, else the record's own
            var s = ReuseSample(vec3<f32>(0.0), REUSE_NONE, vec3<f32>(0.0), 0u, vec3<f32>(0.0), 0u, res.l, 0u);
            if (max3(res.l) > 0.0) {
                if (res.first_kind == REUSE_SKY) {
                    s.kind = REUSE_SKY;
                    s.x = dir;
                } else if (res.first_kind == REUSE_POINT && res.first_t > eval.eps_d) {
                    s.kind = REUSE_POINT;
                    s.x = res.first_p;
                    s.ng = res.first_ng;
                    s.ns = res.first_ns;
                } else {
                    s.kind = REUSE_OWN;
                }
            }
            reuse_samples[j * eval.round_rays + rid] = s;
        }
        let lum = luminance(res.l);
        a.s2 += lum * lum;
        if (rid < eval.half) {
            a.s0 += res.l;
        } else {
            a.s1 += res.l;
        }
        let ci = i * NCELL + cell;
        var c = cells[ci];
        c = vec4<f32>(c.xyz + res.l, c.w);
        if (res.first_t > eval.eps_d) {
            c.w = min(c.w, res.first_t);
        }
        cells[ci] = c;
        cell_counts[ci] += 1u;
        if (d.z > HMD_MIN_COS) {
            a.hmd_n += 1u;
            if (res.first_t < 3.0e38 && res.first_t > eval.eps_d) {
                a.hmd_inv += 1.0 / res.first_t;
            }
        }
        let v = vec3<f32>(-d.y, d.x, 0.0) / d.z;
        a.rot0 += v * res.l.x;
        a.rot1 += v * res.l.y;
        a.rot2 += v * res.l.z;
    }
    parts[inv] = a;
}

// The odd/even convergence test of ic::evaluate::Acc::update_error, against max(S_A + S_B, floor · n) (f32 here,
// f64 there: they can differ only for an error within rounding of `accuracy`). The first round of a build's first
// batch runs it twice: with the partials and no floor, then, once the host has the floor, to judge only.
@compute @workgroup_size(64)
fn converge(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= eval.n_active) {
        return;
    }
    let i = active_list[gid.x];
    var a = accs[i];
    if (eval.add_partials != 0u) {
        // the round's partials, in chunk order
        for (var ch = 0u; ch < eval.n_chunks; ch++) {
            let p = parts[gid.x * eval.n_chunks + ch];
            a.s0 += p.s0;
            a.s1 += p.s1;
            a.s2 += p.s2;
            a.rot0 += p.rot0;
            a.rot1 += p.rot1;
            a.rot2 += p.rot2;
            a.hmd_n += p.hmd_n;
            a.hmd_inv += p.hmd_inv;
        }
        a.n += eval.round_rays;
    }
    let la = luminance(a.s0);
    let lb = luminance(a.s1);
    let denom = max(la + lb, eval.error_floor * f32(a.n));
    var err = 0.0;
    if (denom > 0.0) {
        err = abs(la - lb) / denom;
    }
    a.error = err;
    a.live = select(0u, 1u, err >= eval.accuracy);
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
