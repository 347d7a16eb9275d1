//! Stage 1: mesh files in and out.
//!
//! [`load_mesh`] reads OBJ, PLY (ascii and binary), STL (ascii and binary),
//! OFF and glTF/GLB into a [`LoadedMesh`]: a [`TriMesh`] that keeps the
//! file's vertex order and faces (polygons fan-triangulated), the file's
//! [attributes](super::attributes) (texture coordinates, vertex colours,
//! glTF materials and images), plus notes on what the loader had to do.
//! The loaders do not weld (except STL, which has no shared vertices):
//! [`super::weld`] does, for every format alike. Writing meshes is
//! `output`'s (`output::mesh_files`).
//!
//! This file holds what every format shares (the format by extension,
//! the size limits, the final checks through [`TriMesh::new`]); each
//! format's reader is its own file: `obj`, `off`, `ply`, `stl`,
//! `gltf` (glTF and GLB), each bytes → the positions, triangles and
//! attributes in the file's order.
//!
//! Bad input is an error naming the file and the problem (with a line
//! number for the text formats), never a panic. Face numbers in errors count
//! the file's faces (polygons) from 0; vertex numbers count from 0 too,
//! except that OBJ errors repeat the 1-based index as written.
//!
//! ```
//! use tubemorph::mesh::{load_mesh, MeshError};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("tri.obj");
//! std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
//! let loaded = load_mesh(&path).unwrap();
//! assert_eq!(loaded.mesh.triangles(), &[[0, 1, 2]]);
//!
//! std::fs::write(&path, "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
//! let err = load_mesh(&path).unwrap_err();
//! assert!(matches!(err, MeshError::BadIndex { index: 3, vertices: 2, .. }));
//! assert!(err.to_string().contains("tri.obj"));
//! ```

use super::attributes::Attributes;
use super::{MeshError, TriMesh};
use crate::limits::{self, MAX_TRIANGLES, MAX_VERTICES};
use crate::sandbox::Sandbox;
use nalgebra::Point3;
use std::path::{Path, PathBuf};

/// A mesh as read from a file, with what the loader had to do to it.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The triangles and positions, in the file's vertex order.
    pub mesh: TriMesh,
    /// The file it was read from.
    pub path: PathBuf,
    /// For formats that store a vertex per corner (STL): `welded_from[k]` is
    /// the mesh vertex that file corner `k` became (an exact
    /// [`super::weld::Weld`] of the corners). `None` when the file's
    /// vertices are the mesh's vertices, in order.
    pub welded_from: Option<Vec<u32>>,
    /// Notes for the user (welded vertices, skipped non-triangle data, ...).
    pub notes: Vec<String>,
    /// Texture coordinates, vertex colours and glTF materials, in the mesh's
    /// vertex and face order (see [`super::attributes`]).
    pub attributes: Attributes,
}

/// The mesh file formats, chosen by extension (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Format {
    Obj,
    Ply,
    Stl,
    Off,
    Gltf,
    Glb,
}

/// The format named by `path`'s extension, if tubemorph reads or writes it.
pub(crate) fn format_of(path: &Path) -> Option<Format> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "obj" => Format::Obj,
        "ply" => Format::Ply,
        "stl" => Format::Stl,
        "off" => Format::Off,
        "gltf" => Format::Gltf,
        "glb" => Format::Glb,
        _ => return None,
    })
}

