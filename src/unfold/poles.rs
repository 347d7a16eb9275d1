//! The caps' poles: a closed end (no boundary edge in its half of the
//! tube) is where the axis leaves the surface, the map's branch point. Takes
//! the straight axis, the surface and its vertices' coordinates about the
//! axis; gives, per vertex, the weight w of the pole it turns about and the
//! moved centre (w times the pole's position in the section plane), so that
//! the branch point is a vertex and no face straddles it (see [`super`]).

use super::axis::Axis;
use super::median;
use super::CylinderCoords;
use crate::mesh::topology::boundary_vertices;
use nalgebra::Point3;

/// Each closed end's pole, the vertex nearest the axis there (within half
/// the end's radius): per vertex `(w, (w·px, w·py))`, w = 1 − distance to
/// the pole / reach where it is positive (1 at the pole), else 0; `#V` each.
pub(super) fn cap_poles(
    axis: &Axis,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    axial: &[CylinderCoords],
    used: &[bool],
    mean_radius: f64,
) -> (Vec<f64>, Vec<(f64, f64)>) {
    let nv = positions.len();
    let length = axis.length;
    let spacing = axis.spacing;
    let boundary = boundary_vertices(nv, triangles);
    let mut weight = vec![0.0f64; nv];
    let mut offset = vec![(0.0f64, 0.0f64); nv];
    for start in [true, false] {
        let near_end = |s: f64| {
            if start {
                s <= 2.0 * spacing
            } else {
                s >= length - 2.0 * spacing
            }
        };
        let half = |s: f64| (s < 0.5 * length) == start;
        if (0..nv).any(|v| boundary[v] && half(axial[v].s)) {
            continue; // an open end
        }
        let r_end = median(
            (0..nv)
                .filter(|&v| {
                    used[v] && near_end(axial[v].s) && (0.0..=length).contains(&axial[v].s)
                })
                .map(|v| axial[v].rho)
                .collect(),
        )
        .filter(|r| *r > 0.0)
        .unwrap_or(mean_radius);
        let Some(pole) = (0..nv)
            .filter(|&v| used[v] && near_end(axial[v].s) && half(axial[v].s))
            .min_by(|&a, &b| axial[a].rho.total_cmp(&axial[b].rho))
        else {
            continue;
        };
        if axial[pole].rho >= 0.5 * r_end {
            continue; // the axis leaves the end far from any vertex: no pole
        }
        let (_, px, py) = axis.in_plane(&positions[pole]);
        // A coarsely filled cap has faces far larger than the end: the
        // pole's whole fan, and what lies beyond it toward the end,
        // turns about it; the wall before the fan keeps its reach r_end.
        let fan: Vec<usize> = triangles
            .iter()
            .filter(|t| t.contains(&(pole as u32)))
            .flat_map(|t| t.iter().map(|&u| u as usize))
            .collect();
        let fan_reach = fan
            .iter()
            .map(|&u| (positions[u] - positions[pole]).norm())
            .fold(0.0f64, f64::max)
            * 1.5;
        let fan_s = fan.iter().map(|&u| axial[u].s);
        let (fan_lo, fan_hi) = fan_s.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s), b.max(s))
        });
        let beyond_fan = |s: f64| if start { s <= fan_hi } else { s >= fan_lo };
        for v in 0..nv {
            let reach = if beyond_fan(axial[v].s) {
                r_end.max(fan_reach)
            } else {
                r_end
            };
            let w = 1.0 - (positions[v] - positions[pole]).norm() / reach;
            if w > weight[v] {
                weight[v] = w;
                offset[v] = (w * px, w * py);
            }
        }
        weight[pole] = 1.0;
        offset[pole] = (px, py);
    }
    (weight, offset)
}
