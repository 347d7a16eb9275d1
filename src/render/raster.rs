//! The rasterizer: vertices to camera space, triangles clipped (near plane and
//! a guard band) and snapped to a fixed-point grid of 1/256 pixel, binned
//! into 32 × 32 pixel tiles, and rasterized tile by tile in parallel with a
//! per-sample z-buffer.
//!
//! Coverage is exact and watertight: integer edge functions with a strict
//! tie-break rule (an edge owns the samples exactly on it when it runs
//! downwards, or leftwards when horizontal), so a sample on an edge shared by
//! two triangles belongs to exactly one of them.
//!
//! Shading is done once per distinct triangle per pixel (as in MSAA), at the
//! centroid of that triangle's samples in the pixel, which always lies inside
//! the triangle. The shading point is found by intersecting the ray through
//! it with the original (unclipped) triangle, which gives the exact position,
//! camera-space distance and perspective-correct barycentrics.
//!
//! Every stage either maps independent items in order or sums in a fixed
//! order, so the result does not depend on the number of threads.

use super::camera::Proj;
use super::colormap::srgb_to_linear;
use super::overlay::{self, OverlayStyle, Segment};
use super::shade::{dot, normalize, Shader};
use super::Filter;
use nalgebra::Point3;
use rayon::prelude::*;

/// Tile edge in pixels.
pub(crate) const TILE: i32 = 32;
/// Sub-pixel precision of snapped vertices: 1/256 pixel.
const SUB: i64 = 256;
/// Guard band beyond the image on each side, in pixels; triangles reaching
/// further are clipped.
const GUARD: f64 = 4096.0;
/// Id of "no triangle" in the id buffer.
const NONE: u32 = u32::MAX;

/// Per-vertex albedo.
pub(crate) enum Albedo {
    Constant([f32; 3]),
    PerVertex(Vec<[f32; 3]>),
    /// Unlit world normals, encoded as a normal map (`½ n + ½`, sRGB).
    Normals,
}

/// What shading needs, per vertex and per frame.
pub(crate) struct ShadeData<'a> {
    pub(crate) triangles: &'a [[u32; 3]],
    pub(crate) cam_pos: Vec<[f32; 3]>,
    pub(crate) cam_nrm: Vec<[f32; 3]>,
    pub(crate) albedo: Albedo,
    pub(crate) shader: Shader,
    /// Columns: camera x, y, z axes in world space.
    pub(crate) world_from_camera: [[f32; 3]; 3],
    pub(crate) proj: Proj,
}

/// A shaded surface point.
#[derive(Clone, Copy)]
struct Shaded {
    rgb: [f32; 3],
    normal: [f32; 3],
    depth: f32,
}

#[inline]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl ShadeData<'_> {
    /// Shade triangle `id` where the ray through raster point `(sx, sy)` meets it.
    fn shade(&self, id: u32, sx: f32, sy: f32) -> Shaded {
        let [i0, i1, i2] = self.triangles[id as usize].map(|i| i as usize);
        let (p0, p1, p2) = (self.cam_pos[i0], self.cam_pos[i1], self.cam_pos[i2]);
        let pr = &self.proj;
        let u = (sx - pr.cx as f32) / pr.f as f32;
        let v = -(sy - pr.cy as f32) / pr.f as f32;
        let (origin, dir) = if pr.perspective {
            ([0.0, 0.0, 0.0], [u, v, -1.0])
        } else {
            ([u, v, 0.0], [0.0, 0.0, -1.0])
        };
        let e1 = sub(p1, p0);
        let e2 = sub(p2, p0);
        let mut ng = cross(e1, e2);
        let denom = dot(ng, dir);
        let t = dot(ng, sub(p0, origin)) / denom;
        let p = if t.is_finite() {
            [0, 1, 2].map(|c| origin[c] + t * dir[c])
        } else {
            [0, 1, 2].map(|c| (p0[c] + p1[c] + p2[c]) / 3.0)
        };
        // Barycentrics of p.
        let q = sub(p, p0);
        let (d00, d01, d11) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let (d20, d21) = (dot(q, e1), dot(q, e2));
        let den = d00 * d11 - d01 * d01;
        let (mut b1, mut b2) = if den > 0.0 {
            ((d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den)
        } else {
            (1.0 / 3.0, 1.0 / 3.0)
        };
        let mut b0 = 1.0 - b1 - b2;
        b0 = b0.max(0.0);
        b1 = b1.max(0.0);
        b2 = b2.max(0.0);
        let s = b0 + b1 + b2;
        let (b0, b1, b2) = if s > 0.0 {
            (b0 / s, b1 / s, b2 / s)
        } else {
            (1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0)
        };
        let depth = if pr.perspective {
            dot(p, p).sqrt()
        } else {
            -p[2]
        };
        let (n0, n1, n2) = (self.cam_nrm[i0], self.cam_nrm[i1], self.cam_nrm[i2]);
        let mut n = normalize([0, 1, 2].map(|c| b0 * n0[c] + b1 * n1[c] + b2 * n2[c]));
        ng = normalize(ng);
        if dot(n, n) == 0.0 {
            n = ng;
        }
        // Two-sided: a back face is shaded with its normal turned to the viewer.
        let back = denom > 0.0;
        if back {
            n = n.map(|x| -x);
        }
        let side = if back { self.shader.back_face } else { 1.0 };
        let view = normalize(dir.map(|x| -x));
        let w = &self.world_from_camera;
        let nw = [0, 1, 2].map(|r| w[0][r] * n[0] + w[1][r] * n[1] + w[2][r] * n[2]);
        let rgb = match &self.albedo {
            Albedo::Constant(c) => self.shader.radiance(c.map(|x| x * side), n, view),
            Albedo::PerVertex(cols) => {
                let (c0, c1, c2) = (cols[i0], cols[i1], cols[i2]);
                let c = [0, 1, 2].map(|k| (b0 * c0[k] + b1 * c1[k] + b2 * c2[k]) * side);
                self.shader.radiance(c, n, view)
            }
            Albedo::Normals => nw.map(|x| srgb_to_linear((0.5 * x + 0.5).clamp(0.0, 1.0))),
        };
        Shaded {
            rgb,
            normal: nw,
            depth,
        }
    }
}

