// Stage helpers: a stable LSD radix sort of (u32 key, u32 value) pairs, 4 bits per pass, and the exclusive scan it
// and the compactions use. Host side: gpu/src/sort.rs. Per pass: `histogram` counts the digits of each block of
// SORT_BLOCK keys, `scan` turns the digit-major counts into offsets, `scatter` moves each key to its offset plus
// its rank among the equal digits before it in its block — stable, so ties keep their input order (the CPU twin's
// sort by (key, index)).
//#include "lib/types.wgsl"

@group(1) @binding(0) var<uniform> step: Step;
@group(1) @binding(1) var<storage, read> keys_in: array<u32>;
@group(1) @binding(2) var<storage, read> vals_in: array<u32>;
@group(1) @binding(3) var<storage, read_write> keys_out: array<u32>;
@group(1) @binding(4) var<storage, read_write> vals_out: array<u32>;
// histogram [digit * nblocks + block] (then its scan); `scan` works on it in place, total at [m]
@group(1) @binding(5) var<storage, read_write> hist: array<u32>;

var<workgroup> wg_count: array<atomic<u32>, 16>;
var<workgroup> wg_digit: array<u32, SORT_BLOCK>;
var<workgroup> wg_sum: array<u32, SORT_BLOCK>;

fn block_index(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}

fn digit(k: u32) -> u32 {
    return (k >> step.shift) & 15u;
}

@compute @workgroup_size(SORT_BLOCK)
fn histogram(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let b = block_index(wid, nwg);
    if (lid < 16u) {
        atomicStore(&wg_count[lid], 0u);
    }
    workgroupBarrier();
    let i = b * SORT_BLOCK + lid;
    if (b < step.nblocks && i < step.n) {
        atomicAdd(&wg_count[digit(keys_in[i])], 1u);
    }
    workgroupBarrier();
    if (b < step.nblocks && lid < 16u) {
        hist[lid * step.nblocks + b] = atomicLoad(&wg_count[lid]);
    }
}

// One workgroup: each invocation sums a contiguous chunk, the chunk sums are scanned in shared memory, then each
// chunk is rewritten as exclusive prefixes. hist[m] gets the total.
@compute @workgroup_size(SORT_BLOCK)
fn scan(@builtin(local_invocation_index) lid: u32) {
    let m = step.m;
    let chunk = (m + SORT_BLOCK - 1u) / SORT_BLOCK;
    let b0 = min(lid * chunk, m);
    let b1 = min(b0 + chunk, m);
    var s = 0u;
    for (var i = b0; i < b1; i++) {
        s += hist[i];
    }
    wg_sum[lid] = s;
    workgroupBarrier();
    for (var off = 1u; off < SORT_BLOCK; off <<= 1u) {
        var v = 0u;
        if (lid >= off) {
            v = wg_sum[lid - off];
        }
        workgroupBarrier();
        wg_sum[lid] += v;
        workgroupBarrier();
    }
    var run = 0u;
    if (lid > 0u) {
        run = wg_sum[lid - 1u];
    }
    for (var i = b0; i < b1; i++) {
        let v = hist[i];
        hist[i] = run;
        run += v;
    }
    if (lid == SORT_BLOCK - 1u) {
        hist[m] = wg_sum[SORT_BLOCK - 1u];
    }
}

@compute @workgroup_size(SORT_BLOCK)
fn scatter(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let b = block_index(wid, nwg);
    let i = b * SORT_BLOCK + lid;
    let valid = b < step.nblocks && i < step.n;
    var k = 0u;
    var d = 16u;
    if (valid) {
        k = keys_in[i];
        d = digit(k);
    }
    wg_digit[lid] = d;
    workgroupBarrier();
    if (valid) {
        var rank = 0u;
        for (var j = 0u; j < lid; j++) {
            if (wg_digit[j] == d) {
                rank += 1u;
            }
        }
        let dst = hist[d * step.nblocks + b] + rank;
        keys_out[dst] = k;
        vals_out[dst] = vals_in[i];
    }
}
