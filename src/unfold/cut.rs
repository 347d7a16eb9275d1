//! The cut: the surface's triangles and each vertex's angle β from the
//! line opposite the slit → the cut mesh. A face is *on the slit* when one
//! of its edges crosses the slit half-plane (its ends' angles differ by
//! more than π the short way round); each face on the slit joins the lip
//! it reaches past the slit least, and its vertices from the other side
//! are replaced by duplicates unwrapped by ±2π (see [`super`]).

use super::CylinderCoords;
use std::f64::consts::{PI, TAU};

/// The cut mesh, in the surface's numbering (duplicates at `#V..`).
pub(super) struct Cut {
    /// The cut triangles, `#F`.
    pub triangles: Vec<[u32; 3]>,
    /// For each output vertex, its original vertex, `#V_out`.
    pub source: Vec<u32>,
    /// Original vertex → output vertices (itself first, then its duplicate), `#V`.
    pub index_map: Vec<Vec<u32>>,
    /// β per output vertex, unwrapped by ±2π where a face joined the other lip, `#V_out`.
    pub beta: Vec<f64>,
    /// Faces that were on the slit, `#F`.
    pub slit_faces: Vec<bool>,
}

impl Cut {
    /// Cut `triangles` whose vertices have the coordinates `coords` and the
    /// angles `beta0` in [−π, π) from the line opposite the slit; a vertex
    /// within 10⁻¹² `mean_radius` of the axis (a cap's pole) has no angle.
    pub fn new(
        triangles: &[[u32; 3]],
        coords: &[CylinderCoords],
        beta0: Vec<f64>,
        mean_radius: f64,
    ) -> Cut {
        let nv = coords.len();
        // A vertex on the axis (a cap's pole) has no angle: its edges cross nothing and it is never duplicated.
        let on_axis: Vec<bool> = coords
            .iter()
            .map(|c| c.rho <= 1e-12 * mean_radius)
            .collect();
        let crosses = |a: u32, b: u32| {
            let (a, b) = (a as usize, b as usize);
            !on_axis[a] && !on_axis[b] && (beta0[a] - beta0[b]).abs() > PI
        };
        let slit_faces: Vec<bool> = triangles
            .iter()
            .map(|&[a, b, c]| crosses(a, b) || crosses(b, c) || crosses(c, a))
            .collect();
        // Each face on the slit joins the lip it reaches past the slit least:
        // the + lip (its − vertices unwrapped by +2π) when its − vertices lie
        // nearer −π than its + vertices lie to +π, else the − lip.
        let joins_plus: Vec<bool> = triangles
            .iter()
            .zip(&slit_faces)
            .map(|(tri, &on)| {
                if !on {
                    return false;
                }
                let (mut max_minus, mut min_plus) = (-PI, PI);
                for &i in tri {
                    let i = i as usize;
                    if on_axis[i] {
                        continue;
                    }
                    if beta0[i] < 0.0 {
                        max_minus = max_minus.max(beta0[i]);
                    } else {
                        min_plus = min_plus.min(beta0[i]);
                    }
                }
                PI + max_minus <= PI - min_plus
            })
            .collect();
        // The unwrapping a face on the slit gives vertex i: ±2π or none.
        let moved = |i: usize, plus: bool| !on_axis[i] && ((beta0[i] < 0.0) == plus);
        // 1: used as it is; 2: used unwrapped.
        let mut role = vec![0u8; nv];
        for ((tri, &on), &plus) in triangles.iter().zip(&slit_faces).zip(&joins_plus) {
            for &i in tri {
                let i = i as usize;
                role[i] |= if on && moved(i, plus) { 2 } else { 1 };
            }
        }
        let unwrapped = |v: usize| beta0[v] - TAU * beta0[v].signum();
        let mut source: Vec<u32> = (0..nv as u32).collect();
        let mut beta = beta0.clone();
        let mut index_map: Vec<Vec<u32>> = (0..nv as u32).map(|v| vec![v]).collect();
        let mut replacement: Vec<u32> = (0..nv as u32).collect();
        for v in 0..nv {
            match role[v] {
                3 => {
                    let k = source.len() as u32;
                    source.push(v as u32);
                    beta.push(unwrapped(v));
                    index_map[v].push(k);
                    replacement[v] = k;
                }
                // Only used unwrapped: the vertex moves to the other lip whole.
                2 => beta[v] = unwrapped(v),
                _ => {}
            }
        }
        let cut: Vec<[u32; 3]> = triangles
            .iter()
            .zip(&slit_faces)
            .zip(&joins_plus)
            .map(|((tri, &on), &plus)| {
                if on {
                    tri.map(|i| {
                        if moved(i as usize, plus) {
                            replacement[i as usize]
                        } else {
                            i
                        }
                    })
                } else {
                    *tri
                }
            })
            .collect();
        Cut {
            triangles: cut,
            source,
            index_map,
            beta,
            slit_faces,
        }
    }
}