impl ShadeData<'_> {
    /// Where the ray through raster point `(sx, sy)` (a pixel centre) meets
    /// the plane of triangle `id`: the distance, and whether the point lies
    /// inside the triangle. `None` when the ray runs along the plane.
    fn centre_hit(&self, id: u32, sx: f32, sy: f32) -> Option<(f32, bool)> {
        let [i0, i1, i2] = self.triangles[id as usize].map(|i| i as usize);
        let (p0, p1, p2) = (self.cam_pos[i0], self.cam_pos[i1], self.cam_pos[i2]);
        let pr = &self.proj;
        let u = (sx - pr.cx as f32) / pr.f as f32;
        let v = -(sy - pr.cy as f32) / pr.f as f32;
        let (origin, dir) = if pr.perspective {
            ([0.0, 0.0, 0.0], [u, v, -1.0])
        } else {
            ([u, v, 0.0], [0.0, 0.0, -1.0])
        };
        let ng = cross(sub(p1, p0), sub(p2, p0));
        let t = dot(ng, sub(p0, origin)) / dot(ng, dir);
        if !t.is_finite() {
            return None;
        }
        let p = [0, 1, 2].map(|c| origin[c] + t * dir[c]);
        // Inside when p is on the inner side of all three edges (relative to ng).
        let tol = -1e-6 * dot(ng, ng);
        let inside = [(p0, p1), (p1, p2), (p2, p0)]
            .iter()
            .all(|&(a, b)| dot(cross(sub(b, a), sub(p, a)), ng) >= tol);
        let depth = if pr.perspective {
            dot(p, p).sqrt()
        } else {
            -p[2]
        };
        Some((depth, inside))
    }

    /// Camera-space distance of the corners of triangle `id`, (min, max).
    fn corner_depths(&self, id: u32) -> (f32, f32) {
        let d = self.triangles[id as usize].map(|i| {
            let q = self.cam_pos[i as usize];
            if self.proj.perspective {
                dot(q, q).sqrt()
            } else {
                -q[2]
            }
        });
        (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
    }
}

/// A triangle (or a piece of one, after clipping) ready for rasterization.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tri {
    /// Edge functions `A·X + B·Y + C` over fixed-point sample positions,
    /// with the tie-break folded into C: a sample is inside when all three are ≥ 0.
    edge: [[i64; 3]; 3],
    /// Depth key plane: `k0 + ka (x − x0) + kb (y − y0)` in raster pixels.
    x0: f64,
    y0: f64,
    k0: f64,
    ka: f64,
    kb: f64,
    /// Inclusive pixel bounding box.
    pub(crate) bbox: [i32; 4],
    /// The original triangle.
    id: u32,
}

/// Snap a raster coordinate to the fixed-point grid.
#[inline]
fn snap(v: f64) -> i64 {
    (v * SUB as f64).round() as i64
}

