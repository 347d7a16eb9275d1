//! USD stages as text (`.usda`): one `UsdGeom.Mesh` whose points, normals
//! and extent are time-sampled at every frame, for Houdini, Omniverse,
//! usdview and Blender's USD importer.
//!
//! The mesh is the per-vertex layout the GLBs use (the input's vertices in
//! their order; OBJ vertices split by texture coordinate after them, see
//! [`Surface::layout`]), so sample `k` equals the frame GLB `k` vertex for
//! vertex. Stage metadata: `upAxis = "Y"` and `metersPerUnit = 1` (glTF's
//! axes and metres, so an importer places it like the GLBs),
//! `startTimeCode`/`endTimeCode` the first and last frame numbers and
//! `timeCodesPerSecond` the scene's fps. Normals are `primvars:normals`
//! (vertex interpolation), computed on the welded surface like the GLBs';
//! texture coordinate set 0 is `primvars:st` (vertex interpolation, `v`
//! flipped: USD's origin is the bottom-left corner, glTF's the top-left).
//!
//! [`UsdaWriter`] streams: each frame's samples go to unnamed temporary
//! files as they come (memory flat in the frame count), and
//! [`UsdaWriter::finish`] writes the stage atomically.

use crate::mesh::Surface;
use nalgebra::{Point3, Vector3};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

