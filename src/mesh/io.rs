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
use super::io_attributes::{GltfAttributes, ObjAttributes, PlyLayout};
use super::{MeshError, TriMesh};
use crate::limits::{self, MAX_TRIANGLES, MAX_VERTICES};
use crate::sandbox::Sandbox;
use crate::util::text::excerpt;
use nalgebra::{Matrix4, Point3};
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
        Format::Obj => read_obj(&ctx, bytes)?,
        Format::Ply => read_ply(&ctx, bytes)?,
        Format::Stl => read_stl(&ctx, bytes)?,
        Format::Off => read_off(&ctx, bytes)?,
        Format::Gltf | Format::Glb => read_gltf(&ctx, bytes)?,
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

// ---------------------------------------------------------------- OBJ

/// OBJ statements that carry nothing tubemorph needs.
const OBJ_IGNORED: &[&str] = &[
    "vn",
    "vp",
    "mtllib",
    "usemtl",
    "o",
    "g",
    "s",
    "mg",
    "usemap",
    "maplib",
    "lod",
    "bevel",
    "c_interp",
    "d_interp",
    "shadow_obj",
    "trace_obj",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "ctech",
    "stech",
    "call",
    "csh",
];

fn read_obj(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    let text = String::from_utf8_lossy(bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes));
    let mut raw = Raw::default();
    let mut polygon: Vec<u32> = Vec::new();
    // Triangle index → file face number, for index errors found at the end.
    let mut face_of_triangle: Vec<u32> = Vec::new();
    let mut faces = 0usize;
    let mut skipped_elements = 0usize;
    let mut unknown = 0usize;
    let mut first_unknown: Option<(usize, String)> = None;
    let mut attributes = ObjAttributes::default();

    for (line_index, line) in text.lines().enumerate() {
        let line_no = line_index + 1;
        let content = match line.find('#') {
            Some(i) => &line[..i],
            None => line,
        };
        let mut tokens = content.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut xyz = [0.0f64; 3];
                for (k, c) in xyz.iter_mut().enumerate() {
                    let token = tokens.next().ok_or_else(|| {
                        ctx.at_line(
                            line_no,
                            format!(
                                "vertex has {k} coordinates, expected 3: `{}`",
                                excerpt(line.trim(), 40)
                            ),
                        )
                    })?;
                    *c = parse_f64(token).ok_or_else(|| {
                        ctx.at_line(line_no, format!("`{}` is not a number", excerpt(token, 24)))
                    })?;
                }
                if raw.positions.len() >= MAX_VERTICES {
                    return Err(
                        ctx.over_limit(raw.positions.len() as u64 + 1, raw.triangles.len() as u64)
                    );
                }
                raw.positions.push(Point3::from(xyz));
                attributes.vertex(tokens);
            }
            "vt" => attributes
                .texcoord(tokens)
                .map_err(|e| ctx.at_line(line_no, e))?,
            "f" | "fo" => {
                polygon.clear();
                for token in tokens {
                    let first = token.split('/').next().unwrap_or("");
                    let index: i64 = first.parse().map_err(|_| {
                        ctx.at_line(
                            line_no,
                            format!("`{}` is not a vertex reference", excerpt(token, 24)),
                        )
                    })?;
                    let defined = raw.positions.len() as i64;
                    let resolved = if index > 0 {
                        index - 1
                    } else if index < 0 {
                        if -index > defined {
                            return Err(ctx.at_line(
                                line_no,
                                format!(
                                    "relative vertex index {index}, but only {defined} vertices \
                                     are defined before it"
                                ),
                            ));
                        }
                        defined + index
                    } else {
                        return Err(ctx.at_line(line_no, "vertex index 0 (OBJ indices start at 1)"));
                    };
                    if resolved > u32::MAX as i64 - 1 {
                        return Err(ctx.bad_index(faces, index as u64, raw.positions.len()));
                    }
                    polygon.push(resolved as u32);
                    attributes
                        .corner(token, line_no)
                        .map_err(|e| ctx.at_line(line_no, e))?;
                }
                if polygon.len() < 3 {
                    return Err(ctx.at_line(
                        line_no,
                        format!("face has {} vertices, at least 3 needed", polygon.len()),
                    ));
                }
                if raw.triangles.len() + polygon.len() - 2 > MAX_TRIANGLES {
                    return Err(ctx.over_limit(
                        raw.positions.len() as u64,
                        (raw.triangles.len() + polygon.len() - 2) as u64,
                    ));
                }
                raw.push_polygon(&polygon);
                attributes.end_face();
                face_of_triangle.resize(raw.triangles.len(), faces as u32);
                faces += 1;
            }
            "l" | "p" => skipped_elements += 1,
            k if OBJ_IGNORED.contains(&k) => {}
            k => {
                unknown += 1;
                if first_unknown.is_none() {
                    first_unknown = Some((line_no, excerpt(k, 24)));
                }
            }
        }
    }

    if raw.positions.is_empty() && raw.triangles.is_empty() {
        if let Some((line_no, k)) = first_unknown {
            return Err(ctx.at_line(
                line_no,
                format!("`{k}` is not an OBJ statement (is this an OBJ file?)"),
            ));
        }
    }
    // Positive indices may refer forward; check them once all `v` are read.
    let n = raw.positions.len();
    if let Some(t) = raw
        .triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= n))
    {
        let bad = raw.triangles[t].iter().find(|&&i| i as usize >= n).copied();
        let index = bad.map_or(0, |i| i as u64 + 1);
        return Err(ctx.bad_index(face_of_triangle[t] as usize, index, n));
    }
    raw.attributes = attributes.finish(&mut raw.notes).map_err(|(line, index)| {
        ctx.at_line(
            line,
            format!("texture coordinate {index} does not exist (the file has fewer `vt`)"),
        )
    })?;
    if skipped_elements > 0 {
        raw.notes.push(format!(
            "skipped {skipped_elements} line/point elements (`l`, `p`): only faces are read"
        ));
    }
    if let Some((line_no, k)) = first_unknown {
        raw.notes.push(format!(
            "ignored {unknown} lines with unknown statements (first at line {line_no}: `{k}`)"
        ));
    }
    Ok(raw)
}