/// Build the raster triangle from snapped vertices `(xs, ys)` and depth keys.
fn setup_tri(fx: [i64; 3], fy: [i64; 3], keys: [f64; 3], id: u32, limit: [i32; 4]) -> Option<Tri> {
    let area = (fx[1] - fx[0]) * (fy[2] - fy[0]) - (fx[2] - fx[0]) * (fy[1] - fy[0]);
    if area == 0 {
        return None;
    }
    let order = if area > 0 { [0, 1, 2] } else { [0, 2, 1] };
    let xs = order.map(|k| fx[k]);
    let ys = order.map(|k| fy[k]);
    let ks = order.map(|k| keys[k]);
    let min_x = xs[0].min(xs[1]).min(xs[2]);
    let max_x = xs[0].max(xs[1]).max(xs[2]);
    let min_y = ys[0].min(ys[1]).min(ys[2]);
    let max_y = ys[0].max(ys[1]).max(ys[2]);
    let bbox = [
        (min_x.div_euclid(SUB) as i32).max(limit[0]),
        (min_y.div_euclid(SUB) as i32).max(limit[1]),
        (max_x.div_euclid(SUB) as i32).min(limit[2]),
        (max_y.div_euclid(SUB) as i32).min(limit[3]),
    ];
    if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
        return None;
    }
    let mut edge = [[0i64; 3]; 3];
    for (e, (a, b)) in [(0usize, 1usize), (1, 2), (2, 0)].into_iter().enumerate() {
        let (dx, dy) = (xs[b] - xs[a], ys[b] - ys[a]);
        let owned = dy > 0 || (dy == 0 && dx < 0);
        edge[e] = [
            ys[a] - ys[b],
            xs[b] - xs[a],
            xs[a] * ys[b] - ys[a] * xs[b] + i64::from(owned) - 1,
        ];
    }
    let s = 1.0 / SUB as f64;
    let (x0, y0) = (xs[0] as f64 * s, ys[0] as f64 * s);
    let (x1, y1) = (xs[1] as f64 * s - x0, ys[1] as f64 * s - y0);
    let (x2, y2) = (xs[2] as f64 * s - x0, ys[2] as f64 * s - y0);
    let (k1, k2) = (ks[1] - ks[0], ks[2] - ks[0]);
    let inv_d = 1.0 / (x1 * y2 - x2 * y1);
    Some(Tri {
        edge,
        x0,
        y0,
        k0: ks[0],
        ka: (k1 * y2 - k2 * y1) * inv_d,
        kb: (x1 * k2 - x2 * k1) * inv_d,
        bbox,
        id,
    })
}

/// Sutherland–Hodgman clipping of a convex polygon in homogeneous raster
/// coordinates against `plane(v) ≥ 0`.
fn clip_polygon(poly: &[[f64; 4]], plane: impl Fn(&[f64; 4]) -> f64) -> Vec<[f64; 4]> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (plane(&a), plane(&b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push([0, 1, 2, 3].map(|c| a[c] + t * (b[c] - a[c])));
        }
    }
    out
}

/// Everything fixed for one image: size, samples, filter, projection.
pub(crate) struct Target {
    pub(crate) width: i32,
    pub(crate) height: i32,
    pub(crate) filter: Filter,
    /// Sample offsets inside the pixel in 1/256 pixel.
    pub(crate) offsets: Vec<(i64, i64)>,
    pub(crate) near: f64,
    pub(crate) two_sided: bool,
    /// Background, premultiplied.
    pub(crate) background: [f32; 4],
}

impl Target {
    /// Pixels beyond the tile that a pixel's filter reads.
    pub(crate) fn apron(&self) -> i32 {
        match self.filter {
            Filter::Box => 0,
            Filter::Tent => 1,
        }
    }

    /// The clip planes, `plane(v) ≥ 0` inside: near, then the guard band
    /// left, right, top, bottom.
    fn plane(&self, k: usize, v: &[f64; 4]) -> f64 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        match k {
            0 => v[3] - self.near,
            1 => v[0] + GUARD * v[2],
            2 => (w + GUARD) * v[2] - v[0],
            3 => v[1] + GUARD * v[2],
            _ => (h + GUARD) * v[2] - v[1],
        }
    }
}

