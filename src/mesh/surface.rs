//! What an output file is made of besides positions: the faces, the
//! input's [attributes](super::attributes), and which vertices are one point
//! of the surface (copies at UV seams), for smooth normals.
//!
//! A [`Surface`] is built once per output topology (the input's, or an
//! unfolded tube's) and then written with any number of position sets
//! (animation frames). It gives:
//!
//! - [`Surface::normals`]: unit normals, area-weighted over the *welded*
//!   surface, so the copies of a seam vertex get the same normal and a seam
//!   shows no shading crease;
//! - [`Surface::welded_view`]: positions and faces of the welded surface,
//!   for renders and curvature colours;
//! - [`Surface::layout`]: the vertex layout of per-vertex formats (GLB,
//!   PLY). It is the surface's own vertices, unless texture coordinates are
//!   per face corner (OBJ `vt` indices that differ from the `v` indices):
//!   then vertices are split by (vertex, `vt`) pair. **Split order**:
//!   vertex `k < #V` is vertex `k` with the first `vt` it is used with
//!   (faces and corners in file order); every further (vertex, `vt`) pair
//!   follows, in order of first use. So the first `#V` positions are the
//!   input's, in its order, and faces keep their order.

use super::attributes::Attributes;
use super::weld::Weld;
use super::TriMesh;
use nalgebra::{Point3, Vector3};
use std::borrow::Cow;
use std::collections::HashMap;

/// An output topology with its attributes and surface classes.
#[derive(Clone, Debug)]
pub struct Surface {
    /// Faces, `#F`, indices into `#V` vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Number of vertices, `#V`.
    pub vertex_count: usize,
    /// Per-vertex (`#V`) or per-corner (`#F`) attributes.
    pub attributes: Attributes,
    /// Welded vertex (surface point) of each vertex, `#V`.
    welded_of: Vec<u32>,
    /// For each welded vertex, its first vertex, `#V_w`.
    representative: Vec<u32>,
    /// Faces on welded vertices, collapsed and duplicate faces left out.
    welded_triangles: Vec<[u32; 3]>,
    /// The split layout when texture coordinates are per corner.
    split: Option<Layout>,
}

/// The vertices of a per-vertex format (GLB, PLY): which surface vertex
/// each one is, the faces on them, and the corner texture coordinate each
/// takes (see the module docs for the order).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// For each layout vertex, the surface vertex, `#V_out ≥ #V`.
    pub vertex_of: Vec<u32>,
    /// Faces on layout vertices, `#F`, in order.
    pub triangles: Vec<[u32; 3]>,
    /// For each layout vertex, its index into the per-corner texture
    /// coordinate list (`u32::MAX`: none), `#V_out`.
    pub corner_value: Vec<u32>,
}

impl Surface {
    /// An output surface: `triangles` on `vertex_count` vertices, their
    /// `attributes`, and `welded_of` (`#V`, any labels: vertices with the
    /// same label are one point of the surface); `None` when every vertex
    /// is its own point.
    ///
    /// # Panics
    /// If the attributes do not fit the mesh ([`Attributes::check`]), or a
    /// triangle or `welded_of` does not fit (caller bugs).
    #[track_caller]
    pub fn new(
        triangles: Vec<[u32; 3]>,
        vertex_count: usize,
        attributes: Attributes,
        welded_of: Option<Vec<u32>>,
    ) -> Surface {
        if let Err(e) = attributes.check(vertex_count, triangles.len()) {
            panic!("attributes do not fit the mesh: {e}");
        }
        let welded_of = match welded_of {
            None => (0..vertex_count as u32).collect(),
            Some(labels) => first_appearance(labels),
        };
        let weld = Weld::from_classes(
            TriMesh::from_valid(vec![Point3::origin(); vertex_count], triangles),
            welded_of,
        );
        let split = attributes
            .texcoords
            .first()
            .and_then(|t| t.corners.as_ref())
            .map(|corners| split_layout(vertex_count, &weld.input.triangles, corners));
        Surface {
            triangles: weld.input.triangles,
            vertex_count,
            attributes,
            welded_of: weld.welded_of,
            representative: weld.representative,
            welded_triangles: weld.mesh.triangles,
            split,
        }
    }