// ---------------------------------------------------------------- OFF

fn read_off(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    let text = String::from_utf8_lossy(bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes));
    // Content lines with their numbers, comments and blank lines dropped.
    let mut lines = text.lines().enumerate().filter_map(|(i, l)| {
        let content = match l.find('#') {
            Some(k) => &l[..k],
            None => l,
        };
        let content = content.trim();
        (!content.is_empty()).then_some((i + 1, content))
    });

    let (header_line, header) = lines
        .next()
        .ok_or_else(|| ctx.parse("empty file, expected an `OFF` header"))?;
    let mut header_tokens = header.split_ascii_whitespace();
    let magic = header_tokens.next().unwrap_or("");
    if !matches!(
        magic,
        "OFF" | "COFF" | "NOFF" | "CNOFF" | "STOFF" | "STCOFF" | "STNOFF"
    ) {
        return Err(ctx.at_line(
            header_line,
            format!("expected an `OFF` header, found `{}`", excerpt(magic, 24)),
        ));
    }
    let rest: Vec<&str> = header_tokens.collect();
    if rest.first() == Some(&"BINARY") {
        return Err(ctx.at_line(header_line, "binary OFF is not supported"));
    }
    // The counts may follow the keyword on the same line.
    let (counts_line, counts): (usize, Vec<&str>) = if rest.is_empty() {
        let (l, c) = lines
            .next()
            .ok_or_else(|| ctx.parse("the file ends before the vertex and face counts"))?;
        (l, c.split_ascii_whitespace().collect())
    } else {
        (header_line, rest)
    };
    let count = |k: usize, what: &str| -> Result<usize, MeshError> {
        let token = counts
            .get(k)
            .ok_or_else(|| ctx.at_line(counts_line, format!("missing the {what} count")))?;
        token
            .parse::<usize>()
            .ok()
            .filter(|&c| c <= u32::MAX as usize)
            .ok_or_else(|| {
                ctx.at_line(
                    counts_line,
                    format!("bad {what} count `{}`", excerpt(token, 24)),
                )
            })
    };
    let nv = count(0, "vertex")?;
    let nf = count(1, "face")?;
    // Each vertex line holds at least `0 0 0\n`, each face line `3 0 0 0\n`.
    let present = bytes.len() as u64;
    if nv as u64 * 6 + nf as u64 * 8 > present {
        return Err(ctx.at_line(
            counts_line,
            format!(
                "the header promises {nv} vertices and {nf} faces, which need at least {} \
                 bytes, but the file has {present}",
                nv as u64 * 6 + nf as u64 * 8
            ),
        ));
    }
    ctx.check_size(nv as u64, nf as u64)?;

    let mut raw = Raw::default();
    raw.positions.reserve(nv);
    let mut last_line = counts_line;
    for v in 0..nv {
        let (line_no, line) = lines.next().ok_or_else(|| {
            ctx.parse(format!(
                "the header (line {counts_line}) promises {nv} vertices and {nf} faces, but \
                 the file ends after {v} vertices (line {last_line})"
            ))
        })?;
        last_line = line_no;
        let mut xyz = [0.0f64; 3];
        let mut tokens = line.split_ascii_whitespace();
        for (k, c) in xyz.iter_mut().enumerate() {
            let token = tokens.next().ok_or_else(|| {
                ctx.at_line(
                    line_no,
                    format!("vertex {v} has {k} coordinates, expected 3"),
                )
            })?;
            *c = parse_f64(token).ok_or_else(|| {
                ctx.at_line(line_no, format!("`{}` is not a number", excerpt(token, 24)))
            })?;
        }
        raw.positions.push(Point3::from(xyz));
    }
    let mut polygon: Vec<u32> = Vec::new();
    for f in 0..nf {
        let (line_no, line) = lines.next().ok_or_else(|| {
            ctx.parse(format!(
                "the header (line {counts_line}) promises {nv} vertices and {nf} faces, but \
                 the file ends after {f} faces (line {last_line})"
            ))
        })?;
        last_line = line_no;
        let mut tokens = line.split_ascii_whitespace();
        let first = tokens.next().unwrap_or("");
        let k: usize = first.parse().map_err(|_| {
            ctx.at_line(
                line_no,
                format!("face {f}: `{}` is not a vertex count", excerpt(first, 24)),
            )
        })?;
        if k < 3 {
            return Err(ctx.at_line(
                line_no,
                format!("face {f} has {k} vertices, at least 3 needed"),
            ));
        }
        if raw.triangles.len() + k - 2 > MAX_TRIANGLES {
            ctx.check_size(nv as u64, (raw.triangles.len() + k - 2) as u64)?;
        }
        polygon.clear();
        for j in 0..k {
            let token = tokens.next().ok_or_else(|| {
                ctx.at_line(
                    line_no,
                    format!("face {f} announces {k} vertices but lists {j}"),
                )
            })?;
            let index: i64 = token.parse().map_err(|_| {
                ctx.at_line(
                    line_no,
                    format!("face {f}: `{}` is not a vertex index", excerpt(token, 24)),
                )
            })?;
            polygon.push(checked_index(ctx, f, index, nv)?);
        }
        raw.push_polygon(&polygon);
    }
    Ok(raw)
}