/// Sample positions in [0, 1)² for `n` samples per pixel, snapped to 1/256:
/// the centre for 1, a rotated grid for 4, an n-rooks stratified grid for
/// k² samples, and the R2 low-discrepancy sequence otherwise.
pub(crate) fn sample_offsets(n: u32) -> Vec<(i64, i64)> {
    let pts: Vec<(f64, f64)> = match n {
        1 => vec![(0.5, 0.5)],
        4 => vec![
            (0.375, 0.125),
            (0.875, 0.375),
            (0.125, 0.625),
            (0.625, 0.875),
        ],
        _ => {
            let k = (f64::from(n).sqrt().round()) as u32;
            if k * k == n {
                let kf = f64::from(k);
                (0..k)
                    .flat_map(|j| {
                        (0..k).map(move |i| {
                            let (i, j) = (f64::from(i), f64::from(j));
                            ((i + (j + 0.5) / kf) / kf, (j + (i + 0.5) / kf) / kf)
                        })
                    })
                    .collect()
            } else {
                let (a1, a2) = (0.754_877_666_246_692_7, 0.569_840_290_998_053_3);
                (0..n)
                    .map(|i| {
                        let i = f64::from(i);
                        ((0.5 + a1 * i).fract(), (0.5 + a2 * i).fract())
                    })
                    .collect()
            }
        }
    };
    pts.into_iter()
        .map(|(x, y)| {
            let q = |v: f64| ((v * SUB as f64).round() as i64).clamp(0, SUB - 1);
            (q(x), q(y))
        })
        .collect()
}

/// A vertex projected once per frame: homogeneous raster coordinates, which
/// clip planes it is outside of (bit k for plane k), and, when inside all of
/// them, its snapped raster position and depth key.
#[derive(Clone, Copy)]
struct ClipVertex {
    clip: [f64; 4],
    outside: u8,
}

/// A snapped vertex inside all clip planes: fixed-point raster position and depth key.
#[derive(Clone, Copy, Default)]
pub(crate) struct Snapped {
    fx: i32,
    fy: i32,
    key: f64,
}

/// A triangle that reaches the image: its pixel bounding box, and either the
/// original triangle `id` (set up per tile from its snapped vertices) or a
/// piece of it after clipping, in `Triangles::clipped`.
#[derive(Clone, Copy)]
pub(crate) struct Entry {
    pub(crate) bbox: [i32; 4],
    id: u32,
    clipped: u32,
}

/// The triangles of a frame, ready to bin and rasterize.
pub(crate) struct Triangles {
    pub(crate) entries: Vec<Entry>,
    clipped: Vec<Tri>,
    snapped: Vec<Snapped>,
    limit: [i32; 4],
}

impl Triangles {
    /// The raster triangle of `entry`; `None` if it covers no area.
    #[inline]
    fn get(&self, entry: &Entry, triangles: &[[u32; 3]]) -> Option<Tri> {
        if entry.clipped != NONE {
            return Some(self.clipped[entry.clipped as usize]);
        }
        let v = triangles[entry.id as usize].map(|i| self.snapped[i as usize]);
        setup_tri(
            v.map(|q| i64::from(q.fx)),
            v.map(|q| i64::from(q.fy)),
            v.map(|q| q.key),
            entry.id,
            self.limit,
        )
    }
}

