//! The sweep parameter of a point: where along the centerline the pencil of
//! section planes passes through it. Between sections `j` and `j + 1` with
//! signed plane distances `d_j ≥ 0 > d_{j+1}`, the point lies on the
//! interpolated plane at `w = d_j / (d_j − d_{j+1})`. Unlike the distance to
//! one plane, this accounts for planes that converge on the inner side of a
//! bend and spread on the outer side.
//!
//! Which part of the tube a vertex belongs to is decided along the surface,
//! not in space: each loop point lies on a mesh edge, so the edge's vertices
//! know their section, and a Dijkstra over the mesh carries that to every
//! vertex ([`section_hints`]). Coils that touch in space stay apart.

use crate::mesh::topology::Adjacency;
use crate::skeleton::Skeleton;
use nalgebra::Point3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// No hint: the vertex is not connected to any section loop.
pub const NO_SECTION: u32 = u32::MAX;

#[derive(PartialEq)]
struct Entry(f64, usize);
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// For each vertex, the section nearest to it along the surface, `#V`
/// ([`NO_SECTION`] where none is reachable). Sections in `usable` seed the
/// endpoints of the edges their loops cross.
pub fn section_hints(
    skeleton: &Skeleton,
    positions: &[Point3<f64>],
    adjacency: &Adjacency,
    usable: &[bool],
) -> Vec<u32> {
    let n = positions.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut label = vec![NO_SECTION; n];
    let mut heap = BinaryHeap::new();
    for (i, s) in skeleton.sections.iter().enumerate() {
        if !usable[i] {
            continue;
        }
        for e in &s.loop_edges {
            for &v in e {
                let v = v as usize;
                let d = (positions[v] - s.center).dot(&s.normal).abs();
                if d < dist[v] {
                    dist[v] = d;
                    label[v] = i as u32;
                    heap.push(Entry(d, v));
                }
            }
        }
    }
    while let Some(Entry(d, v)) = heap.pop() {
        if d > dist[v] {
            continue;
        }
        for &w in &adjacency.neighbors[adjacency.offsets[v]..adjacency.offsets[v + 1]] {
            let w = w as usize;
            let nd = d + (positions[w] - positions[v]).norm();
            if nd < dist[w] {
                dist[w] = nd;
                label[w] = label[v];
                heap.push(Entry(nd, w));
            }
        }
    }
    label
}

/// Finds sweep parameters near a hinted section.
pub struct SweepLocator<'a> {
    skeleton: &'a Skeleton,
}

impl<'a> SweepLocator<'a> {
    pub fn new(skeleton: &'a Skeleton) -> SweepLocator<'a> {
        SweepLocator { skeleton }
    }

    /// `(segment, weight)` with the point between sections `segment` and
    /// `segment + 1`, searched within four sections of `hint`; `None` when
    /// the point lies in no interval there.
    pub fn locate(&self, x: &Point3<f64>, hint: usize) -> Option<(usize, f64)> {
        let sk = self.skeleton;
        let n = sk.sections.len();
        let i = hint.min(n - 1);
        let d = |j: usize| (x - sk.sections[j].center).dot(&sk.sections[j].normal);
        let lo = i.saturating_sub(4);
        let hi = (i + 4).min(n - 1);
        let mut best: Option<(usize, f64, usize)> = None;
        for j in lo..hi {
            let (a, b) = (d(j), d(j + 1));
            if a >= 0.0 && b < 0.0 {
                let w = a / (a - b);
                let dist = if w < 0.5 {
                    j.abs_diff(i)
                } else {
                    (j + 1).abs_diff(i)
                };
                if best.is_none_or(|(_, _, bd)| dist < bd) {
                    best = Some((j, w, dist));
                }
            }
        }
        if let Some((j, w, _)) = best {
            return Some((j, w));
        }
        // Past an end: clamp to the end interval.
        if i <= 4 && d(0) < 0.0 {
            return Some((0, 0.0));
        }
        if i + 4 >= n - 1 && d(n - 1) >= 0.0 {
            return Some((n - 2, 1.0));
        }
        None
    }
}
