//! A bounding-volume hierarchy over a mesh's faces, shaped once and
//! refitted for every new set of positions: the broad phase of the
//! self-intersection audit ([`crate::mesh::intersect`]).
//!
//! [`FaceBvh::new`] takes face centroids (from the rest mesh) and splits
//! them at the median of the longest side, down to leaves of at most
//! [`LEAF`] faces: which faces a node holds never changes after that.
//! [`FaceBvh::overlapping_pairs`] takes the faces' boxes of one frame (as
//! a function of the face's leaf place), refits the nodes' boxes bottom-up
//! (linear in the faces) and walks the tree against itself, in parallel
//! (rayon), handing every pair of faces whose boxes overlap to a test
//! exactly once. A deformation that moves
//! neighbouring faces together (a bent tube) keeps the tree tight, so a
//! frame costs a refit instead of a rebuild.

use nalgebra::Vector3;
use rayon::prelude::*;

/// Most faces in a leaf.
pub const LEAF: usize = 8;

/// An axis-aligned box in `f32`, rounded outward from the `f64` corners
/// it is made of (`lo ≤ hi` on every axis for a real box; NaN corners
/// overlap nothing). Never smaller than the `f64` box, so a walk over these
/// boxes keeps every pair the `f64` boxes would (the caller's exact test
/// decides), at half the bytes: a frame's face boxes are ~5 MB at 200k
/// faces, two frames are audited at once in a sequence, and the walk reads
/// them many times (with `f64` boxes the one-thread audit of a 100k tube
/// took ~1.4× as long).
#[derive(Clone, Copy, Debug)]
pub struct Aabb {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

/// The box that holds nothing.
impl Default for Aabb {
    fn default() -> Aabb {
        Aabb::EMPTY
    }
}

impl Aabb {
    /// The box that holds nothing (the identity of [`Aabb::union`]).
    pub const EMPTY: Aabb = Aabb {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    /// The box from `lo` to `hi`, rounded outward to `f32`: each corner
    /// moved out by 2⁻²² of its size (plus the least normal `f32`) before
    /// the nearest `f32` is taken, which is at least one `f32` step (a
    /// rounding that went the wrong way by up to half a step is undone),
    /// and held inside the finite `f32` range on the inner side. No
    /// branches: the rounding direction is a coin toss a face, which a
    /// branch mispredicted half the time.
    pub fn around(lo: &Vector3<f64>, hi: &Vector3<f64>) -> Aabb {
        const OUT: f64 = 1.0 / (1u64 << 22) as f64;
        let least = f64::from(f32::MIN_POSITIVE);
        Aabb {
            lo: [0, 1, 2].map(|k| ((lo[k] - (lo[k].abs() * OUT + least)) as f32).min(f32::MAX)),
            hi: [0, 1, 2].map(|k| ((hi[k] + (hi[k].abs() * OUT + least)) as f32).max(-f32::MAX)),
        }
    }

    /// The box of three corners.
    pub fn of_triangle(p: &[Vector3<f64>; 3]) -> Aabb {
        Aabb::around(&p[0].inf(&p[1]).inf(&p[2]), &p[0].sup(&p[1]).sup(&p[2]))
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            lo: [0, 1, 2].map(|k| self.lo[k].min(other.lo[k])),
            hi: [0, 1, 2].map(|k| self.hi[k].max(other.hi[k])),
        }
    }

    /// Whether the boxes share a point (closed boxes; false when either has a NaN corner).
    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= other.hi[k] && other.lo[k] <= self.hi[k])
    }
}

/// Where a walk (and the audit around it) runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Threads {
    /// On rayon's workers (one big mesh: `deform`, the rest mesh).
    All,
    /// All on the calling thread: a sequence's frames already run side by
    /// side on the workers, and an audit that never waits on another
    /// thread never takes up a second frame meanwhile (whose memory it
    /// would hold) nor counts that frame's work as its own time.
    One,
}

impl Threads {
    /// The least items a parallel iterator hands one job.
    pub(crate) fn min_len(self) -> usize {
        match self {
            Threads::All => 1,
            Threads::One => usize::MAX,
        }
    }
}

/// One node: the faces `order[start..end]`; an inner node's left child is
/// the next node (pre-order), its right child `right`.
#[derive(Clone, Copy, Debug)]
struct Node {
    start: u32,
    end: u32,
    /// The right child, or [`Node::LEAF`].
    right: u32,
}

