// Stage: ic/reuse · Twin: reference/src/ic/reuse.rs (path reuse between a batch's records, after the last round)
// The samples come in rounds: row j of a round holds active record list[j]'s `round_rays` slots (ic/evaluate.wgsl
// wrote them, or the host uploaded the CPU's for the stage test). Two passes per round, so that each shadow ray is
// traced once and each record sums alone, in a fixed order (no atomics on the sums):
//  `connect`: one invocation per slot and slice of group positions (dispatches in position order): the sample's
//             density p_m for those members m of its record's group (a shadow ray for each other member), added to
//             the balance heuristic's denominator Σ N_m p_m, and the bits of the members that can use it;
//  `gather`:  one invocation per record i, one member position k of its group per dispatch (and a slice of the
//             slots): adds π L p_i / Σ N_m p_m over the member's samples whose bit i is set, recomputing p_i.
// Summed in the order rounds, group members, slots (the CPU: members, then rays): the same terms, f32 sums.
// Both count what they did, so that a device that cuts invocations short is caught (gpu/src/ic/reuse.rs).
//#include "lib/types.wgsl"
//#include "lib/sampling.wgsl"
//#include "lib/scene.wgsl"
//#include "lib/bvh.wgsl"

@group(1) @binding(0) var<storage, read> rp: ReuseParams;
@group(1) @binding(1) var<storage, read> records: array<IcRecord>;
// rays each record traced (N in the balance heuristic)
@group(1) @binding(2) var<storage, read> counts: array<u32>;
@group(1) @binding(3) var<storage, read> samples: array<ReuseSample>;
// the round's rows: row j is record list[j]; pos[i] is record i's row (NO_HIT: not traced this round)
@group(1) @binding(4) var<storage, read> list: array<u32>;
@group(1) @binding(5) var<storage, read> pos: array<u32>;
// per record: (first member index into `members`, group size, its position in the group, -)
@group(1) @binding(6) var<storage, read> groups: array<vec4<u32>>;
@group(1) @binding(7) var<storage, read> members: array<u32>;
// per slot, from connect (zero before its first slice): (bitcast Σ N_m p_m, member bits 0-31, member bits 32-63, -)
@group(1) @binding(8) var<storage, read_write> conn: array<vec4<u32>>;
// per record: the new E (xyz)
@group(1) @binding(9) var<storage, read_write> e_out: array<vec4<f32>>;
// [slots connected, shadow rays, gather invocations, samples counted]
@group(1) @binding(10) var<storage, read_write> counters: array<atomic<u32>, 4>;

// record r's density of sample s in area measure (solid angle for the sky), 0 where it could not have drawn it;
// `own`: r traced s (its tests are not repeated: rounding near a grazing angle must not drop a sample's own
// technique). reuse.rs reuse_group, term for term.
fn reuse_pdf(s: ReuseSample, r: IcRecord, own: bool) -> f32 {
    var w = s.x;
    var q = 1.0;
    if (s.kind == REUSE_POINT) {
        let v = s.x - r.pos;
        let d = length(v);
        if (!(d > 0.0)) {
            return 0.0;
        }
        w = v / d;
        let cx = -dot(s.ng, w);
        let cs = -dot(s.ns, w);
        if (!own && (cx <= 0.0 || cs <= 0.0)) {
            return 0.0; // the far side of x's surface, or where its shading normal would flip
        }
        q = abs(cx) / (d * d);
    }
    var cm = dot(r.normal, w);
    if (own) {
        cm = abs(cm);
    }
    if (!(cm > 0.0)) {
        return 0.0;
    }
    return cm / PI * q;
}

fn visible(s: ReuseSample, r: IcRecord) -> bool {
    let o = offset_ray_origin(r.pos, r.normal);
    if (s.kind == REUSE_POINT) {
        let v = s.x - o;
        let d = length(v);
        // stop short of x so that its own surface does not occlude it
        return !occluded(o, v / d, rp.tmin, d * (1.0 - 1e-3));
    }
    return !occluded(o, s.x, rp.tmin, f32_inf());
}