// ---------------------------------------------------------------- PLY

/// One PLY element as read by ply-rs-bw: the coordinates of a vertex (and
/// its texture coordinates and colour, see [`PlyLayout::slot`]), or the
/// index list of a face. Other properties are ignored.
#[derive(Default)]
struct PlyRecord {
    xyz: [f64; 3],
    extra: [f64; 6],
    ints: Vec<i32>,
    uints: Vec<u32>,
    other: Vec<i64>,
}

impl PlyRecord {
    fn set_coord(&mut self, name: &str, value: f64) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult;
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return match PlyLayout::slot(name) {
                    Some(k) => {
                        self.extra[k] = value;
                        PropertyAccessResult::Set
                    }
                    None => PropertyAccessResult::Ignored,
                }
            }
        };
        self.xyz[k] = value;
        PropertyAccessResult::Set
    }

    fn is_index_list(name: &str) -> bool {
        name == "vertex_indices" || name == "vertex_index"
    }

    fn set_other(
        &mut self,
        name: &str,
        values: impl Iterator<Item = i64>,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult;
        if Self::is_index_list(name) {
            self.other = values.collect();
            PropertyAccessResult::Set
        } else {
            PropertyAccessResult::Ignored
        }
    }

    fn indices(&self) -> impl Iterator<Item = i64> + '_ {
        self.ints
            .iter()
            .map(|&i| i as i64)
            .chain(self.uints.iter().map(|&i| i as i64))
            .chain(self.other.iter().copied())
    }
}

