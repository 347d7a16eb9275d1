//! The slit of one straightened frame: positions, triangles, the straight
//! centerline and its frame → a [`Slit`] (cylinder coordinates, the slit
//! angle, the cut mesh and its index map), in named steps: the straight
//! axis ([`super::axis`]), the wall's radius, the caps' poles ([`super::poles`]), the
//! coordinates about them, the slit angle (given, or
//! [`super::curvature`]'s), and the cut ([`super::cut`]); a welded input is
//! cut welded and renumbered ([`super::index_map`]).

use super::axis::Axis;
use super::curvature::least_curvature_angle;
use super::cut::Cut;
use super::poles::cap_poles;
use super::{median, wrap, Slit, SlitChoice, UnfoldError};
use crate::curve::frames::Frame;
use crate::deform::Deformed;
use crate::mesh::weld::Weld;
use crate::mesh::TriMesh;
use nalgebra::Point3;
use std::f64::consts::{PI, TAU};

/// Which vertices some triangle uses, `#V`.
fn used_vertices(n: usize, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut used = vec![false; n];
    for tri in triangles {
        for &i in tri {
            used[i as usize] = true;
        }
    }
    used
}

impl Slit {
    /// Prepare the slit of one straightened frame.
    ///
    /// `positions`: the straightened vertices, `#V`; `triangles`: `#F`;
    /// `centerline`: the straight centerline samples (the first is s = 0);
    /// `frame`: its frame (all frames of a straight line are equal; pass the first).
    ///
    /// # Errors
    /// [`UnfoldError::NotStraight`] when the centerline bends by more than
    /// 1e-6 of its length, [`UnfoldError::Degenerate`],
    /// [`UnfoldError::SlitAngle`] for a non-finite angle, and
    /// [`UnfoldError::NoWall`] when no vertex lies between the ends.
    ///
    /// # Panics
    /// If a triangle refers to a vertex outside `positions` (a caller bug).
    ///
    /// The slit is cut on the straightened surface welded by exact position
    /// ([`crate::mesh::weld`]): copies of a vertex at a UV seam (which a rig
    /// moves to the same place) are one vertex of the cut, so seams are not
    /// boundaries and only the slit opens the tube. The result is in the
    /// input's numbering: a copy joins the lip its own faces are on, and gets
    /// a duplicate only when its faces are on both.
    #[track_caller]
    pub fn new(
        positions: &[Point3<f64>],
        triangles: &[[u32; 3]],
        centerline: &[Point3<f64>],
        frame: &Frame,
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        assert!(
            triangles
                .iter()
                .all(|t| t.iter().all(|&i| (i as usize) < positions.len())),
            "a triangle refers to a vertex outside the {} positions",
            positions.len()
        );
        if let SlitChoice::Degrees(d) = choice {
            if !d.is_finite() {
                return Err(UnfoldError::SlitAngle(d));
            }
        }
        let axis = Axis::of(centerline, frame)?;
        let weld = Weld::new(
            &TriMesh::from_valid(positions.to_vec(), triangles.to_vec()),
            0.0,
        );
        if weld.is_identity() {
            return Self::new_on_surface(positions, triangles, axis, choice);
        }
        let welded =
            Self::new_on_surface(&weld.mesh.positions, &weld.mesh.triangles, axis, choice)?;
        Ok(welded.in_input_numbering(&weld))
    }

    /// [`Slit::new`] on a surface used as it is (no welding), about the
    /// checked `axis`, with a finite angle if one is given.
    fn new_on_surface(
        positions: &[Point3<f64>],
        triangles: &[[u32; 3]],
        axis: Axis,
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        let length = axis.length;
        let axial = axis.coordinates(positions, None);
        let nv = positions.len();
        let used = used_vertices(nv, triangles);
        let on_wall = |v: usize| used[v] && (0.0..=length).contains(&axial[v].s);
        // R: the median distance of the wall's vertices from the axis.
        let mean_radius = median(
            (0..nv)
                .filter(|&v| on_wall(v))
                .map(|v| axial[v].rho)
                .collect(),
        )
        .filter(|r| *r > 0.0)
        .ok_or(UnfoldError::NoWall)?;

        // Caps: polar coordinates near each closed end's pole are taken about it.
        let (weight, offset) = cap_poles(&axis, positions, triangles, &axial, &used, mean_radius);
        let coords = axis.coordinates(positions, Some(&offset));
        let push: Vec<f64> = weight.iter().map(|w| 1.0 - w).collect();
        let wall = |v: usize| on_wall(v) && weight[v] == 0.0;

        let (slit_angle, scores) = match choice {
            SlitChoice::Degrees(d) => (d.to_radians().rem_euclid(TAU), Vec::new()),
            SlitChoice::LeastCurvature => {
                least_curvature_angle(positions, triangles, &coords, &wall, mean_radius)
            }
        };
        let frame = axis.frame;
        let theta_bottom = slit_angle + PI;
        let bottom = frame.u * theta_bottom.cos() + frame.v * theta_bottom.sin();
        let across = axis.t.cross(&bottom);
        let beta0: Vec<f64> = coords
            .iter()
            .map(|c| wrap(c.theta - theta_bottom))
            .collect();

        let cut = Cut::new(triangles, &coords, beta0, mean_radius);
        Ok(Slit {
            straight: positions.to_vec(),
            coords,
            triangles: cut.triangles,
            welded_output: (0..cut.source.len() as u32).collect(),
            source: cut.source,
            index_map: cut.index_map,
            beta: cut.beta,
            push,
            slit_faces: cut.slit_faces,
            origin: axis.origin,
            frame,
            length,
            slit_angle,
            bottom,
            across,
            mean_radius,
            scores,
        })
    }

    /// [`Slit::new`] on a frame deformed onto `Line()`, with the rig's triangles.
    ///
    /// # Errors
    /// As [`Slit::new`]; `NotStraight` if the frame's target was not a line.
    #[track_caller]
    pub fn from_deformed(
        deformed: &Deformed,
        triangles: &[[u32; 3]],
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        let frame = deformed.frames.first().ok_or(UnfoldError::Degenerate {
            points: 0,
            length: 0.0,
        })?;
        Slit::new(
            &deformed.positions,
            triangles,
            &deformed.centerline,
            frame,
            choice,
        )
    }
}