// one slot's slice of members: its shadow rays
fn connect_slot(t: u32) -> u32 {
    let s = samples[t];
    var out = conn[t];
    var rays = 0u;
    if (s.kind != REUSE_NONE) {
        let k = list[t / rp.round_rays];
        let g = groups[k];
        let m_end = min(rp.member + rp.m_count, g.y);
        if (s.kind == REUSE_OWN) {
            // only the record that traced it counts it (gather adds π L / N there)
            if (g.z >= rp.member && g.z < m_end) {
                out[1u + g.z / 32u] = 1u << (g.z % 32u);
            }
        } else {
            // (a member's bit is set only with p_m > 0, so a sample with any bit set has den > 0)
            var den = bitcast<f32>(out.x);
            for (var m = rp.member; m < m_end; m++) {
                let rm = members[g.x + m];
                let own = m == g.z;
                let r = records[rm];
                let p = reuse_pdf(s, r, own);
                if (!(p > 0.0)) {
                    continue;
                }
                if (!own) {
                    rays += 1u;
                    if (!visible(s, r)) {
                        continue;
                    }
                }
                den += f32(max(counts[rm], 1u)) * p;
                out[1u + m / 32u] |= 1u << (m % 32u);
            }
            out.x = bitcast<u32>(den);
        }
    }
    conn[t] = out;
    return rays;
}

// the counters summed per workgroup first: one global atomic per workgroup, not per invocation
var<workgroup> wg_counts: array<atomic<u32>, 2>;

// (every invocation, in uniform control flow) add this invocation's (items, count) to the workgroup's, then the
// workgroup's to counters[first], counters[first + 1]
fn count_work(li: u32, items: u32, count: u32, first: u32) {
    atomicAdd(&wg_counts[0], items);
    atomicAdd(&wg_counts[1], count);
    workgroupBarrier();
    if (li == 0u) {
        atomicAdd(&counters[first], atomicLoad(&wg_counts[0]));
        atomicAdd(&counters[first + 1u], atomicLoad(&wg_counts[1]));
    }
}

@compute @workgroup_size(64)
fn connect(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let t = gid.x + gid.y * 65535u * 64u;
    var rays = 0u;
    let live = t < rp.n_active * rp.round_rays;
    if (live) {
        rays = connect_slot(t);
    }
    count_work(li, select(0u, 1u, live), rays, 0u);
}

// record i's sum over one member's slice of slots: the samples it counted
fn gather_record(i: u32) -> u32 {
    let g = groups[i];
    var counted = 0u;
    if (rp.member < g.y) {
        let k = members[g.x + rp.member];
        let j = pos[k];
        if (j != NO_HIT) {
            let own = k == i;
            let word = 1u + g.z / 32u;
            let bit = 1u << (g.z % 32u);
            let r = records[i];
            var e = e_out[i].xyz;
            let end = min(rp.rid_begin + rp.rid_count, rp.round_rays);
            for (var rid = rp.rid_begin; rid < end; rid++) {
                let t = j * rp.round_rays + rid;
                let c = conn[t];
                if ((c[word] & bit) == 0u) {
                    continue;
                }
                let s = samples[t];
                counted += 1u;
                if (s.kind == REUSE_OWN) {
                    e += s.l * (PI / f32(max(counts[i], 1u)));
                } else {
                    e += s.l * (PI * reuse_pdf(s, r, own) / bitcast<f32>(c.x));
                }
            }
            e_out[i] = vec4<f32>(e, 0.0);
        }
    }
    return counted;
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let i = gid.x + gid.y * 65535u * 64u;
    var counted = 0u;
    let live = i < rp.n_records;
    if (live) {
        counted = gather_record(i);
    }
    count_work(li, select(0u, 1u, live), counted, 2u);
}