impl ply_rs_bw::ply::PropertyAccess for PlyRecord {
    fn new() -> Self {
        Self::default()
    }
    fn set_char(&mut self, n: &str, v: i8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_uchar(&mut self, n: &str, v: u8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_short(&mut self, n: &str, v: i16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_ushort(&mut self, n: &str, v: u16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_int(&mut self, n: &str, v: i32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_uint(&mut self, n: &str, v: u32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_float(&mut self, n: &str, v: f32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_double(&mut self, n: &str, v: f64) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v)
    }
    fn begin_list_int(&mut self, n: &str, _len: usize) -> ply_rs_bw::ply::BeginList<'_, i32> {
        if Self::is_index_list(n) {
            ply_rs_bw::ply::BeginList::Fill(&mut self.ints)
        } else {
            ply_rs_bw::ply::BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, n: &str, _len: usize) -> ply_rs_bw::ply::BeginList<'_, u32> {
        if Self::is_index_list(n) {
            ply_rs_bw::ply::BeginList::Fill(&mut self.uints)
        } else {
            ply_rs_bw::ply::BeginList::UseSetter
        }
    }
    fn set_list_char(&mut self, n: &str, v: Vec<i8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_uchar(&mut self, n: &str, v: Vec<u8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_short(&mut self, n: &str, v: Vec<i16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_ushort(&mut self, n: &str, v: Vec<u16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_int(&mut self, n: &str, v: Vec<i32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_uint(&mut self, n: &str, v: Vec<u32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
}

fn read_ply(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    use ply_rs_bw::parser::{Parser, Reader};
    use ply_rs_bw::ply::{PropertyType, ScalarType};

    if !bytes.starts_with(b"ply") {
        return Err(ctx.parse("not a PLY file (it does not start with `ply`)"));
    }
    let parser = Parser::<PlyRecord>::new();
    let mut reader = Reader::new(std::io::Cursor::new(bytes));
    let ply_error =
        |e: ply_rs_bw::parser::ParseError| ctx.parse(format!("PLY: {}", ply_message(&e)));
    let header = parser.read_header(&mut reader).map_err(ply_error)?;
    check_ply_budget(
        ctx,
        &header,
        bytes.len() as u64 - reader.get_ref().position(),
    )?;

    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| ctx.parse("PLY header declares no `vertex` element"))?;
    for axis in ["x", "y", "z"] {
        match vertex.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => {
                return Err(ctx.parse(format!("PLY vertex property `{axis}` is a list")))
            }
            None => return Err(ctx.parse(format!("PLY vertex element has no `{axis}` property"))),
        }
    }
    let layout = PlyLayout::new(
        &|name| match vertex.properties.get(name).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(t)) => Some(match t {
                ScalarType::Char | ScalarType::UChar => 1,
                ScalarType::Short | ScalarType::UShort => 2,
                ScalarType::Int | ScalarType::UInt => 4,
                ScalarType::Float | ScalarType::Double => 0,
            }),
            _ => None,
        },
    );
    let nv = vertex.count;
    if nv > u32::MAX as usize {
        return Err(ctx.parse(format!(
            "PLY declares {nv} vertices, more than u32 indices hold"
        )));
    }
    let face_list = header.elements.get("face").map(|face| {
        face.properties
            .values()
            .find(|p| PlyRecord::is_index_list(&p.name))
            .map(|p| p.data_type.clone())
    });
    match face_list {
        Some(None) => {
            return Err(
                ctx.parse("PLY face element has no `vertex_indices` (or `vertex_index`) property")
            )
        }
        Some(Some(PropertyType::List(_, ScalarType::Float | ScalarType::Double))) => {
            return Err(ctx.parse("PLY face indices are floating point, expected integers"))
        }
        Some(Some(PropertyType::Scalar(_))) => {
            return Err(ctx.parse("PLY face `vertex_indices` is not a list"))
        }
        _ => {}
    }

    let mut raw = Raw::default();
    let mut polygon: Vec<u32> = Vec::new();
    let mut skipped: Vec<String> = Vec::new();
    for (name, element) in &header.elements {
        let records = parser
            .read_payload_for_element(&mut reader, element, &header)
            .map_err(ply_error)?;
        match name.as_str() {
            "vertex" => {
                raw.positions = records.iter().map(|r| Point3::from(r.xyz)).collect();
                let extra: Vec<[f64; 6]> = records.iter().map(|r| r.extra).collect();
                raw.attributes = layout.attributes(&extra);
            }
            "face" => {
                for (f, r) in records.iter().enumerate() {
                    if raw.triangles.len() + r.indices().count() > MAX_TRIANGLES + 2 {
                        return Err(ctx.over_limit(
                            raw.positions.len() as u64,
                            (raw.triangles.len() + r.indices().count()) as u64 - 2,
                        ));
                    }
                    polygon.clear();
                    for index in r.indices() {
                        polygon.push(checked_index(ctx, f, index, nv)?);
                    }
                    if polygon.len() < 3 {
                        return Err(ctx.parse(format!(
                            "PLY face {f} has {} vertices, at least 3 needed",
                            polygon.len()
                        )));
                    }
                    raw.push_polygon(&polygon);
                }
            }
            other => skipped.push(format!("`{}` ({})", excerpt(other, 24), element.count)),
        }
    }
    if !skipped.is_empty() {
        raw.notes
            .push(format!("ignored PLY elements {}", skipped.join(", ")));
    }
    Ok(raw)
}

/// A ply-rs error as one line, without the copy of the offending line it
/// includes (which could be any bytes of the file).
fn ply_message(e: &ply_rs_bw::parser::ParseError) -> String {
    let text = e.to_string();
    let kept: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("String:"))
        .collect();
    excerpt(&one_line(&kept.join(" ")), 200)
}

/// Check every element count of a PLY header against the bytes after the
/// header (each record needs at least its fixed-size properties and list
/// counts in binary, two characters per property in ascii) and against the
/// mesh limits, before ply-rs allocates a record for each.
fn check_ply_budget(
    ctx: &Ctx,
    header: &ply_rs_bw::ply::Header,
    payload: u64,
) -> Result<(), MeshError> {
    use ply_rs_bw::ply::{Encoding, PropertyType, ScalarType};
    let size = |t: &ScalarType| -> u64 {
        match t {
            ScalarType::Char | ScalarType::UChar => 1,
            ScalarType::Short | ScalarType::UShort => 2,
            ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
            ScalarType::Double => 8,
        }
    };
    let ascii = matches!(header.encoding, Encoding::Ascii);
    let mut needed: u64 = 0;
    for (name, element) in &header.elements {
        let count = element.count as u64;
        let min_record: u64 = if ascii {
            (2 * element.properties.len() as u64).max(1)
        } else {
            element
                .properties
                .values()
                .map(|p| match &p.data_type {
                    PropertyType::Scalar(t) => size(t),
                    PropertyType::List(index, _) => size(index),
                })
                .sum()
        };
        let name = excerpt(name, 24);
        if count > 0 && min_record == 0 {
            return Err(ctx.parse(format!(
                "PLY element `{name}` has no properties but declares {count} records"
            )));
        }
        let limit = if name == "vertex" {
            MAX_VERTICES
        } else {
            MAX_TRIANGLES
        };
        if count > limit as u64 {
            return Err(MeshError::Refused {
                path: ctx.path.to_path_buf(),
                reason: format!(
                    "PLY element `{name}` declares {count} records, more than the limit of \
                     {limit}"
                ),
            });
        }
        needed = needed.saturating_add(count.saturating_mul(min_record));
        if needed > payload {
            return Err(ctx.parse(format!(
                "PLY header declares {count} `{name}` records (at least {min_record} bytes \
                 each), but only {payload} bytes follow the header"
            )));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- STL

fn read_stl(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    let binary_size = |n: u32| 84u64 + 50 * n as u64;
    let declared = (bytes.len() >= 84)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]));
    let size_matches = declared.is_some_and(|n| binary_size(n) == bytes.len() as u64);
    let head = &bytes[..bytes.len().min(512)];
    let looks_like_text = head
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    // Binary files may also begin with `solid`: trust the size formula then,
    // unless the start of the file is plain text.
    let ascii = bytes.starts_with(b"solid") && (!size_matches || looks_like_text);

    let mut data: Vec<u8>;
    let mut notes = Vec::new();
    if ascii {
        data = bytes.to_vec();
        // stl_io wants `solid ` with a space.
        if data.get(5).is_none_or(|&b| b != b' ') {
            data.insert(5, b' ');
        }
    } else {
        let Some(n) = declared else {
            return Err(ctx.parse(format!(
                "not an STL file: {} bytes is too short for a binary STL header (84 bytes) \
                 and it does not start with `solid`",
                bytes.len()
            )));
        };
        let expected = binary_size(n);
        if n as usize > MAX_TRIANGLES {
            return Err(ctx.over_limit(0, u64::from(n)));
        }
        if (bytes.len() as u64) < expected {
            return Err(ctx.parse(format!(
                "truncated binary STL: the header declares {n} triangles ({expected} bytes), \
                 but the file has {} bytes",
                bytes.len()
            )));
        }
        if (bytes.len() as u64) > expected {
            notes.push(format!(
                "ignored {} bytes after the {n} triangles of the binary STL",
                bytes.len() as u64 - expected
            ));
        }
        data = bytes[..expected as usize].to_vec();
        // A binary header may begin with `solid`; hide it from stl_io's probe.
        data[0] = 0;
    }
    let mut cursor = std::io::Cursor::new(data);
    let stl_error = |e: std::io::Error| {
        let kind = if ascii { "ascii" } else { "binary" };
        ctx.parse(format!(
            "{kind} STL: {}",
            excerpt(&one_line(&e.to_string()), 200)
        ))
    };
    let triangles = stl_io::create_stl_reader(&mut cursor).map_err(stl_error)?;

    // Weld exactly identical positions (−0 equals +0), in order of first use:
    // the corners are a mesh of one vertex per corner, welded exactly.
    let mut corners = TriMesh::default();
    for t in triangles {
        let t = t.map_err(stl_error)?;
        if corners.triangles.len() >= MAX_TRIANGLES {
            return Err(ctx.over_limit(0, corners.triangles.len() as u64 + 1));
        }
        let first = corners.positions.len() as u32;
        for v in &t.vertices {
            corners
                .positions
                .push(Point3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64));
        }
        corners.triangles.push([first, first + 1, first + 2]);
    }
    let weld = super::weld::Weld::new(&corners, 0.0);
    let mut raw = Raw {
        triangles: corners
            .triangles
            .iter()
            .map(|t| t.map(|c| weld.welded_of[c as usize]))
            .collect(),
        ..Raw::default()
    };
    if !raw.triangles.is_empty() {
        notes.insert(
            0,
            format!(
                "welded {} STL corners into {} vertices (exactly identical positions)",
                weld.welded_of.len(),
                weld.mesh.positions.len()
            ),
        );
    }
    raw.positions = weld.mesh.positions;
    raw.welded_from = Some(weld.welded_of);
    raw.notes = notes;
    Ok(raw)
}

// ---------------------------------------------------------------- glTF

/// Most JSON objects in a glTF file's JSON: each becomes a struct of a few
/// hundred bytes, so `{},` repeated would otherwise grow 100× in memory.
const MAX_GLTF_JSON_OBJECTS: usize = 1_000_000;

/// Parse glTF or GLB `bytes` (the file `path`) and read its buffers: the
/// GLB binary chunk, base64 `data:` URIs, and relative URIs through
/// `sandbox` (never outside the glTF's folder tree unless allowed; at most
/// [`limits::MAX_GLTF_BUFFER_BYTES`] in all). Each buffer must hold its
/// declared `byteLength`. Images are not read.
///
/// # Errors
/// [`MeshError::Parse`] for a malformed file, [`MeshError::Refused`] for a
/// URI the sandbox refuses or a size over a limit.
pub fn import_gltf(
    path: &Path,
    bytes: &[u8],
    sandbox: &Sandbox,
) -> Result<(gltf::Document, Vec<gltf::buffer::Data>), MeshError> {
    let ctx = Ctx { path, sandbox };
    let json: &[u8] = if bytes.starts_with(b"glTF") {
        // Check the GLB header ourselves: gltf trusts its length field.
        if bytes.len() < 20 {
            return Err(ctx.parse(format!("truncated GLB: {} bytes", bytes.len())));
        }
        let word =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let length = word(8) as usize;
        if length < 20 || length > bytes.len() {
            return Err(ctx.parse(format!(
                "truncated GLB: the header declares {length} bytes, the file has {}",
                bytes.len()
            )));
        }
        let json_len = word(12) as usize;
        bytes
            .get(20..20usize.saturating_add(json_len))
            .ok_or_else(|| {
                ctx.parse(format!(
                    "truncated GLB: the JSON chunk declares {json_len} bytes, the file has {}",
                    bytes.len()
                ))
            })?
    } else {
        bytes
    };
    let objects = json_object_count(json);
    if objects > MAX_GLTF_JSON_OBJECTS {
        return Err(MeshError::Refused {
            path: path.to_path_buf(),
            reason: format!(
                "the glTF JSON holds {objects} objects, more than the limit of \
                 {MAX_GLTF_JSON_OBJECTS}"
            ),
        });
    }
    let gltf_error =
        |e: gltf::Error| ctx.parse(format!("glTF: {}", excerpt(&one_line(&e.to_string()), 200)));
    // gltf's validation indexes the accessors with POSITION's index before
    // checking it (a panic on a bad index): check that first, then validate.
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(gltf_error)?;
    let root = document.into_json();
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let targets = primitive.targets.iter().flatten().flat_map(|t| {
                [&t.positions, &t.normals, &t.tangents]
                    .into_iter()
                    .flatten()
                    .map(|i| i.value())
            });
            let bad = primitive
                .attributes
                .values()
                .map(|i| i.value())
                .chain(targets)
                .find(|&i| i >= accessors);
            if let Some(i) = bad {
                return Err(ctx.parse(format!(
                    "glTF mesh {m} primitive {p} refers to accessor {i}, but there are {accessors}"
                )));
            }
        }
    }
    let document = gltf::Document::from_json(root).map_err(gltf_error)?;
    let buffers = gltf_buffers(&ctx, &document, blob)?;
    Ok((document, buffers))
}

/// Number of `{` outside JSON strings.
fn json_object_count(json: &[u8]) -> usize {
    let (mut count, mut in_string, mut escaped) = (0usize, false, false);
    for &b in json {
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
        } else if b == b'"' {
            in_string = true;
        } else if b == b'{' {
            count += 1;
        }
    }
    count
}

fn read_gltf(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    use gltf::mesh::Mode;

    let (document, buffers) = import_gltf(ctx.path, bytes, ctx.sandbox)?;

    // Roots: the default scene, else the first scene, else all parentless nodes.
    let roots: Vec<gltf::Node> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for child in node.children() {
                    is_child[child.index()] = true;
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };

    let mut raw = Raw::default();
    let mut attributes = GltfAttributes::default();
    // Primitives of one node that share their vertex accessors share vertices.
    let mut shared_vertices: std::collections::HashMap<(usize, Vec<(String, usize)>), usize> =
        Default::default();
    let mut skipped: Vec<String> = Vec::new();
    let mut converted = 0usize;
    let mut primitives = 0usize;
    // Depth-first, children in order. Each node is visited once: a node
    // reached again (a cycle, or a node with two parents, which glTF
    // forbids) is an error, so a small file cannot expand exponentially.
    let mut visited = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, Matrix4<f64>)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, Matrix4::identity()))
        .collect();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(ctx.parse(format!(
                "glTF node {} is reached twice (a cycle, or a node with two parents)",
                node.index()
            )));
        }
        let local = node.transform().matrix();
        let local = Matrix4::from_fn(|r, c| local[c][r] as f64);
        let world_from_local = parent * local;
        if let Some(mesh) = node.mesh() {
            let flip = world_from_local.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
            for primitive in mesh.primitives() {
                let label = || {
                    format!(
                        "mesh {} primitive {} ({:?})",
                        mesh.name().map_or(mesh.index().to_string(), |s| format!(
                            "`{}`",
                            excerpt(s, 40)
                        )),
                        primitive.index(),
                        primitive.mode()
                    )
                };
                let mode = primitive.mode();
                if !matches!(
                    mode,
                    Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
                ) {
                    skipped.push(label());
                    continue;
                }
                let Some(accessor) = primitive.get(&gltf::Semantic::Positions) else {
                    skipped.push(format!("{} without POSITION", label()));
                    continue;
                };
                if raw.positions.len() + accessor.count() > MAX_VERTICES {
                    return Err(ctx.over_limit(
                        (raw.positions.len() + accessor.count()) as u64,
                        raw.triangles.len() as u64,
                    ));
                }
                let local_positions = read_accessor(&accessor, &buffers, 3)
                    .map_err(|d| ctx.parse(format!("glTF {} POSITION: {d}", label())))?;
                let count = local_positions.len() / 3;
                let indices: Vec<u32> = match primitive.indices() {
                    Some(a) => {
                        if a.dimensions() != gltf::accessor::Dimensions::Scalar {
                            return Err(
                                ctx.parse(format!("glTF {} indices are not scalars", label()))
                            );
                        }
                        if raw.triangles.len() + triangles_from(mode, a.count()) > MAX_TRIANGLES {
                            return Err(ctx.over_limit(
                                raw.positions.len() as u64,
                                (raw.triangles.len() + triangles_from(mode, a.count())) as u64,
                            ));
                        }
                        read_accessor(&a, &buffers, 1)
                            .map_err(|d| ctx.parse(format!("glTF {} indices: {d}", label())))?
                            .into_iter()
                            .map(|i| i as u32)
                            .collect()
                    }
                    None => {
                        if raw.triangles.len() + triangles_from(mode, count) > MAX_TRIANGLES {
                            return Err(ctx.over_limit(
                                raw.positions.len() as u64,
                                (raw.triangles.len() + triangles_from(mode, count)) as u64,
                            ));
                        }
                        (0..count as u32).collect()
                    }
                };
                let mut key: Vec<(String, usize)> = primitive
                    .attributes()
                    .map(|(s, a)| (s.to_string(), a.index()))
                    .collect();
                key.sort();
                let shared = shared_vertices.get(&(node.index(), key.clone())).copied();
                let offset = shared.unwrap_or(raw.positions.len());
                if offset + count > u32::MAX as usize {
                    return Err(ctx.parse("glTF has more vertices than u32 indices hold"));
                }
                if shared.is_none() {
                    shared_vertices.insert((node.index(), key), offset);
                    raw.positions
                        .extend(local_positions.chunks_exact(3).map(|p| {
                            Point3::from_homogeneous(
                                world_from_local * nalgebra::Vector4::new(p[0], p[1], p[2], 1.0),
                            )
                            .unwrap_or_else(|| Point3::new(f64::NAN, f64::NAN, f64::NAN))
                        }));
                }
                let triangles = match mode {
                    Mode::Triangles => indices
                        .chunks_exact(3)
                        .map(|c| [c[0], c[1], c[2]])
                        .collect::<Vec<_>>(),
                    Mode::TriangleStrip => {
                        converted += 1;
                        (2..indices.len())
                            .map(|i| {
                                let (a, b, c) = (indices[i - 2], indices[i - 1], indices[i]);
                                if i % 2 == 0 {
                                    [a, b, c]
                                } else {
                                    [b, a, c]
                                }
                            })
                            .collect()
                    }
                    _ => {
                        converted += 1;
                        (2..indices.len())
                            .map(|i| [indices[0], indices[i - 1], indices[i]])
                            .collect()
                    }
                };
                let face_base = raw.triangles.len();
                let faces = triangles.len();
                for (f, t) in triangles.into_iter().enumerate() {
                    if let Some(&bad) = t.iter().find(|&&i| i as usize >= count) {
                        return Err(ctx.bad_index(face_base + f, bad as u64, count));
                    }
                    let t = t.map(|i| i + offset as u32);
                    raw.triangles
                        .push(if flip { [t[0], t[2], t[1]] } else { t });
                }
                let vertices = if shared.is_none() { count } else { 0 };
                // Every texture coordinate set costs 16 bytes per vertex of
                // the whole mesh: a file may not declare thousands.
                let sets = primitive
                    .attributes()
                    .filter(|(s, _)| matches!(s, gltf::Semantic::TexCoords(_)))
                    .count();
                if sets > MAX_TEXCOORD_SETS {
                    return Err(ctx.parse(format!(
                        "glTF {} has {sets} texture coordinate sets, more than the limit of \
                         {MAX_TEXCOORD_SETS}",
                        label()
                    )));
                }
                attributes
                    .primitive(&primitive, vertices, face_base, faces, &|a, dims| {
                        read_accessor(a, &buffers, dims)
                    })
                    .map_err(|d| ctx.parse(format!("glTF {} {d}", label())))?;
                primitives += 1;
            }
        }
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world_from_local));
        }
    }
    let materials = gltf_materials(ctx, bytes, &document, &buffers)?;
    raw.attributes = attributes.finish(materials);
    if primitives > 1 {
        raw.notes.push(format!(
            "concatenated {primitives} glTF triangle primitives in scene order"
        ));
    }
    if converted > 0 {
        raw.notes.push(format!(
            "converted {converted} triangle strips/fans to triangles"
        ));
    }
    if !skipped.is_empty() {
        let more = skipped.len().saturating_sub(8);
        raw.notes.push(format!(
            "skipped {} non-triangle glTF primitives: {}{}",
            skipped.len(),
            skipped[..skipped.len() - more].join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ));
    }
    Ok(raw)
}