impl Node {
    const LEAF: u32 = u32::MAX;
    fn is_leaf(&self) -> bool {
        self.right == Node::LEAF
    }
}

/// The hierarchy's shape: faces in leaf order and the nodes over them.
#[derive(Clone, Debug)]
pub struct FaceBvh {
    order: Vec<u32>,
    nodes: Vec<Node>,
}

/// Below this many faces a subtree is walked on one thread.
const PARALLEL_FACES: u32 = 4096;

impl FaceBvh {
    /// A hierarchy over faces `0..centroids.len()` by their centroids
    /// (faces whose centroid is not finite go wherever the split puts them:
    /// they are only slower, never missed).
    pub fn new(centroids: &[Vector3<f64>]) -> FaceBvh {
        let mut order: Vec<u32> = (0..centroids.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * centroids.len() / LEAF + 1);
        if !order.is_empty() {
            split(centroids, &mut order, 0, &mut nodes);
        }
        FaceBvh { order, nodes }
    }

    /// The faces in leaf order: `order()[i]` is the face at leaf place `i`
    /// (neighbouring places hold neighbouring faces).
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Number of nodes (node `0` is the root; see [`FaceBvh::node_faces`]).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The leaf places of node `i`'s faces (a range of [`FaceBvh::order`]).
    pub fn node_faces(&self, i: u32) -> std::ops::Range<usize> {
        let n = self.nodes[i as usize];
        n.start as usize..n.end as usize
    }

    /// Node `i`'s two children (each after `i`: a parent comes before its
    /// children), or `None` for a leaf.
    pub fn node_children(&self, i: u32) -> Option<(u32, u32)> {
        let n = self.nodes[i as usize];
        (!n.is_leaf()).then_some((i + 1, n.right))
    }

    /// Every pair of faces `(f, g)`, `f < g` (face numbers), whose boxes
    /// overlap and which pass `test`, sorted. `face_box(i)` and
    /// `test(i, j)` take leaf places (see [`FaceBvh::order`]);
    /// `no_pair_within(node)` may say that no two faces of a node pass
    /// `test` (a certificate, such as [`super::embedded`]'s), and the walk
    /// then skips the pairs within that node.
    pub fn overlapping_pairs<B, T, S>(
        &self,
        face_box: B,
        test: T,
        no_pair_within: S,
        threads: Threads,
    ) -> Vec<(u32, u32)>
    where
        B: Fn(usize) -> Aabb + Sync,
        T: Fn(usize, usize) -> bool + Sync,
        S: Fn(u32) -> bool + Sync,
    {
        if self.nodes.is_empty() {
            return Vec::new();
        }
        let walk = Walk {
            bvh: self,
            node_boxes: self.refit(&face_box, threads),
            face_box,
            test,
            no_pair_within,
            parallel_faces: match threads {
                Threads::All => PARALLEL_FACES,
                Threads::One => u32::MAX,
            },
        };
        let mut pairs = walk.within(0);
        match threads {
            Threads::All => pairs.par_sort_unstable(),
            Threads::One => pairs.sort_unstable(),
        }
        pairs
    }

    /// Every node's box from the faces' boxes: leaves from their faces,
    /// inner nodes from their children (children come after their parent).
    fn refit(&self, face_box: &(impl Fn(usize) -> Aabb + Sync), threads: Threads) -> Vec<Aabb> {
        self.from_leaves_up(
            |faces| faces.fold(Aabb::EMPTY, |b, i| b.union(&face_box(i))),
            |l, r| l.union(r),
            threads.min_len(),
        )
    }

    /// A value per node (indexed by node): each leaf's from its faces' leaf
    /// places (`leaf`, nodes in parallel, at least `min_len` a job), each
    /// inner node's from its children's (`join(left, right)`).
    pub fn from_leaves_up<V: Copy + Default + Send>(
        &self,
        leaf: impl Fn(std::ops::Range<usize>) -> V + Sync,
        join: impl Fn(&V, &V) -> V,
        min_len: usize,
    ) -> Vec<V> {
        let mut out: Vec<V> = self
            .nodes
            .par_iter()
            .with_min_len(min_len)
            .map(|n| {
                if n.is_leaf() {
                    leaf(n.start as usize..n.end as usize)
                } else {
                    V::default()
                }
            })
            .collect();
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            if !n.is_leaf() {
                out[i] = join(&out[i + 1], &out[n.right as usize]);
            }
        }
        out
    }
}

