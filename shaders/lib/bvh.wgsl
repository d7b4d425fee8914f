// BVH2 traversal (obvhs Bvh2 nodes, uploaded as built) and the triangle test (twin of
// reference/src/accel/mod.rs::intersect_triangle). Needs the scene bindings (lib/scene.wgsl).
// Unlike obvhs's CPU traversal there is no 1e-4 t_entry clamp: nodes are tested on [tmin, tmax].

struct Hit {
    t: f32,
    prim: u32,
}

fn intersect_triangle(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32, tri: u32) -> f32 {
    let ts = tris[tri];
    let e1 = ts.e1;
    let e2 = ts.e2;
    let p = cross(d, e2);
    let det = dot(e1, p);
    if (det == 0.0) {
        return -1.0;
    }
    let inv = 1.0 / det;
    let s = o - ts.p0;
    let u = dot(s, p) * inv;
    if (u < 0.0 || u > 1.0) {
        return -1.0;
    }
    let q = cross(s, e1);
    let w = dot(d, q) * inv;
    if (w < 0.0 || u + w > 1.0) {
        return -1.0;
    }
    let t = dot(e2, q) * inv;
    if (t >= tmin && t <= tmax) {
        return t;
    }
    return -1.0;
}

fn safe_inv(x: f32) -> f32 {
    if (abs(x) < 1e-30) {
        return select(-1e30, 1e30, x >= 0.0);
    }
    return 1.0 / x;
}

// entry distance of the ray into node i's box, or a huge value on a miss
fn slab(i: u32, o: vec3<f32>, inv: vec3<f32>, tmin: f32, tmax: f32) -> f32 {
    let nd = nodes[i];
    let t0 = (nd.min_.xyz - o) * inv;
    let t1 = (nd.max_.xyz - o) * inv;
    let lo = max(max(min(t0.x, t1.x), min(t0.y, t1.y)), max(min(t0.z, t1.z), tmin));
    let hi = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), min(max(t0.z, t1.z), tmax));
    return select(3.0e38, lo, lo <= hi);
}

// closest hit (any_hit = false) or the first hit found (any_hit = true) with t in [tmin, tmax]
fn traverse(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax_in: f32, any_hit: bool) -> Hit {
    var best = Hit(tmax_in, NO_HIT);
    var tmax = tmax_in;
    let inv = vec3<f32>(safe_inv(d.x), safe_inv(d.y), safe_inv(d.z));
    var stack: array<u32, BVH_STACK>;
    var sp = 0u;
    var node = 0u;
    if (slab(0u, o, inv, tmin, tmax) > 1.0e38) {
        return best;
    }
    loop {
        let nd = nodes[node];
        if (nd.prim_count > 0u) {
            for (var k = 0u; k < nd.prim_count; k++) {
                let tri = prim_indices[nd.first_index + k];
                let t = intersect_triangle(o, d, tmin, tmax, tri);
                if (t >= 0.0) {
                    tmax = t;
                    best = Hit(t, tri);
                    if (any_hit) {
                        return best;
                    }
                }
            }
        } else {
            let c0 = nd.first_index;
            let c1 = c0 + 1u;
            let ta = slab(c0, o, inv, tmin, tmax);
            let tb = slab(c1, o, inv, tmin, tmax);
            let hit_a = ta < 1.0e38;
            let hit_b = tb < 1.0e38;
            if (hit_a && hit_b) {
                let near = select(c1, c0, ta <= tb);
                let far = select(c0, c1, ta <= tb);
                if (sp < BVH_STACK) {
                    stack[sp] = far;
                    sp += 1u;
                }
                node = near;
                continue;
            } else if (hit_a) {
                node = c0;
                continue;
            } else if (hit_b) {
                node = c1;
                continue;
            }
        }
        // pop, skipping nodes now farther than the best hit
        var found = false;
        while (sp > 0u) {
            sp -= 1u;
            let cand = stack[sp];
            if (slab(cand, o, inv, tmin, tmax) < 1.0e38) {
                node = cand;
                found = true;
                break;
            }
        }
        if (!found) {
            break;
        }
    }
    return best;
}

fn closest(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32) -> Hit {
    return traverse(o, d, tmin, tmax, false);
}

fn occluded(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32) -> bool {
    return traverse(o, d, tmin, tmax, true).prim != NO_HIT;
}
