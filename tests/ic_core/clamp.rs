//! `ic/knn` and `ic/clamp`: the k-NN against brute force, validity-radius and neighbour clamping.
use super::*;

#[test]
fn knn_matches_brute_force() {
    let recs = random_records(3000, 1);
    let pts: Vec<Vec3> = recs.iter().map(|r| r.p()).collect();
    let knn = PointSet::new(pts.clone());
    for q in 0..300 {
        let mut r = Rng::new(2, q, 0);
        let p = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
        let mut brute: Vec<(u32, f32)> = pts.iter().enumerate().map(|(i, x)| (i as u32, (*x - p).length())).collect();
        brute.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let got = knn.nearest(p, 12);
        for (g, b) in got.iter().zip(&brute) {
            assert!((g.1 - b.1).abs() < 1e-6, "query {q}: {got:?} vs {:?}", &brute[..12]);
        }
        let rad = 0.1;
        let within: Vec<u32> = knn.within(p, rad).into_iter().map(|x| x.0).collect();
        let mut bw: Vec<u32> = brute.iter().filter(|x| x.1 <= rad).map(|x| x.0).collect();
        bw.sort();
        assert_eq!(within, bw, "query {q}: sphere query");
    }
}

#[test]
fn validity_clamping_keeps_directional_neighbours_and_never_grows() {
    let recs = random_records(2000, 3);
    let knn = PointSet::new(recs.iter().map(|r| r.p()).collect());
    let params = IcParams::default();
    let cos_max = params.clamp_angle_deg.to_radians().cos();
    let k = params.clamp_k as usize;
    let bounds = validity_radius_clamp(&recs, 0..recs.len(), &knn, &params);
    for i in (0..recs.len()).step_by(7) {
        let nb = directional_neighbours(&recs, &knn, i, k, cos_max);
        assert_eq!(nb.len(), k);
        // pairwise directions at least the angle apart
        let dirs: Vec<Vec3> = nb.iter().map(|&(j, _)| (recs[j as usize].p() - recs[i].p()).normalize()).collect();
        for a in 0..k {
            for b in 0..a {
                assert!(dirs[a].dot(dirs[b]) < cos_max + 1e-6, "record {i}: neighbours {a},{b} too close in direction");
            }
        }
        // greedy by distance: any record nearer than the farthest kept one was rejected for its direction
        let far = nb[k - 1].1;
        assert_eq!(bounds[i], far);
        for (j, r) in recs.iter().enumerate() {
            let d = (r.p() - recs[i].p()).length();
            if j != i && d < far && !nb.iter().any(|x| x.0 as usize == j) {
                let dir = (r.p() - recs[i].p()) / d;
                let blocked = nb
                    .iter()
                    .filter(|x| x.1 <= d)
                    .any(|x| dir.dot((recs[x.0 as usize].p() - recs[i].p()).normalize()) >= cos_max - 1e-6);
                assert!(blocked, "record {i}: neighbour {j} at {d} was skipped without a reason");
            }
        }
        // the clamped radius reaches all its directional neighbours
        let clamped = recs[i].r_unclamped.min(bounds[i]);
        assert!(clamped <= recs[i].r_unclamped);
        if bounds[i] < recs[i].r_unclamped {
            assert!(nb.iter().all(|x| x.1 <= clamped + 1e-6));
        }
    }
}

#[test]
fn neighbour_clamping_is_the_triangle_inequality_fixed_point() {
    let recs = random_records(1500, 4);
    let knn = PointSet::new(recs.iter().map(|r| r.p()).collect());
    let nc = neighbour_clamp(&recs, &knn);
    for i in 0..recs.len() {
        assert!(nc[i] <= recs[i].r_unclamped, "record {i} grew");
        for j in (0..recs.len()).step_by(13) {
            let d = (recs[i].p() - recs[j].p()).length();
            assert!(nc[i] <= nc[j] + d + 1e-5, "R_{i} = {} > R_{j} + d = {}", nc[i], nc[j] + d);
        }
        // and it is the tightest such radius: attained by some record (itself or a neighbour)
        let best = (0..recs.len())
            .map(|j| recs[j].r_unclamped + (recs[i].p() - recs[j].p()).length())
            .fold(f32::INFINITY, f32::min);
        assert!((nc[i] - best).abs() < 1e-5);
    }
}
