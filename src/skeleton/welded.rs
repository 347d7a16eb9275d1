//! The skeleton of a mesh as exporters write it: weld, extract on the
//! welded surface, and give vertex ids back in the input's numbering.

use super::{extract_skeleton_of_welded, Skeleton, SkeletonError, SkeletonSettings};
use crate::mesh::weld::{check_tolerance, Weld, DEFAULT_WELD_TOLERANCE};
use crate::mesh::TriMesh;

/// The weld tolerance of `settings` (relative to the bounding-box diagonal), checked.
///
/// # Errors
/// [`SkeletonError::Input`] for a negative, non-finite or too large tolerance.
pub fn weld_settings(settings: &SkeletonSettings) -> Result<f64, SkeletonError> {
    check_tolerance(settings.weld_tolerance.unwrap_or(DEFAULT_WELD_TOLERANCE))
        .map_err(SkeletonError::Input)
}

/// Extract the skeleton of the tube in `mesh` (its largest connected
/// component), built on `mesh` welded by position ([`crate::mesh::weld`],
/// `settings.weld_tolerance`), so UV seams, duplicate positions and
/// duplicate faces do not cut it apart.
///
/// Vertex ids in the result are `mesh`'s: `in_tube` has one flag per input
/// vertex (copies of a welded vertex agree), and each `loop_edges` entry
/// names the welded edge by its vertices' first input copies.
///
/// # Errors
/// [`SkeletonError::NotATube`] when no centerline joins two ends through the
/// inside, or when the result fails [`super::verdict`] (empty sections,
/// sections that miss the surface, an extracted centerline far shorter than the
/// surface between its ends); [`SkeletonError::Input`] for unusable settings.
pub fn extract_skeleton(
    mesh: &TriMesh,
    settings: &SkeletonSettings,
) -> Result<Skeleton, SkeletonError> {
    let weld = Weld::new(mesh, weld_settings(settings)?);
    let skeleton = extract_skeleton_of_welded(&weld.mesh, settings)?;
    Ok(skeleton.in_input_order(&weld))
}

impl Skeleton {
    /// This skeleton, extracted on `weld.mesh`, with vertex ids in the
    /// weld's input numbering (see [`extract_skeleton`]).
    ///
    /// # Panics
    /// If the skeleton was not extracted on `weld.mesh` (a caller bug).
    #[track_caller]
    pub fn in_input_order(mut self, weld: &Weld) -> Skeleton {
        self.in_tube = weld.expand(&self.in_tube);
        for s in &mut self.sections {
            for e in &mut s.loop_edges {
                let [a, b] = e.map(|w| weld.representative[w as usize]);
                *e = [a.min(b), a.max(b)];
            }
        }
        let tube = self.in_tube.iter().filter(|&&t| t).count();
        self.stats.tube_vertices = tube;
        self.stats.other_component_vertices = self.in_tube.len() - tube;
        self
    }

    /// This skeleton, with vertex ids in `weld`'s input numbering, on the
    /// welded vertices (the inverse of [`Skeleton::in_input_order`]).
    ///
    /// # Panics
    /// If the skeleton does not have one `in_tube` flag per input vertex.
    #[track_caller]
    pub fn on_welded(mut self, weld: &Weld) -> Skeleton {
        self.in_tube = weld.compress(&self.in_tube);
        for s in &mut self.sections {
            for e in &mut s.loop_edges {
                let [a, b] = e.map(|i| weld.welded_of[i as usize]);
                *e = [a.min(b), a.max(b)];
            }
        }
        let tube = self.in_tube.iter().filter(|&&t| t).count();
        self.stats.tube_vertices = tube;
        self.stats.other_component_vertices = self.in_tube.len() - tube;
        self
    }
}