/// The data of every buffer of a glTF document: the GLB's binary chunk, or
/// what [`read_uri`] reads (at most [`limits::MAX_GLTF_BUFFER_BYTES`] in all).
fn gltf_buffers(
    ctx: &Ctx,
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<gltf::buffer::Data>, MeshError> {
    let mut buffers = Vec::new();
    let mut total = 0u64;
    for buffer in document.buffers() {
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                ctx.parse(format!(
                    "glTF buffer {} refers to the GLB binary chunk, but there is none",
                    buffer.index()
                ))
            })?,
            gltf::buffer::Source::Uri(uri) => {
                let left = limits::MAX_GLTF_BUFFER_BYTES.saturating_sub(total);
                read_uri(ctx, uri, left).map_err(|e| {
                    e.with_context(ctx.path, &format!("glTF buffer {}", buffer.index()))
                })?
            }
        };
        if data.len() < buffer.length() {
            return Err(ctx.parse(format!(
                "glTF buffer {} declares {} bytes but holds {}",
                buffer.index(),
                buffer.length(),
                data.len()
            )));
        }
        total += data.len() as u64;
        if total > limits::MAX_GLTF_BUFFER_BYTES {
            return Err(MeshError::Refused {
                path: ctx.path.to_path_buf(),
                reason: format!(
                    "the glTF buffers hold more than the limit of {}",
                    limits::human_bytes(limits::MAX_GLTF_BUFFER_BYTES.into())
                ),
            });
        }
        while !data.len().is_multiple_of(4) {
            data.push(0);
        }
        buffers.push(gltf::buffer::Data(data));
    }
    Ok(buffers)
}

