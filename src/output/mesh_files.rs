//! Mesh files out: a [`Surface`] (or a bare [`TriMesh`]) with new
//! positions as OBJ, PLY, STL, OFF, GLB or USD (`.usda`), with every
//! attribute the format can hold. The formats are the ones `mesh::io`
//! reads (chosen by extension the same way), and the errors are
//! [`MeshError`]s, as for reading.

use crate::mesh::attributes::Component;
use crate::mesh::io::{format_of, Format};
use crate::mesh::{MeshError, Surface, TriMesh};
use nalgebra::{Point3, Vector3};
use std::io::Write;
use std::path::Path;

/// Write `positions` on `surface`; the format follows the extension (.obj,
/// .ply, .glb, .stl, .off, .usda). Written to a temporary file and renamed.
///
/// `positions`: `#V`, one per vertex of the surface, in its order. Per format:
///
/// - OBJ: `v` in vertex order (with ` r g b` when the input has vertex
///   colours), the first texture coordinate set as `vt` — the input's own
///   `vt` list and `f v/vt` corners when the input was an OBJ, one `vt` per
///   vertex otherwise — and the faces in order. Positions reload bit for bit.
/// - PLY (binary little endian): `double x y z`, `float s t`, `uchar` (or
///   `float`, as the input had them) `red green blue [alpha]`, in the
///   surface's per-vertex layout ([`Surface::layout`]: split by (vertex,
///   `vt`) pair when texture coordinates are per corner).
/// - GLB: the per-vertex layout, f32 positions, normals smooth over the
///   welded surface, every `TEXCOORD_n` (in the input's component type),
///   `COLOR_0`, and the input's glTF materials, textures, samplers and
///   images, one primitive per material group. External images are copied
///   beside the file as `<file stem>_image<k>_<name>` and referenced by that
///   name; embedded ones go into the binary chunk.
/// - STL, OFF: positions and faces only.
/// - USDA: a static stage, see [`super::usd`].
///
/// # Errors
/// [`MeshError::UnsupportedWriteFormat`] for another extension,
/// [`MeshError::Io`] if a file cannot be written.
///
/// # Panics
/// If `positions.len() != surface.vertex_count`.
#[track_caller]
pub fn write_surface(
    path: &Path,
    surface: &Surface,
    positions: &[Point3<f64>],
) -> Result<(), MeshError> {
    assert_eq!(
        positions.len(),
        surface.vertex_count,
        "write_surface: {} positions for a surface of {} vertices",
        positions.len(),
        surface.vertex_count
    );
    let unsupported = || MeshError::UnsupportedWriteFormat {
        path: path.to_path_buf(),
    };
    let io = |error| MeshError::Io {
        path: path.to_path_buf(),
        error,
    };
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("usda"))
    {
        let stem = path
            .file_stem()
            .map_or_else(|| "mesh".to_owned(), |s| s.to_string_lossy().into_owned());
        return super::usd::write_usda(path, surface, positions, &stem).map_err(io);
    }
    let format = format_of(path).ok_or_else(unsupported)?;
    use super::atomic::write_atomic_with as atomic;
    let triangles = &surface.triangles;
    match format {
        Format::Obj => atomic(path, |w| write_obj(w, surface, positions)),
        Format::Off => atomic(path, |w| {
            writeln!(w, "OFF\n{} {} 0", positions.len(), triangles.len())?;
            for p in positions {
                writeln!(w, "{} {} {}", p.x, p.y, p.z)?;
            }
            for t in triangles {
                writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
            }
            Ok(())
        }),
        Format::Ply => atomic(path, |w| write_ply(w, surface, positions)),
        Format::Stl => atomic(path, |w| {
            let stl = triangles.iter().map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                let n = (b - a).cross(&(c - a));
                let n = n.try_normalize(0.0).unwrap_or_else(Vector3::zeros);
                let vertex =
                    |p: Point3<f64>| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32]);
                stl_io::Triangle {
                    normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                    vertices: [vertex(a), vertex(b), vertex(c)],
                }
            });
            stl_io::write_stl(w, stl)
        }),
        Format::Glb => {
            let stem = path
                .file_stem()
                .map_or_else(|| "mesh".to_owned(), |s| s.to_string_lossy().into_owned());
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            if let Some(m) = &surface.attributes.materials {
                super::gltf::write_external_images(m, dir, &stem)
                    .map_err(|(file, error)| MeshError::Io { path: file, error })?;
            }
            super::gltf::write_surface_glb(path, surface, positions, &stem)
        }
        Format::Gltf => return Err(unsupported()),
    }
    .map_err(io)
}