    /// The surface of a plain mesh: no attributes, nothing welded.
    pub fn plain(mesh: &TriMesh) -> Surface {
        Surface::new(
            mesh.triangles.clone(),
            mesh.positions.len(),
            Attributes::default(),
            None,
        )
    }

    /// The input surface of a welded mesh: the input's faces and attributes,
    /// surface points from the weld.
    ///
    /// # Panics
    /// If the attributes do not fit the weld's input (a caller bug).
    #[track_caller]
    pub fn welded(weld: &Weld, attributes: Attributes) -> Surface {
        Surface::new(
            weld.input.triangles.clone(),
            weld.input.positions.len(),
            attributes,
            Some(weld.welded_of.clone()),
        )
    }

    /// Surface point (welded vertex) of each vertex, `#V`.
    pub fn welded_of(&self) -> &[u32] {
        &self.welded_of
    }

    /// Unit normals of `positions` (`#V`), area-weighted over the welded
    /// surface; a vertex on no welded face gets +Z (so every normal is unit).
    ///
    /// # Panics
    /// If `positions.len() != #V`.
    #[track_caller]
    pub fn normals(&self, positions: &[Point3<f64>]) -> Vec<Vector3<f64>> {
        let (welded, triangles) = self.welded_view(positions);
        let n = super::vertex_normals(&welded, triangles);
        self.welded_of
            .iter()
            .map(|&w| {
                let v = n[w as usize];
                // vertex_normals leaves zero where normals cancel or no face
                // touches the vertex; NaN fails the test too.
                if (v.norm_squared() - 1.0).abs() < 1e-6 {
                    v
                } else {
                    Vector3::z()
                }
            })
            .collect()
    }

    /// `given` (normals of `positions` on this surface, computed by a caller
    /// whose other writer needs them too), or [`Surface::normals`] when `None`.
    ///
    /// # Panics
    /// If `given` has another length than `positions` (a caller bug).
    #[track_caller]
    pub fn normals_unless_given<'a>(
        &self,
        positions: &[Point3<f64>],
        given: Option<&'a [Vector3<f64>]>,
    ) -> std::borrow::Cow<'a, [Vector3<f64>]> {
        match given {
            Some(n) => {
                assert_eq!(n.len(), positions.len(), "one normal per position");
                std::borrow::Cow::Borrowed(n)
            }
            None => std::borrow::Cow::Owned(self.normals(positions)),
        }
    }

    /// Positions of the welded surface (`#V_w`, each its first vertex's)
    /// and its faces (collapsed and duplicate faces left out).
    ///
    /// # Panics
    /// If `positions.len() != #V`.
    #[track_caller]
    pub fn welded_view(&self, positions: &[Point3<f64>]) -> (Vec<Point3<f64>>, &[[u32; 3]]) {
        assert_eq!(
            positions.len(),
            self.vertex_count,
            "one position per vertex"
        );
        (
            self.representative
                .iter()
                .map(|&v| positions[v as usize])
                .collect(),
            &self.welded_triangles,
        )
    }

    /// The split layout for per-vertex formats, `None` when the surface's
    /// own vertices serve (no per-corner texture coordinates).
    pub fn split(&self) -> Option<&Layout> {
        self.split.as_ref()
    }

    /// Number of vertices a per-vertex format gets.
    pub fn layout_vertex_count(&self) -> usize {
        self.split
            .as_ref()
            .map_or(self.vertex_count, |l| l.vertex_of.len())
    }

    /// The faces of a per-vertex format.
    pub fn layout_triangles(&self) -> &[[u32; 3]] {
        self.split
            .as_ref()
            .map_or(&self.triangles, |l| &l.triangles)
    }

    /// Per-vertex values (`#V`) in the layout of per-vertex formats.
    ///
    /// # Panics
    /// If `values.len() != #V`.
    #[track_caller]
    pub fn layout<'a, T: Copy>(&self, values: &'a [T]) -> Cow<'a, [T]> {
        assert_eq!(values.len(), self.vertex_count, "one value per vertex");
        match &self.split {
            None => Cow::Borrowed(values),
            Some(l) => Cow::Owned(l.vertex_of.iter().map(|&v| values[v as usize]).collect()),
        }
    }

    /// Texture coordinate set `n` per layout vertex (zeros where a corner has none).
    ///
    /// # Panics
    /// If there is no set `n`.
    #[track_caller]
    pub fn layout_texcoords(&self, n: usize) -> Cow<'_, [[f64; 2]]> {
        let t = &self.attributes.texcoords[n];
        match (&t.corners, &self.split) {
            (Some(_), Some(l)) => Cow::Owned(
                l.corner_value
                    .iter()
                    .map(|&c| t.values.get(c as usize).copied().unwrap_or([0.0; 2]))
                    .collect(),
            ),
            _ => self.layout(&t.values),
        }
    }
}

