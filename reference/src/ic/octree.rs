//! Stage `ic/octree` (§3.6 phase 4, §3.7): the main octree, multiple-reference — a record goes into every node
//! its support (the ball of radius R/κ where its weight is positive) overlaps, at the deepest level whose node
//! side is at least the support's diameter (so at most 8 nodes). A lookup is then one root-to-leaf walk following
//! the child that contains the query point, gathering each visited node's records: no stack, O(depth) nodes, and
//! every record whose support contains p is visited exactly once.
//!
//! Flattened into Pod arrays the GPU uploads as they are: nodes with 8 consecutive children (`child_base`, or
//! `LEAF`), and a CSR list of record indices per node.
use super::record::IcRecord;
use glam::Vec3;

/// (level ≤ 16, x, y, z < 2^16) packed into a u64: level in the top bits, then x, y, z, 16 bits each
#[inline]
fn cell_key(level: u32, x: u32, y: u32, z: u32) -> u64 {
    ((level as u64) << 48) | ((x as u64) << 32) | ((y as u64) << 16) | z as u64
}

#[inline]
fn cell_unkey(k: u64) -> (u32, u32, u32, u32) {
    ((k >> 48) as u32, ((k >> 32) & 0xffff) as u32, ((k >> 16) & 0xffff) as u32, (k & 0xffff) as u32)
}