/// Write `positions` with `mesh`'s triangles and nothing else; the format
/// follows the extension (.obj, .ply, .glb, .stl, .off). Written to a
/// temporary file and renamed. [`write_surface`] also writes the input's
/// attributes.
///
/// `positions`: `#V`, one per vertex of `mesh` (e.g. a deformed frame);
/// `mesh.triangles`: `#F`. OBJ, OFF (shortest round-trip decimal) and PLY
/// (binary little endian, `double` coordinates) reproduce the f64 positions
/// bit for bit on reload; STL and GLB store f32. STL, which has no shared
/// vertices, writes each triangle's corners and a unit face normal.
///
/// # Errors
/// [`MeshError::UnsupportedWriteFormat`] for another extension,
/// [`MeshError::Io`] if the file cannot be written.
///
/// # Panics
/// If `positions.len() != mesh.positions.len()`.
#[track_caller]
pub fn write_mesh(path: &Path, mesh: &TriMesh, positions: &[Point3<f64>]) -> Result<(), MeshError> {
    assert_eq!(
        positions.len(),
        mesh.positions.len(),
        "write_mesh: {} positions for a mesh of {} vertices",
        positions.len(),
        mesh.positions.len()
    );
    write_surface(path, &Surface::plain(mesh), positions)
}

fn write_obj(
    w: &mut impl Write,
    surface: &Surface,
    positions: &[Point3<f64>],
) -> std::io::Result<()> {
    let a = &surface.attributes;
    writeln!(w, "# written by tubemorph")?;
    match &a.colors {
        Some(c) => {
            for (p, c) in positions.iter().zip(&c.values) {
                writeln!(w, "v {} {} {} {} {} {}", p.x, p.y, p.z, c[0], c[1], c[2])?;
            }
        }
        None => {
            for p in positions {
                writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
            }
        }
    }
    let uv = a.texcoords.first();
    if let Some(t) = uv {
        for v in &t.values {
            writeln!(w, "vt {} {}", v[0], v[1])?;
        }
    }
    for (f, t) in surface.triangles.iter().enumerate() {
        let vt = |k: usize| -> Option<u32> {
            let set = uv?;
            match &set.corners {
                Some(c) => Some(c[f][k]).filter(|&i| i != u32::MAX),
                None => Some(t[k]),
            }
        };
        match (vt(0), vt(1), vt(2)) {
            (Some(a), Some(b), Some(c)) => writeln!(
                w,
                "f {}/{} {}/{} {}/{}",
                t[0] + 1,
                a + 1,
                t[1] + 1,
                b + 1,
                t[2] + 1,
                c + 1
            )?,
            _ => writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?,
        }
    }
    Ok(())
}

fn write_ply(
    w: &mut impl Write,
    surface: &Surface,
    positions: &[Point3<f64>],
) -> std::io::Result<()> {
    let a = &surface.attributes;
    let p = surface.layout(positions);
    let triangles = surface.layout_triangles();
    let uv = (!a.texcoords.is_empty()).then(|| surface.layout_texcoords(0));
    let colors = a.colors.as_ref().map(|c| (surface.layout(&c.values), c));
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by tubemorph\n\
         element vertex {}\nproperty double x\nproperty double y\nproperty double z\n",
        p.len()
    )?;
    if uv.is_some() {
        write!(w, "property float s\nproperty float t\n")?;
    }
    if let Some((_, c)) = &colors {
        let ty = if c.component == Component::F32 {
            "float"
        } else {
            "uchar"
        };
        for name in ["red", "green", "blue"] {
            writeln!(w, "property {ty} {name}")?;
        }
        if c.alpha {
            writeln!(w, "property {ty} alpha")?;
        }
    }
    write!(
        w,
        "element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        triangles.len()
    )?;
    for (i, q) in p.iter().enumerate() {
        for c in [q.x, q.y, q.z] {
            w.write_all(&c.to_le_bytes())?;
        }
        if let Some(uv) = &uv {
            for c in uv[i] {
                w.write_all(&(c as f32).to_le_bytes())?;
            }
        }
        if let Some((values, c)) = &colors {
            let n = if c.alpha { 4 } else { 3 };
            for &x in &values[i][..n] {
                if c.component == Component::F32 {
                    w.write_all(&x.to_le_bytes())?;
                } else {
                    w.write_all(&[(x.clamp(0.0, 1.0) * 255.0).round() as u8])?;
                }
            }
        }
    }
    for t in triangles {
        w.write_all(&[3u8])?;
        for i in t {
            w.write_all(&i.to_le_bytes())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extension() {
        let m = TriMesh::default();
        let e = write_mesh(Path::new("mesh.gltf"), &m, &[]).unwrap_err();
        assert!(e.to_string().contains("mesh.gltf"));
    }
}