/// A prim name from any text: letters, digits and `_`, not starting with a digit.
pub fn prim_name(text: &str) -> String {
    let mut s: String = text
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// `(x, y, z)`, each the shortest decimal that reads back to the same
/// `f32` (by zmij: std's `Display` took ~11% of a 100k-vertex full
/// render's CPU for the points and normals, zmij ~2.5%).
fn write_vec3<W: Write>(w: &mut W, v: [f32; 3]) -> std::io::Result<()> {
    write_tuple(w, &v)
}

/// `(a, b, …)`, each as [`write_vec3`] writes them.
fn write_tuple<W: Write>(w: &mut W, values: &[f32]) -> std::io::Result<()> {
    let mut buf = zmij::Buffer::new();
    w.write_all(b"(")?;
    for (i, &x) in values.iter().enumerate() {
        if i > 0 {
            w.write_all(b", ")?;
        }
        w.write_all(buf.format(x).as_bytes())?;
    }
    w.write_all(b")")
}

fn write_vec3s<W: Write>(w: &mut W, values: impl Iterator<Item = [f32; 3]>) -> std::io::Result<()> {
    w.write_all(b"[")?;
    for (i, v) in values.enumerate() {
        if i > 0 {
            w.write_all(b", ")?;
        }
        write_vec3(w, v)?;
    }
    w.write_all(b"]")
}

/// An extent, `[(lo), (hi)]`.
fn write_extent<W: Write>(w: &mut W, [lo, hi]: [[f32; 3]; 2]) -> std::io::Result<()> {
    w.write_all(b"[")?;
    write_vec3(w, lo)?;
    w.write_all(b", ")?;
    write_vec3(w, hi)?;
    w.write_all(b"]")
}

fn f32s(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn extent(points: &[Point3<f64>]) -> [[f32; 3]; 2] {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for (k, c) in f32s(p).into_iter().enumerate() {
            lo[k] = lo[k].min(c);
            hi[k] = hi[k].max(c);
        }
    }
    if points.is_empty() {
        [[0.0; 3]; 2]
    } else {
        [lo, hi]
    }
}

/// The stage header, the mesh's topology, its rest points and texture
/// coordinates, up to where the time samples go.
fn write_head<W: Write>(
    w: &mut W,
    surface: &Surface,
    rest: &[Point3<f64>],
    name: &str,
    frames: Option<(usize, usize, f64)>,
) -> std::io::Result<()> {
    let prim = prim_name(name);
    writeln!(w, "#usda 1.0\n(")?;
    writeln!(w, "    defaultPrim = \"{prim}\"")?;
    writeln!(
        w,
        "    doc = \"written by tubemorph {}\"",
        env!("CARGO_PKG_VERSION")
    )?;
    if let Some((start, end, fps)) = frames {
        writeln!(w, "    startTimeCode = {start}")?;
        writeln!(w, "    endTimeCode = {end}")?;
        writeln!(w, "    timeCodesPerSecond = {fps}")?;
        writeln!(w, "    framesPerSecond = {fps}")?;
    }
    writeln!(w, "    metersPerUnit = 1")?;
    writeln!(w, "    upAxis = \"Y\"\n)\n")?;
    writeln!(w, "def Xform \"{prim}\" (\n    kind = \"component\"\n)\n{{")?;
    writeln!(w, "    def Mesh \"mesh\"\n    {{")?;
    writeln!(w, "        uniform bool doubleSided = 1")?;
    writeln!(w, "        uniform token orientation = \"rightHanded\"")?;
    writeln!(w, "        uniform token subdivisionScheme = \"none\"")?;
    let triangles = surface.layout_triangles();
    write!(w, "        int[] faceVertexCounts = [")?;
    for i in 0..triangles.len() {
        w.write_all(if i > 0 { b", 3" } else { b"3" })?;
    }
    writeln!(w, "]")?;
    write!(w, "        int[] faceVertexIndices = [")?;
    for (i, t) in triangles.iter().enumerate() {
        if i > 0 {
            w.write_all(b", ")?;
        }
        write!(w, "{}, {}, {}", t[0], t[1], t[2])?;
    }
    writeln!(w, "]")?;
    let rest = surface.layout(rest);
    write!(w, "        point3f[] points = ")?;
    write_vec3s(w, rest.iter().map(f32s))?;
    writeln!(w)?;
    write!(w, "        float3[] extent = ")?;
    write_extent(w, extent(&rest))?;
    writeln!(w)?;
    if !surface.attributes.texcoords.is_empty() {
        let st = surface.layout_texcoords(0);
        write!(w, "        texCoord2f[] primvars:st = [")?;
        for (i, t) in st.iter().enumerate() {
            if i > 0 {
                w.write_all(b", ")?;
            }
            write_tuple(w, &[t[0] as f32, (1.0 - t[1]) as f32])?;
        }
        writeln!(w, "] (\n            interpolation = \"vertex\"\n        )")?;
    }
    Ok(())
}

fn normals_of(surface: &Surface, positions: &[Point3<f64>]) -> Vec<[f32; 3]> {
    laid_out_f32(surface, &surface.normals(positions))
}

/// Per-vertex normals (`#V`) in the surface's layout, in single precision.
fn laid_out_f32(surface: &Surface, n: &[Vector3<f64>]) -> Vec<[f32; 3]> {
    surface
        .layout(n)
        .iter()
        .map(|v| [v.x as f32, v.y as f32, v.z as f32])
        .collect()
}

/// A static stage: the surface at `positions` (`#V`), no time samples.
///
/// # Errors
/// The I/O error.
pub fn write_usda(
    path: &Path,
    surface: &Surface,
    positions: &[Point3<f64>],
    name: &str,
) -> std::io::Result<()> {
    crate::output::atomic::write_atomic_with(path, |w| {
        write_head(w, surface, positions, name, None)?;
        write!(w, "        normal3f[] primvars:normals = ")?;
        write_vec3s(w, normals_of(surface, positions).into_iter())?;
        writeln!(w, " (\n            interpolation = \"vertex\"\n        )")?;
        writeln!(w, "    }}\n}}")
    })
}

/// One time-sampled attribute being streamed to an unnamed temporary file.
struct Samples {
    out: BufWriter<File>,
}

impl Samples {
    fn new(dir: Option<&Path>) -> std::io::Result<Samples> {
        let file = match dir {
            Some(d) => tempfile::tempfile_in(d)?,
            None => tempfile::tempfile()?,
        };
        Ok(Samples {
            out: BufWriter::with_capacity(1 << 20, file),
        })
    }

    fn copy_into<W: Write>(self, w: &mut W) -> std::io::Result<()> {
        let mut f = self.out.into_inner().map_err(|e| e.into_error())?;
        f.rewind()?;
        std::io::copy(&mut f, w)?;
        Ok(())
    }
}

/// A time-sampled stage written frame by frame (see the module docs).
pub struct UsdaWriter {
    surface: Surface,
    rest: Vec<Point3<f64>>,
    name: String,
    fps: f64,
    points: Samples,
    normals: Samples,
    extents: Samples,
    first: Option<usize>,
    last: usize,
}

impl UsdaWriter {
    /// Start a stage of `surface` (rest positions `rest`, `#V`) named `name`
    /// at `fps`, its samples spooled into unnamed files in `spool_dir` (put
    /// them on the disk the stage goes to; `None`: the system's temporary
    /// folder).
    ///
    /// # Errors
    /// The I/O error creating the temporary sample files.
    pub fn new(
        surface: Surface,
        rest: &[Point3<f64>],
        name: &str,
        fps: f64,
        spool_dir: Option<&Path>,
    ) -> std::io::Result<Self> {
        Ok(UsdaWriter {
            surface,
            rest: rest.to_vec(),
            name: name.to_string(),
            fps,
            points: Samples::new(spool_dir)?,
            normals: Samples::new(spool_dir)?,
            extents: Samples::new(spool_dir)?,
            first: None,
            last: 0,
        })
    }

    /// Add frame `frame` (its number, increasing) with `positions` (`#V`)
    /// and their vertex normals when already computed
    /// (`surface.normals(positions)` of this writer's surface, as another
    /// writer of the frame needs them too); `None` computes them.
    ///
    /// # Errors
    /// The I/O error.
    ///
    /// # Panics
    /// If `normals` has another length than `positions` (a caller bug).
    pub fn add_frame(
        &mut self,
        frame: usize,
        positions: &[Point3<f64>],
        normals: Option<&[Vector3<f64>]>,
    ) -> std::io::Result<()> {
        let normals = self.surface.normals_unless_given(positions, normals);
        let layout = self.surface.layout(positions);
        let sep = if self.first.is_some() { ",\n" } else { "" };
        self.first.get_or_insert(frame);
        self.last = frame;
        write!(self.points.out, "{sep}            {frame}: ")?;
        write_vec3s(&mut self.points.out, layout.iter().map(f32s))?;
        write!(self.normals.out, "{sep}            {frame}: ")?;
        write_vec3s(
            &mut self.normals.out,
            laid_out_f32(&self.surface, &normals).into_iter(),
        )?;
        write!(self.extents.out, "{sep}            {frame}: ")?;
        write_extent(&mut self.extents.out, extent(&layout))?;
        Ok(())
    }

    /// Write the stage to `path` (atomically).
    ///
    /// # Errors
    /// The I/O error.
    pub fn finish(self, path: &Path) -> std::io::Result<()> {
        let UsdaWriter {
            surface,
            rest,
            name,
            fps,
            points,
            normals,
            extents,
            first,
            last,
        } = self;
        let first = first.unwrap_or(1);
        crate::output::atomic::write_atomic_with(path, |w| {
            write_head(
                w,
                &surface,
                &rest,
                &name,
                Some((first, last.max(first), fps)),
            )?;
            writeln!(w, "        point3f[] points.timeSamples = {{")?;
            points.copy_into(w)?;
            writeln!(w, "\n        }}")?;
            writeln!(w, "        float3[] extent.timeSamples = {{")?;
            extents.copy_into(w)?;
            writeln!(w, "\n        }}")?;
            writeln!(w, "        normal3f[] primvars:normals (\n            interpolation = \"vertex\"\n        )")?;
            writeln!(w, "        normal3f[] primvars:normals.timeSamples = {{")?;
            normals.copy_into(w)?;
            writeln!(w, "\n        }}")?;
            writeln!(w, "    }}\n}}")
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prim_names_are_identifiers() {
        assert_eq!(prim_name("colon sine-2"), "colon_sine_2");
        assert_eq!(prim_name("3d"), "_3d");
        assert_eq!(prim_name(""), "_");
    }
}
