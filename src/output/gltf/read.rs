//! GLB → positions, for checks, tests and `merge`: the rest positions of a
//! file's first primitive ([`read_glb_positions`], through a sandbox:
//! [`read_glb_positions_in`], from bytes: [`glb_positions_from_bytes`]) and
//! a morph sequence's frames ([`read_glb_morph_frames`]). Every accessor's
//! range is checked against its view before anything is read.

use nalgebra::Point3;
use std::path::Path;

/// Positions of the first primitive of the first mesh in a glTF/GLB file,
/// as f64 (the file holds f32). For a morph sequence these are the rest
/// positions; see [`read_glb_morph_frames`] for the frames.
///
/// # Errors
/// A message naming `path` if the file cannot be read or holds no positions.
pub fn read_glb_positions(path: &Path) -> Result<Vec<Point3<f64>>, String> {
    read_glb_positions_in(path, &crate::sandbox::Sandbox::new())
}

/// [`read_glb_positions`] with the file and the buffers it names read through
/// `sandbox` (buffers only inside the file's folder tree unless allowed;
/// every size capped; every accessor range checked before it is read).
///
/// # Errors
/// A message naming `path`.
pub fn read_glb_positions_in(
    path: &Path,
    sandbox: &crate::sandbox::Sandbox,
) -> Result<Vec<Point3<f64>>, String> {
    let bytes = sandbox
        .read(path, crate::limits::MAX_CHECK_FILE_BYTES)
        .map_err(|e| e.to_string())?;
    glb_positions_from_bytes(path, &bytes, sandbox)
}

/// [`read_glb_positions_in`] on `bytes` already read from `path` (the
/// entry point of the `check` fuzz target).
///
/// # Errors
/// A message naming `path`.
pub fn glb_positions_from_bytes(
    path: &Path,
    bytes: &[u8],
    sandbox: &crate::sandbox::Sandbox,
) -> Result<Vec<Point3<f64>>, String> {
    let (doc, buffers) =
        crate::mesh::io::import_gltf(path, bytes, sandbox).map_err(|e| e.to_string())?;
    let prim = first_primitive(&doc, path)?;
    let accessor = prim
        .get(&gltf::Semantic::Positions)
        .ok_or_else(|| format!("{}: the first primitive has no POSITION", path.display()))?;
    check_accessor(&accessor, &buffers, path)?;
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions = reader
        .read_positions()
        .ok_or_else(|| format!("{}: the first primitive has no POSITION", path.display()))?;
    Ok(positions.map(point_f64).collect())
}

/// The frames of a morph sequence written by [`MorphSequenceWriter`]: for each
/// morph target of the first primitive of the first mesh, base + delta, as
/// f64 (computed in f32, as a viewer would), with the target names from
/// `mesh.extras.targetNames` (empty strings where missing).
///
/// # Errors
/// A message naming `path` if the file cannot be read or is not shaped so.
pub fn read_glb_morph_frames(path: &Path) -> Result<Vec<MorphFrame>, String> {
    let (doc, buffers) = import_checked(path, &crate::sandbox::Sandbox::new())?;
    let prim = first_primitive(&doc, path)?;
    if let Some(a) = prim.get(&gltf::Semantic::Positions) {
        check_accessor(&a, &buffers, path)?;
    }
    for target in prim.morph_targets() {
        if let Some(a) = target.positions() {
            check_accessor(&a, &buffers, path)?;
        }
    }
    let names: Vec<String> = doc
        .meshes()
        .next()
        .and_then(|m| m.extras().as_ref().map(|e| e.get().to_owned()))
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| {
            v.get("targetNames")?.as_array().map(|a| {
                a.iter()
                    .map(|n| n.as_str().unwrap_or("").to_owned())
                    .collect()
            })
        })
        .unwrap_or_default();
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let base: Vec<[f32; 3]> = reader
        .read_positions()
        .ok_or_else(|| format!("{}: the first primitive has no POSITION", path.display()))?
        .collect();
    let mut frames = Vec::new();
    for (k, (pos, _, _)) in reader.read_morph_targets().enumerate() {
        let deltas =
            pos.ok_or_else(|| format!("{}: morph target {k} has no POSITION", path.display()))?;
        let p: Vec<Point3<f64>> = base
            .iter()
            .zip(deltas)
            .map(|(b, d)| point_f64([b[0] + d[0], b[1] + d[1], b[2] + d[2]]))
            .collect();
        if p.len() != base.len() {
            return Err(format!(
                "{}: morph target {k} has {} positions, the base {}",
                path.display(),
                p.len(),
                base.len()
            ));
        }
        frames.push(MorphFrame {
            name: names.get(k).cloned().unwrap_or_default(),
            positions: p,
        });
    }
    Ok(frames)
}

/// One frame read back from a morph sequence by [`read_glb_morph_frames`].
#[derive(Clone, Debug, PartialEq)]
pub struct MorphFrame {
    /// The morph target's name (`mesh.extras.targetNames`), or empty.
    pub name: String,
    /// Base + delta, `#V`.
    pub positions: Vec<Point3<f64>>,
}

/// Read and parse a glTF/GLB file and its buffers through `sandbox` (see
/// [`crate::mesh::io::import_gltf`]).
fn import_checked(
    path: &Path,
    sandbox: &crate::sandbox::Sandbox,
) -> Result<(gltf::Document, Vec<gltf::buffer::Data>), String> {
    let bytes = sandbox
        .read(path, crate::limits::MAX_CHECK_FILE_BYTES)
        .map_err(|e| e.to_string())?;
    crate::mesh::io::import_gltf(path, &bytes, sandbox).map_err(|e| e.to_string())
}

/// Refuse an accessor that is sparse, has no buffer view, or whose elements
/// run past its view: gltf's reader would otherwise allocate or read
/// from the header's count alone.
fn check_accessor(
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
    path: &Path,
) -> Result<(), String> {
    let err = |what: String| format!("{}: accessor {}: {what}", path.display(), accessor.index());
    if accessor.sparse().is_some() {
        return Err(err("sparse accessors are not read here".into()));
    }
    let view = accessor
        .view()
        .ok_or_else(|| err("no buffer view".into()))?;
    let element = accessor.size();
    let stride = view.stride().unwrap_or(element).max(element);
    let count = accessor.count();
    let data_len = buffers.get(view.buffer().index()).map_or(0, |d| d.len());
    let view_end = view.offset().checked_add(view.length());
    let needed = match count {
        0 => Some(0),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(accessor.offset()))
            .and_then(|x| x.checked_add(element)),
    };
    match (view_end, needed) {
        (Some(end), Some(need)) if end <= data_len && need <= view.length() => Ok(()),
        _ => Err(err(format!(
            "{count} elements of {element} bytes do not fit its buffer view ({} bytes)",
            view.length()
        ))),
    }
}

fn first_primitive<'a>(
    doc: &'a gltf::Document,
    path: &Path,
) -> Result<gltf::Primitive<'a>, String> {
    doc.meshes()
        .next()
        .and_then(|m| m.primitives().next())
        .ok_or_else(|| format!("{}: the file holds no mesh primitive", path.display()))
}

fn point_f64(p: [f32; 3]) -> Point3<f64> {
    Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}