/// Load a triangle mesh; the format follows the extension (case-insensitive):
/// `.obj`, `.ply`, `.stl`, `.off`, `.gltf`, `.glb`.
///
/// Returns `#V` positions in the file's vertex order and `#F` triangles,
/// polygons fan-triangulated `(p0, pi, pi+1)`. Per format:
///
/// - OBJ: `v` and `f` (`a`, `a/b`, `a/b/c`, `a//c`, negative = relative);
///   vertex order is the `v` order even when the file has texture
///   coordinates or normals. `vt` and each corner's `vt` index are kept as
///   per-corner texture coordinates, `v x y z r g b` as vertex colours;
///   `vn`, groups and materials are ignored.
/// - PLY: ascii, binary little and big endian; vertex `x y z` of any numeric
///   type, face `vertex_indices` (or `vertex_index`) lists; vertex `u v`
///   (or `s t`, `texture_u texture_v`) and `red green blue [alpha]` kept.
/// - STL: ascii or binary. STL stores a vertex per corner: exactly identical
///   positions are welded in order of first appearance, `welded_from` maps
///   corner `3·t + k` to its vertex, and a note says how many.
/// - OFF (also `COFF`, `NOFF`, `CNOFF`; `#` comments): extra per-vertex and
///   per-face values are ignored.
/// - glTF/GLB: every triangle primitive (strips and fans converted) of every
///   mesh in the default scene's node tree (the first scene if none is
///   marked default, all root nodes if there is no scene), with node world
///   transforms applied, concatenated in depth-first traversal order. A node
///   whose transform has a negative determinant gets its triangles flipped
///   so that they stay counter-clockwise. Other primitives are skipped with
///   a note. Primitives of one node with the same vertex accessors share
///   their vertices. Every `TEXCOORD_n`, `COLOR_0`, each primitive's material and
///   the file's materials, textures, samplers and images are kept (images
///   from buffer views, `data:` URIs or files beside the input; buffers and
///   images are read by one URI resolver, relative paths and `data:` only);
///   `NORMAL`, `TANGENT`, skins and morph targets are not.
///
/// Triangles with a repeated index are kept (see
/// [`analyze`](super::topology::analyze)).
///
/// The file itself may be anywhere; the files it names (glTF buffer URIs)
/// are read through a default [`Sandbox`]: only inside the file's own
/// folder tree. Every count in a header is checked against the bytes
/// present and against [`limits::MAX_VERTICES`] / [`limits::MAX_TRIANGLES`]
/// before anything is allocated for it.
///
/// # Errors
/// [`MeshError::UnsupportedFormat`] for an unknown extension,
/// [`MeshError::Io`] if the file cannot be read, [`MeshError::Refused`] for
/// a file that is not regular, too large, or names a file outside its
/// sandbox, [`MeshError::Parse`] for
/// content that is not valid in its format (with a line number for the text
/// formats), [`MeshError::BadIndex`], [`MeshError::NonFinite`], and
/// [`MeshError::Empty`] when there are no triangles.
pub fn load_mesh(path: &Path) -> Result<LoadedMesh, MeshError> {
    load_mesh_in(path, &Sandbox::new())
}