/// Project every vertex once, then cull, clip and bound every triangle, in
/// triangle order.
pub(crate) fn setup_triangles(
    target: &Target,
    proj: &Proj,
    cam_pos: &[[f32; 3]],
    cam_pos64: &[[f64; 3]],
    triangles: &[[u32; 3]],
) -> Triangles {
    let a = target.apron();
    let limit = [-a, -a, target.width - 1 + a, target.height - 1 + a];
    let (verts, snapped): (Vec<ClipVertex>, Vec<Snapped>) = cam_pos64
        .par_iter()
        .map(|p| {
            let clip = proj.clip(p);
            let outside = (0..5).fold(0u8, |o, k| {
                o | (u8::from(target.plane(k, &clip) < 0.0) << k)
            });
            let snapped = if outside == 0 {
                Snapped {
                    fx: snap(clip[0] / clip[2]) as i32,
                    fy: snap(clip[1] / clip[2]) as i32,
                    key: proj.key(clip[3]),
                }
            } else {
                Snapped::default()
            };
            (ClipVertex { clip, outside }, snapped)
        })
        .unzip();
    const CHUNK: usize = 8192;
    let chunks: Vec<(Vec<Entry>, Vec<Tri>)> = triangles
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut entries = Vec::with_capacity(chunk.len());
            let mut clipped = Vec::new();
            for (k, t) in chunk.iter().enumerate() {
                let id = (c * CHUNK + k) as u32;
                let [i0, i1, i2] = t.map(|i| i as usize);
                let v = [verts[i0], verts[i1], verts[i2]];
                if v[0].outside & v[1].outside & v[2].outside != 0 {
                    continue;
                }
                if !target.two_sided {
                    let (p0, p1, p2) = (cam_pos[i0], cam_pos[i1], cam_pos[i2]);
                    let ng = cross(sub(p1, p0), sub(p2, p0));
                    let front = if proj.perspective {
                        dot(ng, p0) < 0.0
                    } else {
                        ng[2] > 0.0
                    };
                    if !front {
                        continue;
                    }
                }
                if v[0].outside | v[1].outside | v[2].outside == 0 {
                    let q = [snapped[i0], snapped[i1], snapped[i2]];
                    let fx = q.map(|q| i64::from(q.fx));
                    let fy = q.map(|q| i64::from(q.fy));
                    let area =
                        (fx[1] - fx[0]) * (fy[2] - fy[0]) - (fx[2] - fx[0]) * (fy[1] - fy[0]);
                    if area == 0 {
                        continue;
                    }
                    let bbox = [
                        (fx[0].min(fx[1]).min(fx[2]).div_euclid(SUB) as i32).max(limit[0]),
                        (fy[0].min(fy[1]).min(fy[2]).div_euclid(SUB) as i32).max(limit[1]),
                        (fx[0].max(fx[1]).max(fx[2]).div_euclid(SUB) as i32).min(limit[2]),
                        (fy[0].max(fy[1]).max(fy[2]).div_euclid(SUB) as i32).min(limit[3]),
                    ];
                    if bbox[0] <= bbox[2] && bbox[1] <= bbox[3] {
                        entries.push(Entry {
                            bbox,
                            id,
                            clipped: NONE,
                        });
                    }
                    continue;
                }
                let mut poly = v.map(|q| q.clip).to_vec();
                for k in 0..5 {
                    poly = clip_polygon(&poly, |q| target.plane(k, q));
                    if poly.len() < 3 {
                        break;
                    }
                }
                if poly.len() < 3 {
                    continue;
                }
                let r: Vec<(i64, i64, f64)> = poly
                    .iter()
                    .map(|q| (snap(q[0] / q[2]), snap(q[1] / q[2]), proj.key(q[3])))
                    .collect();
                for k in 1..r.len() - 1 {
                    let (p, q, s) = (r[0], r[k], r[k + 1]);
                    let tri =
                        setup_tri([p.0, q.0, s.0], [p.1, q.1, s.1], [p.2, q.2, s.2], id, limit);
                    if let Some(tri) = tri {
                        entries.push(Entry {
                            bbox: tri.bbox,
                            id,
                            clipped: clipped.len() as u32,
                        });
                        clipped.push(tri);
                    }
                }
            }
            (entries, clipped)
        })
        .collect();
    let total: usize = chunks.iter().map(|c| c.0.len()).sum();
    let mut out = Triangles {
        entries: Vec::with_capacity(total),
        clipped: Vec::new(),
        snapped,
        limit,
    };
    for (entries, clipped) in chunks {
        let offset = out.clipped.len() as u32;
        out.entries.extend(entries.into_iter().map(|mut e| {
            if e.clipped != NONE {
                e.clipped += offset;
            }
            e
        }));
        out.clipped.extend(clipped);
    }
    out
}

/// Tiles of the image and, per tile, the indices of the items touching it
/// (in item order): tile t holds `items[start[t]..start[t + 1]]`.
pub(crate) struct Bins {
    pub(crate) tiles_x: i32,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Bins {
    /// Bin items by their inclusive pixel bounding boxes widened by `apron`
    /// (a counting sort: count per tile, then fill).
    pub(crate) fn new(
        width: i32,
        height: i32,
        bboxes: impl Iterator<Item = [i32; 4]> + Clone,
        apron: i32,
    ) -> Bins {
        let tiles_x = (width + TILE - 1) / TILE;
        let tiles_y = (height + TILE - 1) / TILE;
        let range = |b: [i32; 4]| {
            [
                (b[0] - apron).div_euclid(TILE).max(0),
                (b[1] - apron).div_euclid(TILE).max(0),
                (b[2] + apron).div_euclid(TILE).min(tiles_x - 1),
                (b[3] + apron).div_euclid(TILE).min(tiles_y - 1),
            ]
        };
        let ntiles = (tiles_x * tiles_y) as usize;
        let mut count = vec![0u32; ntiles + 1];
        for b in bboxes.clone() {
            let [x0, y0, x1, y1] = range(b);
            for ty in y0..=y1 {
                for tx in x0..=x1 {
                    count[(ty * tiles_x + tx) as usize + 1] += 1;
                }
            }
        }
        for t in 0..ntiles {
            count[t + 1] += count[t];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[ntiles] as usize];
        for (i, b) in bboxes.enumerate() {
            let [x0, y0, x1, y1] = range(b);
            for ty in y0..=y1 {
                for tx in x0..=x1 {
                    let t = (ty * tiles_x + tx) as usize;
                    items[fill[t] as usize] = i as u32;
                    fill[t] += 1;
                }
            }
        }
        Bins {
            tiles_x,
            start: count,
            items,
        }
    }

    /// The items of tile `t`.
    pub(crate) fn tile(&self, t: usize) -> &[u32] {
        &self.items[self.start[t] as usize..self.start[t + 1] as usize]
    }
}

/// One band of `TILE` image rows: slices of the image buffers starting at
/// pixel (0, y0), `width` pixels per row.
pub(crate) struct Band<'a> {
    y0: i32,
    rgba: &'a mut [[f32; 4]],
    depth: &'a mut [f32],
    normal: &'a mut [[f32; 3]],
}