/// Builds the subtree over `order[..]` (which starts at `offset` in the whole
/// order) into `nodes`, pre-order; returns its root's index.
fn split(centroids: &[Vector3<f64>], order: &mut [u32], offset: u32, nodes: &mut Vec<Node>) -> u32 {
    let here = nodes.len() as u32;
    let end = offset + order.len() as u32;
    nodes.push(Node {
        start: offset,
        end,
        right: Node::LEAF,
    });
    if order.len() <= LEAF {
        return here;
    }
    let (lo, hi) = order.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), &f| {
            let c = centroids[f as usize];
            (lo.inf(&c), hi.sup(&c))
        },
    );
    let side = hi - lo;
    let axis = (0..3)
        .max_by(|&a, &b| side[a].total_cmp(&side[b]))
        .unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
    });
    let (left, right) = order.split_at_mut(mid);
    if order_len_is_large(left.len() + right.len()) {
        // The halves in parallel, each into nodes of its own, then appended
        // with their child indices shifted (the same tree as one thread builds).
        let build = |part: &mut [u32], at: u32| {
            let mut own = Vec::with_capacity(2 * part.len() / LEAF + 1);
            split(centroids, part, at, &mut own);
            own
        };
        let (l, r) = rayon::join(|| build(left, offset), || build(right, offset + mid as u32));
        let append = |nodes: &mut Vec<Node>, part: Vec<Node>| -> u32 {
            let base = nodes.len() as u32;
            nodes.extend(part.into_iter().map(|mut n| {
                if !n.is_leaf() {
                    n.right += base;
                }
                n
            }));
            base
        };
        append(nodes, l);
        let r = append(nodes, r);
        nodes[here as usize].right = r;
        return here;
    }
    split(centroids, left, offset, nodes);
    let r = split(centroids, right, offset + mid as u32, nodes);
    nodes[here as usize].right = r;
    here
}

/// Whether a subtree over this many faces is built on two threads.
fn order_len_is_large(faces: usize) -> bool {
    faces >= 1 << 16
}

/// One frame's walk of the tree against itself.
struct Walk<'a, B, T, S> {
    bvh: &'a FaceBvh,
    node_boxes: Vec<Aabb>,
    face_box: B,
    test: T,
    no_pair_within: S,
    /// Below this many faces a subtree is walked on one thread.
    parallel_faces: u32,
}