/// The bytes a glTF URI refers to, through the sandbox
/// ([`Sandbox::read_gltf_uri`]): a base64 `data:` URI's, or a file's,
/// relative to the input's folder and inside its folder tree (or an allowed
/// folder), a regular file of at most `max` bytes. Every file a glTF input
/// refers to (buffers and images) is read here.
fn read_uri(ctx: &Ctx, uri: &str, max: u64) -> Result<Vec<u8>, crate::sandbox::ReadError> {
    ctx.sandbox.read_gltf_uri(ctx.path, uri, max)
}

impl crate::sandbox::ReadError {
    /// As a [`MeshError`] about `path`, the reason prefixed with `what`.
    fn with_context(self, path: &Path, what: &str) -> MeshError {
        let reason = match self {
            crate::sandbox::ReadError::Refused { reason, .. } => reason,
            crate::sandbox::ReadError::Io { path: p, error } => format!(
                "{}: {error}",
                crate::util::text::printable(&p.display().to_string())
            ),
        };
        MeshError::Refused {
            path: path.to_path_buf(),
            reason: format!("{what}: {reason}"),
        }
    }
}

/// The glTF's materials, textures, samplers and images (images read
/// through [`read_uri`] or from their buffer views).
fn gltf_materials(
    ctx: &Ctx,
    bytes: &[u8],
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<Option<super::attributes::Materials>, MeshError> {
    if document.materials().len() == 0 {
        return Ok(None);
    }
    // The raw JSON keeps what gltf-json's typed structs would drop (extensions).
    let json_bytes: std::borrow::Cow<[u8]> = if bytes.starts_with(b"glTF") {
        gltf::binary::Glb::from_slice(bytes)
            .map_err(|e| ctx.parse(format!("glTF: {}", excerpt(&one_line(&e.to_string()), 200))))?
            .json
    } else {
        std::borrow::Cow::Borrowed(bytes)
    };
    let json: serde_json::Value = serde_json::from_slice(&json_bytes).map_err(|e| {
        ctx.parse(format!(
            "glTF JSON: {}",
            excerpt(&one_line(&e.to_string()), 200)
        ))
    })?;
    // All images together, embedded or not, read at most this much: many
    // images naming one large view or file would otherwise copy it each time.
    let budget = std::cell::Cell::new(limits::MAX_GLTF_BUFFER_BYTES);
    let spend = |n: usize| -> Result<(), String> {
        let left = budget.get();
        if n as u64 > left {
            return Err(format!(
                "the images hold more than the limit of {}",
                limits::human_bytes(limits::MAX_GLTF_BUFFER_BYTES.into())
            ));
        }
        budget.set(left - n as u64);
        Ok(())
    };
    let view_bytes = |k: usize| -> Result<Vec<u8>, String> {
        let view = document
            .views()
            .nth(k)
            .ok_or_else(|| format!("buffer view {k} does not exist"))?;
        spend(view.length())?;
        let data = buffers
            .get(view.buffer().index())
            .ok_or("missing buffer data")?;
        view.offset()
            .checked_add(view.length())
            .and_then(|end| data.get(view.offset()..end))
            .map(<[u8]>::to_vec)
            .ok_or_else(|| format!("buffer view {k} runs past its buffer"))
    };
    super::io_attributes::gltf_materials(&json, &view_bytes, &mut |uri| {
        let bytes = read_uri(ctx, uri, budget.get()).map_err(|e| match e {
            crate::sandbox::ReadError::Refused { reason, .. } => reason,
            crate::sandbox::ReadError::Io { path, error } => format!(
                "{}: {error}",
                crate::util::text::printable(&path.display().to_string())
            ),
        })?;
        spend(bytes.len())?;
        Ok(bytes)
    })
    .map_err(|e| ctx.parse(format!("glTF {}", excerpt(&e, 300))))
}

/// Most TEXCOORD_n sets of one glTF primitive.
const MAX_TEXCOORD_SETS: usize = 8;

/// Most elements in one glTF accessor (indices of the largest allowed mesh).
const MAX_ACCESSOR_ELEMENTS: usize = 3 * MAX_TRIANGLES;

/// Most triangles `n` indices of a primitive in `mode` make.
fn triangles_from(mode: gltf::mesh::Mode, n: usize) -> usize {
    match mode {
        gltf::mesh::Mode::Triangles => n / 3,
        _ => n.saturating_sub(2),
    }
}

/// Read an accessor's components as f64, `count × dims` values, applying
/// sparse substitution and integer normalization. Every range is checked.
fn read_accessor(
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
    dims: usize,
) -> Result<Vec<f64>, String> {
    use gltf::accessor::{DataType, Dimensions};

    let multiplicity = match accessor.dimensions() {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        other => return Err(format!("unexpected accessor type {other:?}")),
    };
    if multiplicity != dims {
        return Err(format!(
            "expected {dims} components per element, found {:?}",
            accessor.dimensions()
        ));
    }
    let data_type = accessor.data_type();
    let component = data_type.size();
    let element = component * dims;
    let count = accessor.count();
    let normalized = accessor.normalized();
    let decode = |b: &[u8]| -> f64 {
        let v = match data_type {
            DataType::I8 => b[0] as i8 as f64,
            DataType::U8 => b[0] as f64,
            DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        };
        if !normalized {
            return v;
        }
        match data_type {
            DataType::I8 => (v / 127.0).max(-1.0),
            DataType::U8 => v / 255.0,
            DataType::I16 => (v / 32767.0).max(-1.0),
            DataType::U16 => v / 65535.0,
            _ => v,
        }
    };
    // The bytes of a buffer view, range-checked.
    let view_bytes = |view: &gltf::buffer::View| -> Result<&[u8], String> {
        let data = buffers
            .get(view.buffer().index())
            .ok_or("missing buffer data")?;
        let end = view
            .offset()
            .checked_add(view.length())
            .ok_or("buffer view overflows")?;
        data.get(view.offset()..end)
            .ok_or_else(|| format!("buffer view {} runs past its buffer", view.index()))
    };
    // Budget first: an accessor without a buffer view (zeros, perhaps with
    // sparse values) has a count that no bytes in the file back.
    if count > MAX_ACCESSOR_ELEMENTS {
        return Err(format!(
            "accessor {} has {count} elements, more than the limit of {MAX_ACCESSOR_ELEMENTS}",
            accessor.index()
        ));
    }
    // Then the view's bytes, before allocating anything for them.
    let dense = match accessor.view() {
        Some(view) => {
            let bytes = view_bytes(&view)?;
            let stride = view.stride().unwrap_or(element).max(element);
            Some(strided(bytes, accessor.offset(), stride, count, element)?)
        }
        None => None,
    };
    let mut out = Vec::new();
    out.try_reserve_exact(count * dims)
        .map_err(|_| format!("not enough memory for {count} accessor elements"))?;
    out.resize(count * dims, 0.0f64);
    if let Some(elements) = dense {
        for (i, e) in elements.into_iter().enumerate() {
            for k in 0..dims {
                out[i * dims + k] = decode(&e[k * component..]);
            }
        }
    }
    if let Some(sparse) = accessor.sparse() {
        use gltf::accessor::sparse::IndexType;
        let n = sparse.count();
        let idx = sparse.indices();
        let index_size = match idx.index_type() {
            IndexType::U8 => 1,
            IndexType::U16 => 2,
            IndexType::U32 => 4,
        };
        let index_bytes = view_bytes(&idx.view())?;
        let indices = strided(index_bytes, idx.offset(), index_size, n, index_size)?;
        let values = sparse.values();
        let value_bytes = view_bytes(&values.view())?;
        let values = strided(value_bytes, values.offset(), element, n, element)?;
        for (ib, vb) in indices.into_iter().zip(values) {
            let i = match index_size {
                1 => ib[0] as usize,
                2 => u16::from_le_bytes([ib[0], ib[1]]) as usize,
                _ => u32::from_le_bytes([ib[0], ib[1], ib[2], ib[3]]) as usize,
            };
            if i >= count {
                return Err(format!(
                    "sparse index {i} is past the accessor's {count} elements"
                ));
            }
            for k in 0..dims {
                out[i * dims + k] = decode(&vb[k * component..]);
            }
        }
    }
    Ok(out)
}

/// `n` elements of `size` bytes at `offset` with `stride` in `bytes`, range-checked.
fn strided(
    bytes: &[u8],
    offset: usize,
    stride: usize,
    n: usize,
    size: usize,
) -> Result<Vec<&[u8]>, String> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let end = (n - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(offset))
        .and_then(|s| s.checked_add(size))
        .ok_or("accessor range overflows")?;
    if end > bytes.len() {
        return Err(format!(
            "{n} elements need {end} bytes, the buffer view has {}",
            bytes.len()
        ));
    }
    Ok((0..n)
        .map(|i| &bytes[offset + i * stride..offset + i * stride + size])
        .collect())
}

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