/// Per-thread scratch buffers, fully reset for every tile.
#[derive(Default)]
struct Scratch {
    keys: Vec<f32>,
    ids: Vec<u32>,
    colors: Vec<[f32; 4]>,
}

/// Render every tile, bands of tile rows in parallel, straight into the
/// image buffers (`width × height`, already filled with the background);
/// then, while the band is in cache, lay `under` (premultiplied) beneath
/// its colour into `over` (`width × height`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_tiles(
    target: &Target,
    tris: &Triangles,
    tri_bins: &Bins,
    shade: &ShadeData<'_>,
    segments: &[Segment],
    seg_bins: &Bins,
    style: &OverlayStyle,
    rgba: &mut [[f32; 4]],
    depth: &mut [f32],
    normal: &mut [[f32; 3]],
    (over, under): (&mut [[f32; 4]], [f32; 4]),
) {
    let band_len = (TILE * target.width) as usize;
    (
        rgba.par_chunks_mut(band_len),
        depth.par_chunks_mut(band_len),
        normal.par_chunks_mut(band_len),
        over.par_chunks_mut(band_len),
    )
        .into_par_iter()
        .enumerate()
        .for_each_init(
            Scratch::default,
            |scratch, (ty, (rgba, depth, normal, over))| {
                let ty = ty as i32;
                let mut band = Band {
                    y0: ty * TILE,
                    rgba,
                    depth,
                    normal,
                };
                for tx in 0..tri_bins.tiles_x {
                    let t = (ty * tri_bins.tiles_x + tx) as usize;
                    render_tile(
                        target,
                        tris,
                        tri_bins.tile(t),
                        shade,
                        tx,
                        &mut band,
                        scratch,
                    );
                    let x0 = tx * TILE;
                    let w = TILE.min(target.width - x0);
                    let h = (band.depth.len() as i32) / target.width;
                    for &s in seg_bins.tile(t) {
                        overlay::draw_segment(
                            &segments[s as usize],
                            x0,
                            band.y0,
                            w,
                            h,
                            target.width,
                            band.rgba,
                            band.depth,
                            style,
                            shade.proj.perspective,
                        );
                    }
                }
                // "Over" is linear in premultiplied colour.
                for (o, p) in over.iter_mut().zip(band.rgba.iter()) {
                    let rest = 1.0 - p[3];
                    *o = [0, 1, 2, 3].map(|k| p[k] + under[k] * rest);
                }
            },
        );
}

/// A group of samples in one pixel that see the same triangle.
#[derive(Clone, Copy, Default)]
struct Group {
    id: u32,
    count: u32,
    sx: i64,
    sy: i64,
}

/// Rasterize the tile's triangles into the per-sample buffers.
#[allow(clippy::too_many_arguments)]
fn rasterize(
    tris: &Triangles,
    triangles: &[[u32; 3]],
    bin: &[u32],
    offs: &[(i64, i64)],
    region: [i32; 4],
    keys: &mut [f32],
    ids: &mut [u32],
) {
    let n = offs.len();
    let [rx0, ry0, rw, rh] = region;
    let offs_f: Vec<(f64, f64)> = offs
        .iter()
        .map(|&(x, y)| (x as f64 / SUB as f64, y as f64 / SUB as f64))
        .collect();
    let mut so = vec![[0i64; 3]; n];
    for &ti in bin {
        let Some(tri) = tris.get(&tris.entries[ti as usize], triangles) else {
            continue;
        };
        let px0 = tri.bbox[0].max(rx0);
        let py0 = tri.bbox[1].max(ry0);
        let px1 = tri.bbox[2].min(rx0 + rw - 1);
        let py1 = tri.bbox[3].min(ry0 + rh - 1);
        if px0 > px1 || py0 > py1 {
            continue;
        }
        let e = &tri.edge;
        // Per sample offsets of the edge functions, and for each edge the
        // largest one: a pixel whose best sample fails an edge is skipped.
        let mut best = [i64::MIN; 3];
        for (s, &(ox, oy)) in offs.iter().enumerate() {
            so[s] = [0, 1, 2].map(|k| e[k][0] * ox + e[k][1] * oy);
            for k in 0..3 {
                best[k] = best[k].max(so[s][k]);
            }
        }
        let step = [e[0][0] * SUB, e[1][0] * SUB, e[2][0] * SUB];
        for py in py0..=py1 {
            let y = i64::from(py) * SUB;
            let x = i64::from(px0) * SUB;
            let mut row = [0, 1, 2].map(|k| e[k][0] * x + e[k][1] * y + e[k][2]);
            let fy = f64::from(py) - tri.y0;
            let mut base = (((py - ry0) * rw + (px0 - rx0)) as usize) * n;
            for px in px0..=px1 {
                if (row[0] + best[0]) | (row[1] + best[1]) | (row[2] + best[2]) >= 0 {
                    let fx = f64::from(px) - tri.x0;
                    for s in 0..n {
                        let o = so[s];
                        if (row[0] + o[0]) | (row[1] + o[1]) | (row[2] + o[2]) >= 0 {
                            let (ofx, ofy) = offs_f[s];
                            let k = (tri.k0 + tri.ka * (fx + ofx) + tri.kb * (fy + ofy)) as f32;
                            let slot = base + s;
                            if k > keys[slot] {
                                keys[slot] = k;
                                ids[slot] = tri.id;
                            }
                        }
                    }
                }
                row[0] += step[0];
                row[1] += step[1];
                row[2] += step[2];
                base += n;
            }
        }
    }
}