impl<B, T, S> Walk<'_, B, T, S>
where
    B: Fn(usize) -> Aabb + Sync,
    T: Fn(usize, usize) -> bool + Sync,
    S: Fn(u32) -> bool + Sync,
{
    fn node(&self, i: u32) -> Node {
        self.bvh.nodes[i as usize]
    }

    /// The pairs within node `i`'s faces.
    fn within(&self, i: u32) -> Vec<(u32, u32)> {
        let n = self.node(i);
        if (self.no_pair_within)(i) {
            return Vec::new();
        }
        if n.is_leaf() {
            let mut hits = Vec::new();
            let mut boxes = [Aabb::EMPTY; LEAF];
            let m = (n.end - n.start) as usize;
            for (k, b) in boxes[..m].iter_mut().enumerate() {
                *b = (self.face_box)(n.start as usize + k);
            }
            for a in 0..m {
                for b in a + 1..m {
                    if boxes[a].overlaps(&boxes[b]) {
                        self.pair(n.start + a as u32, n.start + b as u32, &mut hits);
                    }
                }
            }
            return hits;
        }
        let (l, r) = (i + 1, n.right);
        if n.end - n.start >= self.parallel_faces {
            let ((mut a, b), c) = rayon::join(
                || rayon::join(|| self.within(l), || self.within(r)),
                || self.between(l, r),
            );
            a.extend(b);
            a.extend(c);
            a
        } else {
            let mut a = self.within(l);
            a.extend(self.within(r));
            a.extend(self.between(l, r));
            a
        }
    }

    /// The pairs with one face in node `a` and one in node `b` (disjoint nodes).
    fn between(&self, a: u32, b: u32) -> Vec<(u32, u32)> {
        let mut hits = Vec::new();
        self.between_into(a, b, &mut hits);
        hits
    }

    fn between_into(&self, a: u32, b: u32, hits: &mut Vec<(u32, u32)>) {
        let (ba, bb) = (&self.node_boxes[a as usize], &self.node_boxes[b as usize]);
        if !ba.overlaps(bb) {
            return;
        }
        let (na, nb) = (self.node(a), self.node(b));
        if na.is_leaf() && nb.is_leaf() {
            // Only the faces that reach into the other leaf's box.
            let mut near_b = [(0u32, Aabb::EMPTY); LEAF];
            let mut m = 0;
            for j in nb.start..nb.end {
                let bj = (self.face_box)(j as usize);
                if bj.overlaps(ba) {
                    near_b[m] = (j, bj);
                    m += 1;
                }
            }
            if m == 0 {
                return;
            }
            for i in na.start..na.end {
                let bi = (self.face_box)(i as usize);
                if bi.overlaps(bb) {
                    for (j, bj) in &near_b[..m] {
                        if bi.overlaps(bj) {
                            self.pair(i, *j, hits);
                        }
                    }
                }
            }
            return;
        }
        // Open the bigger node (a leaf never).
        let open_a = !na.is_leaf() && (nb.is_leaf() || na.end - na.start >= nb.end - nb.start);
        let (open, keep, n) = if open_a { (a, b, na) } else { (b, a, nb) };
        let (l, r) = (open + 1, n.right);
        if n.end - n.start >= self.parallel_faces {
            let (x, y) = rayon::join(|| self.between(l, keep), || self.between(r, keep));
            hits.extend(x);
            hits.extend(y);
        } else {
            self.between_into(l, keep, hits);
            self.between_into(r, keep, hits);
        }
    }

    /// Tests the faces at leaf places `i` and `j` (whose boxes overlap).
    fn pair(&self, i: u32, j: u32, hits: &mut Vec<(u32, u32)>) {
        if (self.test)(i as usize, j as usize) {
            let (f, g) = (self.bvh.order[i as usize], self.bvh.order[j as usize]);
            hits.push((f.min(g), f.max(g)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Boxes of unit cubes at pseudo-random integer corners: the walk finds
    /// exactly the overlapping pairs a quadratic loop finds.
    #[test]
    fn walk_finds_every_overlapping_pair_once() {
        let mut rng = crate::util::splitmix::SplitMix64::new(7);
        for n in [0usize, 1, 2, 9, 100, 3000, 9000] {
            let corner = |rng: &mut crate::util::splitmix::SplitMix64| {
                Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 40.0
            };
            let corners: Vec<(Vector3<f64>, Vector3<f64>)> = (0..n)
                .map(|_| {
                    let lo = corner(&mut rng);
                    (lo, lo + Vector3::repeat(1.0 + rng.uniform()))
                })
                .collect();
            let boxes: Vec<Aabb> = corners
                .iter()
                .map(|(lo, hi)| Aabb::around(lo, hi))
                .collect();
            let centroids: Vec<Vector3<f64>> =
                corners.iter().map(|(lo, hi)| (lo + hi) / 2.0).collect();
            let bvh = FaceBvh::new(&centroids);
            // Refit for boxes moved from where the tree was shaped: still every pair.
            let moved: Vec<Aabb> = corners
                .iter()
                .enumerate()
                .map(|(i, (lo, hi))| {
                    let d = Vector3::new((i % 7) as f64, 0.0, -((i % 3) as f64));
                    Aabb::around(&(lo + d), &(hi + d))
                })
                .collect();
            for set in [&boxes, &moved] {
                let order = bvh.order();
                let walk = |threads| {
                    bvh.overlapping_pairs(
                        |i| set[order[i] as usize],
                        |i, j| !(order[i] + order[j]).is_multiple_of(5),
                        |_| false,
                        threads,
                    )
                };
                let found = walk(Threads::All);
                assert_eq!(walk(Threads::One), found, "{n} boxes, one thread");
                let mut expected = Vec::new();
                for f in 0..n {
                    for g in f + 1..n {
                        if set[f].overlaps(&set[g]) && !(f + g).is_multiple_of(5) {
                            expected.push((f as u32, g as u32));
                        }
                    }
                }
                assert_eq!(found, expected, "{n} boxes");
            }
        }
    }

    /// A node said to hold no pair loses exactly the pairs within it.
    #[test]
    fn a_skipped_node_loses_only_its_own_pairs() {
        let mut rng = crate::util::splitmix::SplitMix64::new(3);
        let corners: Vec<Vector3<f64>> = (0..2000)
            .map(|_| Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 20.0)
            .collect();
        let boxes: Vec<Aabb> = corners
            .iter()
            .map(|lo| Aabb::around(lo, &(lo + Vector3::repeat(1.5))))
            .collect();
        let centroids: Vec<Vector3<f64>> = corners
            .iter()
            .map(|lo| lo + Vector3::repeat(0.75))
            .collect();
        let bvh = FaceBvh::new(&centroids);
        let order = bvh.order();
        let all = bvh.overlapping_pairs(
            |i| boxes[order[i] as usize],
            |_, _| true,
            |_| false,
            Threads::All,
        );
        // Skip the root's left child and a leaf under its right child.
        let (left, right) = bvh.node_children(0).unwrap();
        let mut leaf = right;
        while let Some((l, _)) = bvh.node_children(leaf) {
            leaf = l;
        }
        let skipped = [bvh.node_faces(left), bvh.node_faces(leaf)];
        let place: Vec<usize> = {
            let mut p = vec![0; order.len()];
            for (i, &f) in order.iter().enumerate() {
                p[f as usize] = i;
            }
            p
        };
        let inside = |f: u32, g: u32| {
            skipped
                .iter()
                .any(|r| r.contains(&place[f as usize]) && r.contains(&place[g as usize]))
        };
        let expected: Vec<(u32, u32)> = all
            .iter()
            .copied()
            .filter(|&(f, g)| !inside(f, g))
            .collect();
        assert!(expected.len() < all.len());
        for threads in [Threads::All, Threads::One] {
            let found = bvh.overlapping_pairs(
                |i| boxes[order[i] as usize],
                |_, _| true,
                |n| n == left || n == leaf,
                threads,
            );
            assert_eq!(found, expected);
        }
    }

    /// A tree big enough to be built on two threads has the shape one thread
    /// builds: pre-order, children after their parent, leaves covering the
    /// faces once, in order.
    #[test]
    fn parallel_build_is_a_valid_preorder_tree() {
        let mut rng = crate::util::splitmix::SplitMix64::new(9);
        let n = 200_000;
        let centroids: Vec<Vector3<f64>> = (0..n)
            .map(|_| Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect();
        let bvh = FaceBvh::new(&centroids);
        let mut seen = bvh.order().to_vec();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(i, &f)| f as usize == i));
        let mut covered = 0;
        for (i, node) in bvh.nodes.iter().enumerate() {
            if node.is_leaf() {
                assert_eq!(node.start, covered, "leaves in order");
                covered = node.end;
                assert!((node.end - node.start) as usize <= LEAF);
            } else {
                let (l, r) = (bvh.nodes[i + 1], bvh.nodes[node.right as usize]);
                assert!(node.right as usize > i + 1);
                assert_eq!(
                    (l.start, l.end, r.start, r.end),
                    (node.start, l.end, l.end, node.end)
                );
            }
        }
        assert_eq!(covered as usize, n);
    }

    #[test]
    fn nan_boxes_overlap_nothing() {
        let b = Aabb::around(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::repeat(1.0));
        assert!(!b.overlaps(&b));
        let unit = Aabb::around(&Vector3::zeros(), &Vector3::repeat(1.0));
        assert!(!b.overlaps(&unit) && !unit.overlaps(&b) && unit.overlaps(&unit));
    }

    /// The `f32` box holds the `f64` box it rounds: boxes a hair apart in
    /// `f64` may touch in `f32`, boxes that touch in `f64` always do; at
    /// any scale, including zero, subnormal and beyond the `f32` range.
    #[test]
    fn rounded_boxes_hold_their_f64_corners() {
        let mut rng = crate::util::splitmix::SplitMix64::new(11);
        for i in 0..20_000 {
            let scale = [1e3, 1.0, 1e-30, 1e-42, 1e39, 1e300][i % 6];
            let lo = (Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())
                - Vector3::repeat(0.5))
                * scale;
            let lo = if i % 12 == 0 { Vector3::zeros() } else { lo };
            let hi = lo + Vector3::repeat(rng.uniform() * 1e-3 * scale);
            let b = Aabb::around(&lo, &hi);
            for k in 0..3 {
                assert!(f64::from(b.lo[k]) <= lo[k] && f64::from(b.hi[k]) >= hi[k]);
            }
            // A box touching this one's far corner in f64 overlaps in f32.
            let touching = Aabb::around(&hi, &(hi + Vector3::repeat(1e-9)));
            assert!(b.overlaps(&touching));
        }
    }
}