/// Labels renumbered 0, 1, … in order of first appearance.
fn first_appearance(labels: Vec<u32>) -> Vec<u32> {
    let mut id: HashMap<u32, u32> = HashMap::new();
    labels
        .into_iter()
        .map(|l| {
            let next = id.len() as u32;
            *id.entry(l).or_insert(next)
        })
        .collect()
}

/// Split vertices by (vertex, corner value) pair, in the order of the module docs.
fn split_layout(vertex_count: usize, triangles: &[[u32; 3]], corners: &[[u32; 3]]) -> Layout {
    let mut first = vec![u32::MAX - 1; vertex_count]; // corner value of vertex k; MAX - 1: unused
    let mut extra: HashMap<(u32, u32), u32> = HashMap::new();
    let mut vertex_of: Vec<u32> = (0..vertex_count as u32).collect();
    let mut corner_value: Vec<u32> = vec![u32::MAX; vertex_count];
    let mut out = Vec::with_capacity(triangles.len());
    for (t, c) in triangles.iter().zip(corners) {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let (v, value) = (t[k], c[k]);
            let slot = &mut first[v as usize];
            if *slot == u32::MAX - 1 {
                *slot = value;
                corner_value[v as usize] = value;
            }
            tri[k] = if *slot == value {
                v
            } else {
                *extra.entry((v, value)).or_insert_with(|| {
                    vertex_of.push(v);
                    corner_value.push(value);
                    (vertex_of.len() - 1) as u32
                })
            };
        }
        out.push(tri);
    }
    Layout {
        vertex_of,
        triangles: out,
        corner_value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::attributes::TexCoords;

    #[test]
    fn split_keeps_the_input_vertices_first_then_pairs_in_order_of_use() {
        // A quad strip whose seam needs two uv per position (v 1 and 4 pair with two vt).
        let triangles = vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
        let corners = vec![[0, 1, 4], [0, 4, 3], [6, 2, 5], [6, 5, 4]];
        let attributes = Attributes {
            texcoords: vec![TexCoords {
                values: (0..7).map(|i| [i as f64, 0.0]).collect(),
                corners: Some(corners),
                ..Default::default()
            }],
            ..Default::default()
        };
        let s = Surface::new(triangles, 6, attributes, None);
        let l = s.split().unwrap();
        assert_eq!(l.vertex_of, vec![0, 1, 2, 3, 4, 5, 1]);
        assert_eq!(
            l.triangles,
            vec![[0, 1, 4], [0, 4, 3], [6, 2, 5], [6, 5, 4]]
        );
        let uv: Vec<f64> = s.layout_texcoords(0).iter().map(|u| u[0]).collect();
        assert_eq!(uv, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(s.layout_vertex_count(), 7);
    }

    #[test]
    fn plain_surface_layout_is_the_mesh() {
        let mesh = crate::mesh::procedural::straight_tube(1.0, 3.0, 8, 4, false);
        let s = Surface::plain(&mesh);
        assert!(s.split().is_none());
        assert_eq!(s.layout_triangles(), &mesh.triangles[..]);
        assert!(matches!(s.layout(&mesh.positions), Cow::Borrowed(_)));
        let n = s.normals(&mesh.positions);
        assert_eq!(
            n,
            crate::mesh::vertex_normals(&mesh.positions, &mesh.triangles)
        );
    }
}