pub const MAX_DEPTH: u32 = 16;
// `cell_key` packs each coordinate of a level-l cell (< 2^l) in 16 bits
const _: () = assert!(MAX_DEPTH <= 16);
pub const LEAF: u32 = u32::MAX;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OctNode {
    pub child_base: u32,
    pub rec_begin: u32,
    pub rec_count: u32,
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OctHeader {
    /// minimum corner of the root cube
    pub origin: [f32; 3],
    /// side of the root cube
    pub size: f32,
    pub node_count: u32,
    pub ref_count: u32,
    pub depth: u32,
    pub _pad: u32,
}

#[derive(Clone, Debug, Default)]
pub struct Octree {
    pub header: OctHeader,
    pub nodes: Vec<OctNode>,
    pub refs: Vec<u32>,
    /// `refs` with what the weight test reads of each record, in the same order (CPU only): a lookup visits ~100
    /// records to use ~10, and reading them from the 160-byte records, scattered, was a cache miss each
    pub keys: Vec<RefKey>,
}

/// A record's position, radius and normal beside its id: one 32-byte line per reference, contiguous per node.
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefKey {
    pub pos: Vec3,
    pub radius: f32,
    pub normal: Vec3,
    pub id: u32,
}

impl RefKey {
    pub fn of(r: &IcRecord, id: u32) -> RefKey {
        RefKey { pos: r.p(), radius: r.radius, normal: r.n(), id }
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct WalkStats {
    pub nodes: u32,
    pub records: u32,
}

impl Octree {
    pub fn build(records: &[IcRecord], kappa: f32) -> Octree {
        if records.is_empty() {
            return Octree {
                nodes: vec![OctNode { child_base: LEAF, ..Default::default() }],
                header: OctHeader { size: 1.0, node_count: 1, ..Default::default() },
                refs: vec![],
                keys: vec![],
            };
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for r in records {
            let s = r.support(kappa);
            lo = lo.min(r.p() - s);
            hi = hi.max(r.p() + s);
        }
        let size = (hi - lo).max_element() * 1.02 + 1e-6;
        let origin = lo - Vec3::splat(0.01 * size);
        let size = size * 1.0;
        // (cell key, record) pairs, sorted: a cell's records are then a contiguous run in record order (the order
        // the lookups sum them in). Keys pack (level, x, y, z) into a u64 (`cell_key`); sorted vectors with binary
        // searches instead of a BTreeMap and a HashSet: Sponza 512 px, 29 builds, 0.33 → 0.20 s, the same arrays
        let mut cells: Vec<(u64, u32)> = Vec::with_capacity(records.len() * 2);
        for (i, r) in records.iter().enumerate() {
            let s = r.support(kappa);
            let level =
                if s > 0.0 { ((size / (2.0 * s)).log2().floor().max(0.0) as u32).min(MAX_DEPTH) } else { MAX_DEPTH };
            let cell = size / (1u32 << level) as f32;
            let n = (1u32 << level) as i64;
            let a = ((r.p() - s - origin) / cell).floor();
            let b = ((r.p() + s - origin) / cell).floor();
            let cl = |v: f32| (v as i64).clamp(0, n - 1) as u32;
            for z in cl(a.z)..=cl(b.z) {
                for y in cl(a.y)..=cl(b.y) {
                    for x in cl(a.x)..=cl(b.x) {
                        cells.push((cell_key(level, x, y, z), i as u32));
                    }
                }
            }
        }
        cells.sort_unstable();
        // every ancestor of a non-empty cell exists; build top-down, breadth first, 8 children per inner node
        let mut exists: Vec<u64> = Vec::with_capacity(cells.len() * 4);
        let mut depth = 0;
        let mut last = u64::MAX;
        for &(k, _) in &cells {
            if k == last {
                continue;
            }
            last = k;
            let (l, x, y, z) = cell_unkey(k);
            depth = depth.max(l);
            for up in 0..=l {
                let sh = l - up;
                exists.push(cell_key(up, x >> sh, y >> sh, z >> sh));
            }
        }
        exists.sort_unstable();
        exists.dedup();
        let has = |k: u64| exists.binary_search(&k).is_ok();
        let mut nodes = vec![OctNode { child_base: LEAF, ..Default::default() }];
        let mut refs = Vec::new();
        let mut queue = std::collections::VecDeque::new();
        queue.push_back((0usize, (0u32, 0u32, 0u32, 0u32)));
        while let Some((ni, key)) = queue.pop_front() {
            let (l, x, y, z) = key;
            let k = cell_key(l, x, y, z);
            let a = cells.partition_point(|c| c.0 < k);
            let b = a + cells[a..].partition_point(|c| c.0 == k);
            nodes[ni].rec_begin = refs.len() as u32;
            nodes[ni].rec_count = (b - a) as u32;
            refs.extend(cells[a..b].iter().map(|c| c.1));
            let has_children = l < MAX_DEPTH
                && (0..8)
                    .any(|c| has(cell_key(l + 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1))));
            if has_children {
                let base = nodes.len();
                nodes[ni].child_base = base as u32;
                for c in 0..8u32 {
                    nodes.push(OctNode { child_base: LEAF, rec_begin: 0, rec_count: 0, _pad: 0 });
                    let ck = (l + 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1));
                    if has(cell_key(ck.0, ck.1, ck.2, ck.3)) {
                        queue.push_back((base + c as usize, ck));
                    }
                }
            }
        }
        let header = OctHeader {
            origin: origin.to_array(),
            size,
            node_count: nodes.len() as u32,
            ref_count: refs.len() as u32,
            depth,
            _pad: 0,
        };
        let keys = refs.iter().map(|&i| RefKey::of(&records[i as usize], i)).collect();
        Octree { header, nodes, refs, keys }
    }

    /// The walk of [`Octree::walk`] over the references' keys (`interpolate` tests weights on these and reads a
    /// record only when it is used).
    #[inline]
    pub fn walk_keys(&self, p: Vec3, mut f: impl FnMut(&RefKey)) -> WalkStats {
        let mut st = WalkStats::default();
        let mut lo = Vec3::from(self.header.origin);
        let mut size = self.header.size;
        if (p - lo).min_element() < 0.0 || (p - lo).max_element() > size {
            return st; // outside every support
        }
        let mut ni = 0usize;
        loop {
            let n = &self.nodes[ni];
            st.nodes += 1;
            let keys = &self.keys[n.rec_begin as usize..(n.rec_begin + n.rec_count) as usize];
            st.records += keys.len() as u32;
            for k in keys {
                f(k);
            }
            if n.child_base == LEAF {
                break;
            }
            size *= 0.5;
            let c = lo + Vec3::splat(size);
            let (bx, by, bz) = ((p.x >= c.x) as u32, (p.y >= c.y) as u32, (p.z >= c.z) as u32);
            lo += Vec3::new(bx as f32, by as f32, bz as f32) * size;
            ni = (n.child_base + bx + 2 * by + 4 * bz) as usize;
        }
        st
    }

    /// The stackless walk: calls `f` for every record referenced by a node on the path to `p` (the ids of
    /// [`Octree::walk_keys`], which are `refs` in order: `validate` checks it).
    #[inline]
    pub fn walk(&self, p: Vec3, mut f: impl FnMut(u32)) -> WalkStats {
        self.walk_keys(p, |k| f(k.id))
    }

    /// Structural invariants: every record is referenced at least once, children in range, CSR ranges in range.
    pub fn validate(&self, n_records: usize) -> Result<(), String> {
        let mut seen = vec![false; n_records];
        if self.keys.len() != self.refs.len() {
            return Err(format!("{} keys for {} refs", self.keys.len(), self.refs.len()));
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if n.child_base != LEAF && n.child_base as usize + 8 > self.nodes.len() {
                return Err(format!("node {i}: children out of range"));
            }
            if (n.rec_begin + n.rec_count) as usize > self.refs.len() {
                return Err(format!("node {i}: record range out of range"));
            }
            let range = n.rec_begin as usize..(n.rec_begin + n.rec_count) as usize;
            let refs = &self.refs[range.clone()];
            for &r in refs {
                *seen.get_mut(r as usize).ok_or(format!("node {i}: record {r} out of range"))? = true;
            }
            if self.keys[range].iter().zip(refs).any(|(k, &r)| k.id != r) {
                return Err(format!("node {i}: keys out of step with refs"));
            }
            // insertion order within a node: the lookups sum in walk order, and CPU and GPU must sum alike
            if let Some(w) = refs.windows(2).find(|w| w[0] >= w[1]) {
                return Err(format!("node {i}: records {} and {} out of order", w[0], w[1]));
            }
        }
        match seen.iter().position(|s| !s) {
            Some(r) => Err(format!("record {r} is in no node")),
            None => Ok(()),
        }
    }
}
