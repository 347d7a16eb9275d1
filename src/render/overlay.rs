//! Line overlays: plain 3D polylines (a centerline, cross-section loops, …)
//! drawn over the shaded mesh as anti-aliased lines of constant pixel width.
//!
//! The renderer knows nothing about skeletons: a caller turns whatever it
//! wants to show into [`Polyline`]s with a colour each. Lines are depth
//! tested against the mesh: parts behind the surface are drawn at
//! [`OverlayStyle::hidden_opacity`], so a centerline inside a tube shows
//! through it faintly while loops on the near side are drawn in full.

use super::camera::Proj;
use nalgebra::{Matrix3, Point3};

/// A 3D polyline with one linear-RGB colour; `closed` joins the last point to the first.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    pub points: Vec<Point3<f64>>,
    pub color: [f32; 3],
    pub closed: bool,
}

impl Polyline {
    /// A polyline through `points`.
    pub fn new(points: Vec<Point3<f64>>, color: [f32; 3], closed: bool) -> Polyline {
        Polyline {
            points,
            color,
            closed,
        }
    }
}

/// How overlay lines are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayStyle {
    /// Line width in pixels.
    pub width_px: f32,
    /// Opacity of the parts hidden behind the mesh, in [0, 1] (0 hides them).
    pub hidden_opacity: f32,
    /// A line point counts as visible up to `depth × (1 + depth_bias)`
    /// behind the surface, so lines lying on the surface are not hidden by it.
    pub depth_bias: f32,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        OverlayStyle {
            width_px: 1.5,
            hidden_opacity: 0.3,
            depth_bias: 0.01,
        }
    }
}

/// A segment ready to draw: raster endpoints, camera-space endpoints.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    a: [f32; 2],
    b: [f32; 2],
    pa: [f32; 3],
    pb: [f32; 3],
    color: [f32; 3],
    /// Inclusive pixel bounding box, widened by the line width.
    pub(crate) bbox: [i32; 4],
}

/// Project the polylines' segments. Points must be finite (checked by the caller).
pub(crate) fn setup_segments(
    polylines: &[Polyline],
    camera_from_world: &Matrix3<f64>,
    eye: &Point3<f64>,
    proj: &Proj,
    near: f64,
    half_width: f32,
) -> Vec<Segment> {
    let mut out = Vec::new();
    let reach = half_width + 1.0;
    for line in polylines {
        let n = line.points.len();
        if n < 2 {
            continue;
        }
        let count = if line.closed && n > 2 { n } else { n - 1 };
        for i in 0..count {
            let p = camera_from_world * (line.points[i] - eye);
            let q = camera_from_world * (line.points[(i + 1) % n] - eye);
            let (dp, dq) = (-p.z, -q.z);
            if dp < near && dq < near {
                continue;
            }
            // Clip to the near plane.
            let (p, q) = if dp < near {
                (q + (p - q) * ((dq - near) / (dq - dp)), q)
            } else if dq < near {
                (p, p + (q - p) * ((dp - near) / (dp - dq)))
            } else {
                (p, q)
            };
            let (sa, sb) = (proj.raster_of(&p), proj.raster_of(&q));
            let lo_x = sa[0].min(sb[0]) - f64::from(reach);
            let hi_x = sa[0].max(sb[0]) + f64::from(reach);
            let lo_y = sa[1].min(sb[1]) - f64::from(reach);
            let hi_y = sa[1].max(sb[1]) + f64::from(reach);
            let lim = 1.0e7;
            if !(hi_x > -lim && lo_x < lim && hi_y > -lim && lo_y < lim) {
                continue;
            }
            let f = |v: f64| v.clamp(-lim, lim).floor() as i32;
            out.push(Segment {
                a: [sa[0] as f32, sa[1] as f32],
                b: [sb[0] as f32, sb[1] as f32],
                pa: [p.x as f32, p.y as f32, p.z as f32],
                pb: [q.x as f32, q.y as f32, q.z as f32],
                color: line.color,
                bbox: [f(lo_x), f(lo_y), f(hi_x), f(hi_y)],
            });
        }
    }
    out
}

/// Draw `seg` over the pixels `[x0, x0 + w) × [y0, y0 + h)` of a band of
/// image rows: `rgba` and `depth` start at pixel (0, y0), `stride` pixels per row.
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_segment(
    seg: &Segment,
    x0: i32,
    y0: i32,
    w: i32,
    h: i32,
    stride: i32,
    rgba: &mut [[f32; 4]],
    depth: &[f32],
    style: &OverlayStyle,
    perspective: bool,
) {
    let half = 0.5 * style.width_px.max(0.0);
    let (ax, ay) = (seg.a[0], seg.a[1]);
    let (dx, dy) = (seg.b[0] - ax, seg.b[1] - ay);
    let len2 = dx * dx + dy * dy;
    // Skip tiles that the (infinite) line misses.
    let (cx, cy) = (x0 as f32 + 0.5 * w as f32, y0 as f32 + 0.5 * h as f32);
    if len2 > 0.0 {
        let dist = ((cx - ax) * dy - (cy - ay) * dx).abs() / len2.sqrt();
        let reach = 0.5 * ((w * w + h * h) as f32).sqrt() + half + 1.0;
        if dist > reach {
            return;
        }
    }
    let px0 = seg.bbox[0].max(x0);
    let py0 = seg.bbox[1].max(y0);
    let px1 = seg.bbox[2].min(x0 + w - 1);
    let py1 = seg.bbox[3].min(y0 + h - 1);
    let wa = -seg.pa[2];
    let wb = -seg.pb[2];
    for py in py0..=py1 {
        for px in px0..=px1 {
            let (qx, qy) = (px as f32 + 0.5 - ax, py as f32 + 0.5 - ay);
            let t = if len2 > 0.0 {
                ((qx * dx + qy * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (ex, ey) = (qx - t * dx, qy - t * dy);
            let d = (ex * ex + ey * ey).sqrt();
            let coverage = (half + 0.5 - d)
                .clamp(0.0, 1.0)
                .min(style.width_px.max(0.0));
            if coverage <= 0.0 {
                continue;
            }
            // Raster parameter t → parameter s along the 3D segment.
            let s = if perspective {
                let den = (1.0 - t) * wb + t * wa;
                if den > 0.0 {
                    t * wa / den
                } else {
                    t
                }
            } else {
                t
            };
            let p = [0, 1, 2].map(|c| seg.pa[c] + s * (seg.pb[c] - seg.pa[c]));
            let line_depth = if perspective {
                (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
            } else {
                -p[2]
            };
            let i = ((py - y0) * stride + px) as usize;
            let surface = depth[i];
            // Visible unless clearly behind the surface (also when either is NaN).
            let behind = line_depth > surface * (1.0 + style.depth_bias);
            let visible = !behind;
            let a = if visible {
                coverage
            } else {
                coverage * style.hidden_opacity.clamp(0.0, 1.0)
            };
            if a <= 0.0 {
                continue;
            }
            let px_rgba = &mut rgba[i];
            for (dst, src) in px_rgba.iter_mut().zip(seg.color) {
                *dst = *dst * (1.0 - a) + src * a;
            }
            px_rgba[3] = px_rgba[3] * (1.0 - a) + a;
        }
    }
}