/// [`load_mesh`] with the files the mesh names read through `sandbox`
/// (which may allow more folders, and records every file read).
///
/// # Errors
/// As [`load_mesh`].
pub fn load_mesh_in(path: &Path, sandbox: &Sandbox) -> Result<LoadedMesh, MeshError> {
    format_of(path).ok_or_else(|| MeshError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    let bytes = sandbox.read(path, limits::MAX_MESH_FILE_BYTES)?;
    load_mesh_bytes(path, &bytes, sandbox)
}

/// Parse `bytes` as the mesh file `path` (the extension chooses the
/// format; a glTF's relative URIs resolve against `path`'s folder through
/// `sandbox`). What [`load_mesh_in`] does once it has read the file; the
/// entry point of the loader fuzz targets.
///
/// # Errors
/// As [`load_mesh`].
pub fn load_mesh_bytes(
    path: &Path,
    bytes: &[u8],
    sandbox: &Sandbox,
) -> Result<LoadedMesh, MeshError> {
    let format = format_of(path).ok_or_else(|| MeshError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    let ctx = Ctx { path, sandbox };
    let raw = match format {
        Format::Obj => obj::read_obj(&ctx, bytes)?,
        Format::Ply => ply::read_ply(&ctx, bytes)?,
        Format::Stl => stl::read_stl(&ctx, bytes)?,
        Format::Off => off::read_off(&ctx, bytes)?,
        Format::Gltf | Format::Glb => gltf::read_gltf(&ctx, bytes)?,
    };
    raw.finish(&ctx)
}

/// The file being read (for error messages), and how to read the files it names.
struct Ctx<'a> {
    path: &'a Path,
    sandbox: &'a Sandbox,
}

impl Ctx<'_> {
    fn parse(&self, detail: impl Into<String>) -> MeshError {
        MeshError::Parse {
            path: self.path.to_path_buf(),
            detail: detail.into(),
        }
    }

    fn at_line(&self, line: usize, detail: impl std::fmt::Display) -> MeshError {
        self.parse(format!("line {line}: {detail}"))
    }

    /// Refuse `vertices` / `triangles` over the limits.
    fn check_size(&self, vertices: u64, triangles: u64) -> Result<(), MeshError> {
        limits::check_mesh_size("the mesh", vertices, triangles).map_err(|e| MeshError::Refused {
            path: self.path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    /// A mesh that passes [`MAX_VERTICES`] or [`MAX_TRIANGLES`] while it is
    /// read: `vertices` / `triangles` are the counts it reached or declares.
    fn over_limit(&self, vertices: u64, triangles: u64) -> MeshError {
        let reason = match limits::check_mesh_size("the mesh", vertices, triangles) {
            Err(e) => e.to_string(),
            Ok(()) => format!(
                "the mesh has more than {MAX_VERTICES} vertices or {MAX_TRIANGLES} triangles, \
                 the limits"
            ),
        };
        MeshError::Refused {
            path: self.path.to_path_buf(),
            reason,
        }
    }

    fn bad_index(&self, face: usize, index: u64, vertices: usize) -> MeshError {
        MeshError::BadIndex {
            path: self.path.to_path_buf(),
            face,
            index,
            vertices,
        }
    }
}

/// What a format reader produced, before the common checks.
#[derive(Default)]
struct Raw {
    positions: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    welded_from: Option<Vec<u32>>,
    notes: Vec<String>,
    attributes: Attributes,
}

impl Raw {
    /// Fan-triangulate `polygon` (already range-checked) onto the triangles.
    fn push_polygon(&mut self, polygon: &[u32]) {
        for i in 1..polygon.len().saturating_sub(1) {
            self.triangles
                .push([polygon[0], polygon[i], polygon[i + 1]]);
        }
    }

    /// Refuse a mesh that has grown past [`MAX_VERTICES`] / [`MAX_TRIANGLES`].
    fn check_size(&self, ctx: &Ctx) -> Result<(), MeshError> {
        ctx.check_size(self.positions.len() as u64, self.triangles.len() as u64)
    }

    /// Common checks: [`TriMesh::new`]'s (finite coordinates; the indices
    /// are checked by each reader already, against the file's faces), at
    /// least one triangle.
    fn finish(self, ctx: &Ctx) -> Result<LoadedMesh, MeshError> {
        self.check_size(ctx)?;
        debug_assert_eq!(
            self.attributes
                .check(self.positions.len(), self.triangles.len()),
            Ok(())
        );
        let mesh = TriMesh::new(self.positions, self.triangles).map_err(|e| match e {
            MeshError::NonFinitePosition { vertex } => MeshError::NonFinite {
                path: ctx.path.to_path_buf(),
                vertex,
            },
            other => ctx.parse(other.to_string()),
        })?;
        if mesh.triangles.is_empty() {
            return Err(MeshError::Empty {
                path: ctx.path.to_path_buf(),
            });
        }
        Ok(LoadedMesh {
            mesh,
            path: ctx.path.to_path_buf(),
            welded_from: self.welded_from,
            notes: self.notes,
            attributes: self.attributes,
        })
    }
}

/// Check a 0-based index read from a file against the vertex count.
fn checked_index(ctx: &Ctx, face: usize, index: i64, vertices: usize) -> Result<u32, MeshError> {
    if index < 0 {
        return Err(ctx.parse(format!("face {face} has a negative vertex index {index}")));
    }
    if index as u64 >= vertices as u64 {
        return Err(ctx.bad_index(face, index as u64, vertices));
    }
    Ok(index as u32)
}

/// Collapse a multi-line message from a parser crate into one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn parse_f64(token: &str) -> Option<f64> {
    token.parse::<f64>().ok()
}
pub(crate) mod gltf;
mod obj;
mod off;
mod ply;
mod stl;

pub use gltf::import_gltf;

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn obj_polygons_negative_indices_and_slashes() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "q.OBJ",
            b"mtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nvt 0 0\nvn 0 0 1\nv 1 1 0\nv 0 1 0 # c\n\
              usemtl m\ns 1\nf 1/1/1 2/1/1 3//1 4/1\nf -4 -2 -1\n",
        );
        let m = load_mesh(&p).unwrap();
        assert_eq!(m.mesh.positions.len(), 4);
        assert_eq!(m.mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
        assert!(m.welded_from.is_none());
    }

    #[test]
    fn obj_errors_name_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "a.obj", b"v 0 0 0\nv 1 x 0\n");
        let e = load_mesh(&p).unwrap_err().to_string();
        assert!(e.contains("a.obj") && e.contains("line 2"), "{e}");
        let p = write(
            dir.path(),
            "b.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
        );
        let e = load_mesh(&p).unwrap_err().to_string();
        assert!(e.contains("line 4"), "{e}");
        let p = write(dir.path(), "c.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n");
        assert!(load_mesh(&p).unwrap_err().to_string().contains("index 0"));
        let p = write(dir.path(), "d.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n");
        assert!(matches!(load_mesh(&p), Err(MeshError::Parse { .. })));
        let p = write(
            dir.path(),
            "e.obj",
            b"v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n",
        );
        assert!(matches!(
            load_mesh(&p),
            Err(MeshError::NonFinite { vertex: 1, .. })
        ));
    }

    #[test]
    fn off_variants() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "a.off",
            b"# comment\nCOFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 255 0 0 255\n1 1 0 1 2 3 4\n\
              0 1 0 1 2 3 4\n4 0 1 2 3 9 9 9\n",
        );
        let m = load_mesh(&p).unwrap();
        assert_eq!(m.mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let p = write(
            dir.path(),
            "b.off",
            b"OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
        );
        assert!(matches!(
            load_mesh(&p),
            Err(MeshError::BadIndex {
                face: 0,
                index: 3,
                vertices: 3,
                ..
            })
        ));
    }

    #[test]
    fn ply_ascii_with_extra_properties() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "a.ply",
            b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
              property float z\nproperty uchar red\nelement face 1\nproperty list uchar int \
              vertex_index\nproperty float quality\nend_header\n0 0 0 1\n1 0 0 1\n1 1 0 1\n\
              0 1 0 1\n4 0 1 2 3 0.5\n",
        );
        let m = load_mesh(&p).unwrap();
        assert_eq!(m.mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.mesh.positions[2], Point3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn stl_ascii_welds() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "a.stl",
            b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n\
              endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\n\
              vertex -0 1 0\nendloop\nendfacet\nendsolid t\n",
        );
        let m = load_mesh(&p).unwrap();
        assert_eq!(m.mesh.positions.len(), 4);
        assert_eq!(m.mesh.triangles, vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(m.welded_from.as_deref(), Some(&[0, 1, 2, 1, 3, 2][..]));
        assert!(m.notes[0].contains("6 STL corners into 4 vertices"));
    }

    #[test]
    fn unknown_extension() {
        let e = load_mesh(Path::new("mesh.xyz")).unwrap_err();
        assert!(matches!(e, MeshError::UnsupportedFormat { .. }));
    }
}