fn render_tile(
    target: &Target,
    tris: &Triangles,
    bin: &[u32],
    shade: &ShadeData<'_>,
    tx: i32,
    band: &mut Band<'_>,
    scratch: &mut Scratch,
) {
    if bin.is_empty() {
        return;
    }
    let stride = target.width as usize;
    let x0 = tx * TILE;
    let y0 = band.y0;
    let w = TILE.min(target.width - x0);
    let h = TILE.min(target.height - y0);
    let a = target.apron();
    let (rx0, ry0, rw, rh) = (x0 - a, y0 - a, w + 2 * a, h + 2 * a);
    let offs = &target.offsets;
    let n = offs.len();
    let bg = target.background;
    let len = (rw * rh) as usize * n;
    scratch.keys.clear();
    scratch.keys.resize(len, f32::NEG_INFINITY);
    scratch.ids.clear();
    scratch.ids.resize(len, NONE);
    rasterize(
        tris,
        shade.triangles,
        bin,
        offs,
        [rx0, ry0, rw, rh],
        &mut scratch.keys,
        &mut scratch.ids,
    );
    let ids = &scratch.ids;

    // Resolve: shade each distinct triangle of a pixel once.
    let mut groups = vec![Group::default(); n];
    let mut shaded = vec![
        Shaded {
            rgb: [0.0; 3],
            normal: [0.0; 3],
            depth: 0.0,
        };
        n
    ];
    // Whether the samples' centroid is the pixel centre (then a fully covered
    // pixel was shaded at its centre).
    let centred = {
        let (sx, sy) = offs.iter().fold((0, 0), |(x, y), o| (x + o.0, y + o.1));
        sx * 2 == SUB * n as i64 && sy * 2 == SUB * n as i64
    };
    let tent = matches!(target.filter, Filter::Tent);
    if tent {
        scratch.colors.clear();
        scratch.colors.resize(len, bg);
    }
    let inv_n = 1.0 / n as f32;
    for ly in 0..rh {
        for lx in 0..rw {
            let interior = lx >= a && ly >= a && lx < a + w && ly < a + h;
            if !tent && !interior {
                continue;
            }
            let base = ((ly * rw + lx) as usize) * n;
            let pix_ids = &ids[base..base + n];
            if pix_ids.iter().all(|&id| id == NONE) {
                continue;
            }
            let mut ng = 0;
            let mut background = 0u32;
            for (s, &id) in pix_ids.iter().enumerate() {
                if id == NONE {
                    background += 1;
                    continue;
                }
                let g = match groups[..ng].iter().position(|g| g.id == id) {
                    Some(g) => g,
                    None => {
                        groups[ng] = Group {
                            id,
                            count: 0,
                            sx: 0,
                            sy: 0,
                        };
                        ng += 1;
                        ng - 1
                    }
                };
                groups[g].count += 1;
                groups[g].sx += offs[s].0;
                groups[g].sy += offs[s].1;
            }
            let (px, py) = (rx0 + lx, ry0 + ly);
            let mut acc = [0.0f32; 4];
            let mut best = 0;
            for (gi, g) in groups[..ng].iter().enumerate() {
                let c = g.count as f32;
                let cx = px as f32 + (g.sx as f32 / c) / SUB as f32;
                let cy = py as f32 + (g.sy as f32 / c) / SUB as f32;
                let sh = shade.shade(g.id, cx, cy);
                shaded[gi] = sh;
                if tent {
                    let col = [sh.rgb[0], sh.rgb[1], sh.rgb[2], 1.0];
                    for (s, &id) in pix_ids.iter().enumerate() {
                        if id == g.id {
                            scratch.colors[base + s] = col;
                        }
                    }
                } else {
                    for (a, v) in acc.iter_mut().zip(sh.rgb) {
                        *a += v * c;
                    }
                    acc[3] += c;
                }
                if g.count > groups[best].count {
                    best = gi;
                }
            }
            if interior {
                let i = (ly - a) as usize * stride + px as usize;
                if !tent {
                    let b = background as f32;
                    band.rgba[i] = [0, 1, 2, 3].map(|k| (acc[k] + bg[k] * b) * inv_n);
                }
                // Z and N: the surface at the pixel centre. A single triangle
                // covering a symmetric pattern was shaded exactly there;
                // otherwise take the covering triangle that contains the
                // centre, or extend the dominant one's plane (kept near it).
                let (depth, normal) = if ng == 1 && background == 0 && centred {
                    (shaded[0].depth, shaded[0].normal)
                } else {
                    let (cx, cy) = (px as f32 + 0.5, py as f32 + 0.5);
                    let hit = groups[..ng].iter().enumerate().find_map(|(gi, g)| {
                        match shade.centre_hit(g.id, cx, cy) {
                            Some((d, true)) => Some((d, shaded[gi].normal)),
                            _ => None,
                        }
                    });
                    hit.unwrap_or_else(|| {
                        let sh = shaded[best];
                        let id = groups[best].id;
                        let (lo, hi) = shade.corner_depths(id);
                        let lo = 0.5 * lo.min(sh.depth);
                        let hi = hi.max(2.0 * sh.depth);
                        let d = shade
                            .centre_hit(id, cx, cy)
                            .map_or(sh.depth, |(d, _)| d.clamp(lo, hi));
                        (d, sh.normal)
                    })
                };
                band.depth[i] = depth;
                band.normal[i] = normal;
            }
        }
    }

    if tent {
        // Tent filter of radius one pixel over the 3 × 3 neighbourhood.
        let mut weights = Vec::with_capacity(9 * n);
        let mut total = 0.0f32;
        for dy in -1..=1i32 {
            for dx in -1..=1i32 {
                for &(ox, oy) in offs.iter() {
                    let x = dx as f32 + ox as f32 / SUB as f32 - 0.5;
                    let y = dy as f32 + oy as f32 / SUB as f32 - 0.5;
                    let wgt = (1.0 - x.abs()).max(0.0) * (1.0 - y.abs()).max(0.0);
                    weights.push(wgt);
                    total += wgt;
                }
            }
        }
        let inv_total = 1.0 / total;
        for ly in 0..h {
            for lx in 0..w {
                let mut acc = [0.0f32; 4];
                let mut wi = 0;
                for dy in 0..3 {
                    for dx in 0..3 {
                        let base = (((ly + dy) * rw + lx + dx) as usize) * n;
                        for s in 0..n {
                            let wgt = weights[wi];
                            wi += 1;
                            let c = scratch.colors[base + s];
                            for k in 0..4 {
                                acc[k] += wgt * c[k];
                            }
                        }
                    }
                }
                band.rgba[ly as usize * stride + (x0 + lx) as usize] = acc.map(|x| x * inv_total);
            }
        }
    }
}

/// Camera-space positions in f64 and f32.
pub(crate) fn to_camera(
    positions: &[Point3<f64>],
    camera_from_world: &nalgebra::Matrix3<f64>,
    eye: &Point3<f64>,
) -> (Vec<[f64; 3]>, Vec<[f32; 3]>) {
    let p64: Vec<[f64; 3]> = positions
        .par_iter()
        .map(|p| {
            let q = camera_from_world * (p - eye);
            [q.x, q.y, q.z]
        })
        .collect();
    let p32 = p64.par_iter().map(|p| p.map(|x| x as f32)).collect();
    (p64, p32)
}

/// Area-weighted unit vertex normals in camera space, from camera-space positions.
pub(crate) fn vertex_normals(cam_pos: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    // One pass, each face's normal added to its corners in face order: the
    // sums are serial anyway, and a separate (parallel) pass over the faces
    // cost its own buffer and more than it saved.
    let mut acc = vec![[0.0f64; 3]; cam_pos.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| cam_pos[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in t {
            let a = &mut acc[i as usize];
            a[0] += n[0];
            a[1] += n[1];
            a[2] += n[2];
        }
    }
    acc.par_iter()
        .map(|n| {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if l > 0.0 {
                n.map(|x| (x / l) as f32)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}
