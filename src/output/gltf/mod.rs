//! Stage 5a: glTF 2.0 binary (GLB) writers and a small reader for checks.
//!
//! Takes positions (f64, one per vertex, `#V`) and triangles (`u32` vertex
//! indices, `#F`) and gives GLB files, written as f32:
//!
//! - [`mesh_glb_bytes`]: one triangle mesh with recomputed smooth normals.
//! - [`skeleton_glb_bytes`]: the mesh plus debug polylines (the centerline as
//!   a `LINE_STRIP`, each cross section as a `LINE_LOOP`), one node each.
//! - [`MorphSequenceWriter`]: a whole animation in one file: the rest mesh as
//!   the base, one morph target per frame, and a `STEP` weights animation
//!   that shows frame `k` (only target `k` at weight 1) at time `k / fps`.
//!   Blender imports the targets as shape keys named from
//!   `mesh.extras.targetNames`, and glTF time `t` as frame `t · fps`.
//! - [`read_glb_positions`] and [`read_glb_morph_frames`]: read positions back
//!   (f32 precision) for checks, tests and `merge` (in `read.rs`; this file
//!   holds the writers and the builder they share).
//!
//! Every file follows what the Khronos validator (`tools/validate_gltf.sh`)
//! asks for: `min`/`max` on every `POSITION` accessor (morph targets and the
//! animation time accessor too), 4-byte aligned offsets, `ELEMENT_ARRAY_BUFFER`
//! views for indices, `ARRAY_BUFFER` views for vertex data, no target on
//! animation views, and unit normals (a vertex whose area-weighted normal is
//! zero gets +Z).
//!
//! Positions must be finite: glTF bounds cannot hold NaN or infinity (the
//! mesh loader refuses such input, and the deformation never makes it).

use crate::mesh::attributes::{Component, ImageSource, Materials};
use crate::mesh::surface::Surface;
use crate::mesh::TriMesh;
use gltf_json as json;
use json::validation::{Checked, USize64};
use json::Index;
use nalgebra::{Point3, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod read;
pub use read::{
    glb_positions_from_bytes, read_glb_morph_frames, read_glb_positions, read_glb_positions_in,
    MorphFrame,
};

const GENERATOR: &str = concat!("tubemorph ", env!("CARGO_PKG_VERSION"));

/// A polyline drawn into a debug GLB (centerline, cross-section loop).
#[derive(Clone, Debug, PartialEq)]
pub struct DebugPolyline {
    /// Points in order, at least two to be drawn.
    pub points: Vec<Point3<f64>>,
    /// `true` draws a `LINE_LOOP` (last point joined to the first), `false` a `LINE_STRIP`.
    pub closed: bool,
    /// Linear RGB colour in [0, 1], used as base colour and emission.
    pub color: [f32; 3],
    /// Node and mesh name.
    pub name: String,
}

/// A GLB holding one triangle mesh: positions as f32, recomputed smooth
/// (area-weighted) normals, u32 indices and one default material.
///
/// `positions`: `#V`; `triangles`: `#F` vertex indices into `positions`.
/// An empty `positions` gives a valid GLB with an empty scene; no triangles
/// but some positions gives a `POINTS` primitive.
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (a caller bug).
///
/// ```
/// use nalgebra::Point3;
/// let p = [Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
/// let glb = tubemorph::output::gltf::mesh_glb_bytes(&p, &[[0, 1, 2]]);
/// assert_eq!(&glb[..4], b"glTF");
/// ```
#[track_caller]
pub fn mesh_glb_bytes(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<u8> {
    check_indices(positions.len(), triangles);
    surface_glb_bytes(&plain_surface(positions, triangles), positions, "mesh")
}

fn plain_surface(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Surface {
    Surface::plain(&TriMesh::from_valid(
        vec![Point3::origin(); positions.len()],
        triangles.to_vec(),
    ))
}

/// A GLB holding `positions` (`#V`) on `surface`: its per-vertex layout
/// ([`Surface::layout`]), f32 positions, normals smooth over the welded
/// surface ([`Surface::normals`]), every texture coordinate set
/// (`TEXCOORD_n`, in the input's component type), `COLOR_0`, and the
/// input's materials, textures, samplers and images — one primitive per
/// material group, all sharing the vertex data — or the default material
/// when the input has none.
///
/// Embedded images are stored in the binary chunk; an external image is
/// referenced by its copy's name, [`crate::mesh::attributes::Image::file_name`]
/// with `image_stem` (see [`write_external_images`], which makes the copies).
///
/// # Panics
/// If `positions.len() != surface.vertex_count` (a caller bug).
#[track_caller]
pub fn surface_glb_bytes(
    surface: &Surface,
    positions: &[Point3<f64>],
    image_stem: &str,
) -> Vec<u8> {
    let (b, nodes) = surface_builder(surface, positions, image_stem);
    b.finish(nodes)
}

/// [`surface_glb_bytes`] written straight to `path` (atomically), without
/// the whole file's copy in memory: a sequence's frame GLBs.
///
/// # Errors
/// The I/O error.
///
/// # Panics
/// If `positions.len() != surface.vertex_count` (a caller bug).
#[track_caller]
pub fn write_surface_glb(
    path: &Path,
    surface: &Surface,
    positions: &[Point3<f64>],
    image_stem: &str,
) -> std::io::Result<()> {
    let (b, nodes) = surface_builder(surface, positions, image_stem);
    crate::output::atomic::write_atomic_with(path, |w| b.write_to(nodes, w))
}

/// The GLB of `surface` at `positions`, built up to its nodes.
#[track_caller]
fn surface_builder(
    surface: &Surface,
    positions: &[Point3<f64>],
    image_stem: &str,
) -> (Builder, Vec<Index<json::Node>>) {
    // Room for every vertex attribute (positions, normals, texture
    // coordinates, colours: at most 64 bytes a vertex) and the indices, so
    // the binary chunk is not copied as it grows.
    let capacity = 64 * surface.layout_vertex_count() + 12 * surface.triangles.len();
    let mut b = Builder::new(Vec::with_capacity(capacity));
    let mut nodes = Vec::new();
    if let Some(mesh) = b.surface_mesh("mesh", surface, positions, image_stem, None) {
        nodes.push(b.node("mesh", mesh));
    }
    (b, nodes)
}

/// Copy the external images of `materials` into `dir`, each named
/// [`crate::mesh::attributes::Image::file_name`] with `stem` (what
/// [`surface_glb_bytes`] with that stem refers to), atomically; a copy that
/// already holds the same bytes is left alone. Returns the files.
///
/// # Errors
/// The file that could not be written, with the error.
pub fn write_external_images(
    materials: &Materials,
    dir: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>, (PathBuf, std::io::Error)> {
    let mut out = Vec::new();
    for (k, img) in materials.images.iter().enumerate() {
        let Some(name) = img.file_name(stem, k) else {
            continue;
        };
        let path = dir.join(name);
        // Compare with what is there only if it is a regular file of at most
        // this size (never block on a FIFO or read a device).
        let same = matches!(crate::output::atomic::check_destination(&path), Ok(Some(_)))
            && crate::sandbox::Sandbox::new()
                .read(&path, img.bytes.len() as u64)
                .is_ok_and(|old| old == img.bytes);
        if !same {
            crate::output::atomic::write_atomic(&path, &img.bytes)
                .map_err(|e| (path.clone(), e))?;
        }
        out.push(path);
    }
    Ok(out)
}

/// A debug GLB: the triangle mesh (as in [`mesh_glb_bytes`], normals smooth
/// across vertices at the same place) plus each polyline as its own mesh and
/// node, with its own coloured material.
///
/// Nodes come in this order: the mesh (named `mesh`), then the polylines in
/// the order given, named after [`DebugPolyline::name`]. Open polylines are
/// `LINE_STRIP` primitives, closed ones `LINE_LOOP`. A polyline with fewer
/// than two points still gets its named node, but without a mesh.
///
/// The line materials are plain metallic-roughness materials with the colour
/// as base colour and as emission (so they read as flat colour in most
/// viewers); `KHR_materials_unlit` would need gltf-json's feature of that name.
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (a caller bug).
#[track_caller]
pub fn skeleton_glb_bytes(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    polylines: &[DebugPolyline],
) -> Vec<u8> {
    check_indices(positions.len(), triangles);
    let mut b = Builder::new(Vec::new());
    let mut nodes = Vec::new();
    // Normals smooth across seams: vertices at the same place are one point.
    let weld = crate::mesh::weld::Weld::new(
        &TriMesh::from_valid(positions.to_vec(), triangles.to_vec()),
        0.0,
    );
    let surface = Surface::welded(&weld, Default::default());
    if let Some(mesh) = b.surface_mesh("mesh", &surface, positions, "mesh", None) {
        nodes.push(b.node("mesh", mesh));
    }
    for line in polylines {
        if line.points.len() < 2 {
            nodes.push(b.root.push(json::Node {
                name: Some(line.name.clone()),
                ..Default::default()
            }));
            continue;
        }
        let data: Vec<[f32; 3]> = line.points.iter().map(to_f32).collect();
        let offset = b.append_vec3(&data);
        let pos = b.vec3_accessor(offset, &data, true, Some(json::buffer::Target::ArrayBuffer));
        let [r, g, bl] = line.color.map(|c| c.clamp(0.0, 1.0));
        let material = b.root.push(json::Material {
            name: Some(line.name.clone()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([r, g, bl, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(1.0),
                ..Default::default()
            },
            emissive_factor: json::material::EmissiveFactor([r, g, bl]),
            ..Default::default()
        });
        let mode = if line.closed {
            json::mesh::Mode::LineLoop
        } else {
            json::mesh::Mode::LineStrip
        };
        let mesh = b.root.push(json::Mesh {
            extensions: None,
            extras: None,
            name: Some(line.name.clone()),
            primitives: vec![json::mesh::Primitive {
                attributes: BTreeMap::from([(
                    Checked::Valid(json::mesh::Semantic::Positions),
                    pos,
                )]),
                extensions: None,
                extras: None,
                indices: None,
                material: Some(material),
                mode: Checked::Valid(mode),
                targets: None,
            }],
            weights: None,
        });
        nodes.push(b.node(&line.name, mesh));
    }
    b.finish(nodes)
}

/// Streams an animation into one GLB of morph targets: the rest mesh is the
/// base, every frame is one target (POSITION deltas, and NORMAL deltas unless
/// turned off with [`MorphSequenceWriter::with_normals`]), and a `STEP`
/// weights animation shows frame `k` alone at time `k / fps`.
///
/// Frames are kept in memory as f32 deltas, already laid out as the file's
/// binary chunk: 12 bytes per vertex per frame for positions, 12 more for
/// normals (20k vertices × 100 frames ≈ 49 MB with normals). That is
/// inherent to a single-file morph sequence. The weights animation holds
/// `frames²` floats (1000 frames: 4 MB). A GLB cannot exceed 4 GiB.
///
/// ```no_run
/// use nalgebra::Point3;
/// use tubemorph::output::gltf::MorphSequenceWriter;
/// let rest = vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
/// let mut w = MorphSequenceWriter::new(&rest, &[[0, 1, 2]], 24.0);
/// for k in 0..10 {
///     let frame: Vec<_> = rest.iter().map(|p| p + nalgebra::Vector3::z() * k as f64).collect();
///     w.add_frame(&format!("frame_{k:04}"), &frame);
/// }
/// w.finish(std::path::Path::new("out/scene.glb"))?;
/// # Ok::<(), std::io::Error>(())
/// ```
pub struct MorphSequenceWriter {
    surface: Surface,
    /// Rest positions, `#V` of the surface.
    rest: Vec<Point3<f64>>,
    /// Rest positions and normals in the surface's per-vertex layout.
    rest_layout: Vec<Point3<f64>>,
    rest_normals: Vec<Vector3<f64>>,
    image_stem: String,
    fps: f64,
    normals: bool,
    /// Frame deltas as little-endian f32, the start of the binary chunk,
    /// spooled to an unnamed temporary file as they come (memory stays flat
    /// in the frame count); created at the first frame.
    spool: Option<std::io::BufWriter<std::fs::File>>,
    /// Folder for the spool (the system's temporary folder by default).
    spool_dir: Option<std::path::PathBuf>,
    /// Bytes spooled so far.
    spooled: usize,
    frames: Vec<FrameTarget>,
    /// The first spool error, reported by [`MorphSequenceWriter::finish`].
    error: Option<std::io::Error>,
}

/// Where one frame's deltas sit in `bin`, and their bounds.
struct FrameTarget {
    name: String,
    positions: (usize, [f32; 3], [f32; 3]),
    normals: Option<(usize, [f32; 3], [f32; 3])>,
}

impl MorphSequenceWriter {
    /// A writer for frames of the mesh `rest` (`#V`) with `triangles` (`#F`),
    /// played at `fps` frames per second.
    ///
    /// # Panics
    /// If `fps` is not finite and positive, or a triangle refers to a vertex
    /// outside `rest` (caller bugs: the scene validates its frame rate).
    #[track_caller]
    pub fn new(rest: &[Point3<f64>], triangles: &[[u32; 3]], fps: f64) -> Self {
        check_indices(rest.len(), triangles);
        Self::for_surface(plain_surface(rest, triangles), rest, fps, "sequence")
    }

    /// A writer for frames of `surface` with rest positions `rest` (`#V`),
    /// played at `fps`: as [`MorphSequenceWriter::new`], with the surface's
    /// attributes, materials and per-vertex layout as in
    /// [`surface_glb_bytes`] (external images named with `image_stem`).
    ///
    /// # Panics
    /// If `fps` is not finite and positive, or `rest.len()` is not the
    /// surface's vertex count (caller bugs).
    #[track_caller]
    pub fn for_surface(surface: Surface, rest: &[Point3<f64>], fps: f64, image_stem: &str) -> Self {
        assert!(
            fps.is_finite() && fps > 0.0,
            "frame rate must be positive, got {fps}"
        );
        assert_eq!(
            rest.len(),
            surface.vertex_count,
            "one rest position per vertex"
        );
        MorphSequenceWriter {
            rest_layout: surface.layout(rest).into_owned(),
            rest_normals: surface.layout(&surface.normals(rest)).into_owned(),
            rest: rest.to_vec(),
            surface,
            image_stem: image_stem.to_owned(),
            fps,
            normals: true,
            spool: None,
            spool_dir: None,
            spooled: 0,
            frames: Vec::new(),
            error: None,
        }
    }

    /// Spool frame deltas into `dir` (an unnamed file, gone when the writer
    /// is: put it on the disk the GLB goes to, not a RAM-backed /tmp).
    pub fn with_spool_dir(mut self, dir: &Path) -> Self {
        self.spool_dir = Some(dir.to_path_buf());
        self
    }

    /// Whether to store NORMAL deltas beside the POSITION deltas (default
    /// `true`: viewers that morph normals then shade each frame correctly;
    /// Blender ignores them and recomputes). `false` halves the file.
    ///
    /// # Panics
    /// If frames were already added.
    #[track_caller]
    pub fn with_normals(mut self, normals: bool) -> Self {
        assert!(
            self.frames.is_empty(),
            "with_normals must be set before adding frames"
        );
        self.normals = normals;
        self
    }

    /// Reserve, fallibly and at once, the memory for `frames` frames'
    /// bookkeeping (the deltas themselves are spooled to disk), so that a
    /// sequence too large for the machine fails before the first frame.
    ///
    /// # Errors
    /// The allocator's refusal.
    pub fn try_reserve_frames(
        &mut self,
        frames: usize,
    ) -> Result<(), std::collections::TryReserveError> {
        self.frames.try_reserve_exact(frames)
    }

    /// Number of frames added so far.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Append the next frame (frames play in the order added). `name`
    /// becomes the morph target's (shape key's) name; `positions` has one
    /// entry per rest vertex, in the rest order.
    ///
    /// # Panics
    /// If `positions.len()` differs from the rest vertex count (a caller bug).
    #[track_caller]
    pub fn add_frame(&mut self, name: &str, positions: &[Point3<f64>]) {
        self.add_frame_with_normals(name, positions, None);
    }

    /// Whether frames carry normal targets (see [`MorphSequenceWriter::with_normals`]).
    pub fn writes_normals(&self) -> bool {
        self.normals
    }

    /// [`MorphSequenceWriter::add_frame`] with the frame's vertex normals already
    /// computed (`surface.normals(positions)` of this writer's surface, as
    /// another writer of the same frame needs them too); `None` computes them.
    ///
    /// # Panics
    /// If `positions.len()` differs from the rest vertex count, or `normals`
    /// from `positions` (caller bugs).
    #[track_caller]
    pub fn add_frame_with_normals(
        &mut self,
        name: &str,
        positions: &[Point3<f64>],
        normals: Option<&[Vector3<f64>]>,
    ) {
        assert_eq!(
            positions.len(),
            self.rest.len(),
            "frame {name:?} has {} positions, the rest mesh {}",
            positions.len(),
            self.rest.len()
        );
        let layout = self.surface.layout(positions);
        let deltas = layout
            .iter()
            .zip(&self.rest_layout)
            .map(|(p, r)| vec_f32(&(p - r)));
        let mut bin = Vec::with_capacity(24 * layout.len());
        let at = |(offset, lo, hi): (usize, [f32; 3], [f32; 3])| (self.spooled + offset, lo, hi);
        let pos = at(append_vec3_iter(&mut bin, deltas));
        let normals = self.normals.then(|| {
            let n = self.surface.normals_unless_given(positions, normals);
            let n = self.surface.layout(&n);
            let deltas = n
                .iter()
                .zip(&self.rest_normals)
                .map(|(n, r)| vec_f32(&(n - r)));
            at(append_vec3_iter(&mut bin, deltas))
        });
        if self.error.is_none() {
            if let Err(e) = self.spool_bytes(&bin) {
                self.error = Some(e);
            }
        }
        self.spooled += bin.len();
        self.frames.push(FrameTarget {
            name: name.to_owned(),
            positions: pos,
            normals,
        });
    }

    fn spool_bytes(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        use std::io::Write;
        if self.spool.is_none() {
            let file = match &self.spool_dir {
                Some(dir) => tempfile::tempfile_in(dir)?,
                None => tempfile::tempfile()?,
            };
            self.spool = Some(std::io::BufWriter::with_capacity(1 << 20, file));
        }
        self.spool.as_mut().expect("created above").write_all(bytes)
    }

    /// Write the GLB to `path` atomically (temporary file + rename): the
    /// JSON, then the binary chunk streamed from the spool.
    ///
    /// # Errors
    /// The I/O error (also one met while spooling frames), for the caller
    /// to wrap with the path.
    pub fn finish(self, path: &Path) -> std::io::Result<()> {
        let name = path.file_stem().map_or_else(
            || "sequence".to_owned(),
            |s| s.to_string_lossy().into_owned(),
        );
        let MorphSequenceWriter {
            surface,
            rest,
            image_stem,
            fps,
            spool,
            spooled,
            frames,
            error,
            ..
        } = self;
        if let Some(e) = error {
            return Err(e);
        }
        let mut b = Builder::after(spooled, Vec::new());
        let mut targets = Vec::with_capacity(frames.len());
        let vertex_count = surface.layout_vertex_count();
        for f in &frames {
            let (offset, min, max) = f.positions;
            let positions = Some(b.vec3_accessor_raw(offset, vertex_count, min, max, true));
            let normals = f.normals.map(|(offset, min, max)| {
                b.vec3_accessor_raw(offset, vertex_count, min, max, false)
            });
            targets.push(json::mesh::MorphTarget {
                positions,
                normals,
                tangents: None,
            });
        }
        let names: Vec<&str> = frames.iter().map(|f| f.name.as_str()).collect();
        let Some(mesh) =
            b.surface_mesh(&name, &surface, &rest, &image_stem, Some((targets, &names)))
        else {
            return crate::output::atomic::write_atomic(path, &b.finish(Vec::new()));
        };
        let node = b.node(&name, mesh);
        if !frames.is_empty() {
            let n = frames.len();
            let times: Vec<f32> = (0..n).map(|k| (k as f64 / fps) as f32).collect();
            let offset = b.append_f32(&times);
            let input = b.scalar_accessor(offset, n, Some((times[0], times[n - 1])));
            let offset = b.offset();
            b.bin.reserve(n * n * 4);
            for k in 0..n {
                for t in 0..n {
                    let w: f32 = if t == k { 1.0 } else { 0.0 };
                    b.bin.extend_from_slice(&w.to_le_bytes());
                }
            }
            let output = b.scalar_accessor(offset, n * n, None);
            let mut samplers = Vec::new();
            let sampler = Index::push(
                &mut samplers,
                json::animation::Sampler {
                    extensions: None,
                    extras: None,
                    input,
                    interpolation: Checked::Valid(json::animation::Interpolation::Step),
                    output,
                },
            );
            b.root.push(json::Animation {
                extensions: None,
                extras: None,
                channels: vec![json::animation::Channel {
                    sampler,
                    target: json::animation::Target {
                        extensions: None,
                        extras: None,
                        node,
                        path: Checked::Valid(json::animation::Property::MorphTargetWeights),
                    },
                    extensions: None,
                    extras: None,
                }],
                name: Some(name.clone()),
                samplers,
            });
        }
        let (mut json_bytes, tail) = b.into_parts(vec![node]);
        let mut spool = match spool {
            Some(w) => {
                let mut f = w.into_inner().map_err(|e| e.into_error())?;
                std::io::Seek::rewind(&mut f)?;
                Some(f)
            }
            None => None,
        };
        // GLB: header, JSON chunk (padded with spaces), BIN chunk (the
        // spooled deltas, then the rest; already a multiple of 4).
        while json_bytes.len() % 4 != 0 {
            json_bytes.push(b' ');
        }
        let bin_len = spooled + tail.len();
        let total = 12 + 8 + json_bytes.len() + if bin_len > 0 { 8 + bin_len } else { 0 };
        let total = u32::try_from(total).map_err(|_| {
            std::io::Error::other(format!("a GLB of {total} bytes exceeds glTF's 4 GiB"))
        })?;
        crate::output::atomic::write_atomic_with(path, |w| {
            use std::io::Write;
            w.write_all(b"glTF")?;
            w.write_all(&2u32.to_le_bytes())?;
            w.write_all(&total.to_le_bytes())?;
            w.write_all(&(json_bytes.len() as u32).to_le_bytes())?;
            w.write_all(b"JSON")?;
            w.write_all(&json_bytes)?;
            if bin_len > 0 {
                w.write_all(&(bin_len as u32).to_le_bytes())?;
                w.write_all(b"BIN\0")?;
                if let Some(f) = &mut spool {
                    let copied = std::io::copy(f, w)?;
                    if copied != spooled as u64 {
                        return Err(std::io::Error::other("the morph spool file was truncated"));
                    }
                }
                w.write_all(&tail)?;
            }
            Ok(())
        })
    }
}

#[track_caller]
fn check_indices(vertex_count: usize, triangles: &[[u32; 3]]) {
    if let Some((f, &t)) = triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= vertex_count))
    {
        panic!("triangle {f} {t:?} refers to a vertex outside the {vertex_count} positions");
    }
}

fn to_f32(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn vec_f32(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The glTF component type and byte size of a [`Component`].
fn component_type(c: Component) -> (json::accessor::ComponentType, usize) {
    use json::accessor::ComponentType;
    match c {
        Component::F32 => (ComponentType::F32, 4),
        Component::U8 => (ComponentType::U8, 1),
        Component::U16 => (ComponentType::U16, 2),
    }
}

/// One element's little-endian bytes: f32, or normalized u8/u16 (rounded, so
/// values read from such an accessor are written back unchanged).
fn encode(values: &[f64], c: Component) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * 4);
    for &x in values {
        match c {
            Component::F32 => out.extend_from_slice(&(x as f32).to_le_bytes()),
            Component::U8 => out.push((x.clamp(0.0, 1.0) * 255.0).round() as u8),
            Component::U16 => {
                out.extend_from_slice(&((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes())
            }
        }
    }
    out
}

/// Component-wise bounds of f32 triples (`([0; 3], [0; 3])` for none).
fn bounds(data: impl IntoIterator<Item = [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut it = data.into_iter();
    let Some(first) = it.next() else {
        return ([0.0; 3], [0.0; 3]);
    };
    it.fold((first, first), |(lo, hi), v| {
        (
            [lo[0].min(v[0]), lo[1].min(v[1]), lo[2].min(v[2])],
            [hi[0].max(v[0]), hi[1].max(v[1]), hi[2].max(v[2])],
        )
    })
}

/// Append f32 triples to `bin` (4-byte aligned) and return (offset, min, max).
fn append_vec3_iter(
    bin: &mut Vec<u8>,
    data: impl Iterator<Item = [f32; 3]>,
) -> (usize, [f32; 3], [f32; 3]) {
    pad4(bin);
    let offset = bin.len();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in data {
        for c in 0..3 {
            lo[c] = lo[c].min(v[c]);
            hi[c] = hi[c].max(v[c]);
            bin.extend_from_slice(&v[c].to_le_bytes());
        }
    }
    if offset == bin.len() {
        (offset, [0.0; 3], [0.0; 3])
    } else {
        (offset, lo, hi)
    }
}

fn pad4(bin: &mut Vec<u8>) {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
}

fn json_f32s(v: &[f32]) -> serde_json::Value {
    serde_json::Value::from(
        v.iter()
            .map(|&x| serde_json::Value::from(x))
            .collect::<Vec<_>>(),
    )
}

/// A glTF document under construction with its binary chunk.
struct Builder {
    root: json::Root,
    /// Bytes of the binary chunk that come before `bin` and are not held
    /// here (a morph writer's spooled frame deltas), a multiple of 4.
    base: usize,
    bin: Vec<u8>,
    material: Option<Index<json::Material>>,
    /// The input's `materials`, `textures`, `samplers` and `images`, spliced into the JSON at the end.
    materials: Option<[(&'static str, Vec<serde_json::Value>); 4]>,
}

impl Builder {
    /// Start with `bin` as the beginning of the binary chunk.
    fn new(bin: Vec<u8>) -> Self {
        Self::after(0, bin)
    }

    /// Start after `base` bytes of binary chunk kept elsewhere (accessors
    /// into them are added later), then `bin`.
    fn after(base: usize, bin: Vec<u8>) -> Self {
        debug_assert_eq!(base % 4, 0);
        let root = json::Root {
            asset: json::Asset {
                generator: Some(GENERATOR.to_owned()),
                ..Default::default()
            },
            ..Default::default()
        };
        Builder {
            root,
            base,
            bin,
            material: None,
            materials: None,
        }
    }

    /// Where the next byte of the binary chunk goes.
    fn offset(&self) -> usize {
        self.base + self.bin.len()
    }

    fn append_vec3(&mut self, data: &[[f32; 3]]) -> usize {
        self.base + append_vec3_iter(&mut self.bin, data.iter().copied()).0
    }

    fn append_f32(&mut self, data: &[f32]) -> usize {
        pad4(&mut self.bin);
        let offset = self.offset();
        for x in data {
            self.bin.extend_from_slice(&x.to_le_bytes());
        }
        offset
    }

    fn view(
        &mut self,
        offset: usize,
        length: usize,
        target: Option<json::buffer::Target>,
    ) -> Index<json::buffer::View> {
        debug_assert_eq!(offset % 4, 0);
        self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(length),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Checked::Valid),
            extensions: None,
            extras: None,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn accessor(
        &mut self,
        view: Index<json::buffer::View>,
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        min: Option<serde_json::Value>,
        max: Option<serde_json::Value>,
    ) -> Index<json::Accessor> {
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: None,
            type_: Checked::Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// A VEC3 f32 accessor over `data`, already appended at `offset`.
    fn vec3_accessor(
        &mut self,
        offset: usize,
        data: &[[f32; 3]],
        with_bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> Index<json::Accessor> {
        let (lo, hi) = bounds(data.iter().copied());
        let view = self.view(offset, data.len() * 12, target);
        let (min, max) = if with_bounds {
            (Some(json_f32s(&lo)), Some(json_f32s(&hi)))
        } else {
            (None, None)
        };
        use json::accessor::{ComponentType, Type};
        self.accessor(view, data.len(), ComponentType::F32, Type::Vec3, min, max)
    }

    /// A VEC3 f32 morph-target accessor over `count` triples already
    /// appended at `offset`, with the bounds computed while appending.
    fn vec3_accessor_raw(
        &mut self,
        offset: usize,
        count: usize,
        min: [f32; 3],
        max: [f32; 3],
        with_bounds: bool,
    ) -> Index<json::Accessor> {
        let view = self.view(offset, count * 12, Some(json::buffer::Target::ArrayBuffer));
        let (min, max) = if with_bounds {
            (Some(json_f32s(&min)), Some(json_f32s(&max)))
        } else {
            (None, None)
        };
        use json::accessor::{ComponentType, Type};
        self.accessor(view, count, ComponentType::F32, Type::Vec3, min, max)
    }

    /// A SCALAR f32 animation accessor (no buffer-view target).
    fn scalar_accessor(
        &mut self,
        offset: usize,
        count: usize,
        bounds: Option<(f32, f32)>,
    ) -> Index<json::Accessor> {
        let view = self.view(offset, count * 4, None);
        let (min, max) = match bounds {
            Some((lo, hi)) => (Some(json_f32s(&[lo])), Some(json_f32s(&[hi]))),
            None => (None, None),
        };
        use json::accessor::{ComponentType, Type};
        self.accessor(view, count, ComponentType::F32, Type::Scalar, min, max)
    }

    fn default_material(&mut self) -> Index<json::Material> {
        if let Some(m) = self.material {
            return m;
        }
        let m = self.root.push(json::Material {
            name: Some("tube".to_owned()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([0.8, 0.8, 0.8, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.6),
                ..Default::default()
            },
            ..Default::default()
        });
        self.material = Some(m);
        m
    }

    /// An accessor over `count` elements of `type_` with `component`
    /// components, appended from `bytes` (one element's bytes each, padded
    /// to 4-byte strides as glTF wants for vertex data).
    fn vertex_accessor(
        &mut self,
        elements: impl Iterator<Item = Vec<u8>>,
        count: usize,
        element: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        normalized: bool,
    ) -> Index<json::Accessor> {
        pad4(&mut self.bin);
        let stride = element.next_multiple_of(4);
        let offset = self.offset();
        for e in elements {
            self.bin.extend_from_slice(&e);
            self.bin.resize(self.bin.len() + stride - e.len(), 0);
        }
        let view = self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(count * stride),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: (stride != element).then_some(json::buffer::Stride(stride)),
            name: None,
            target: Some(Checked::Valid(json::buffer::Target::ArrayBuffer)),
            extensions: None,
            extras: None,
        });
        let a = self.accessor(view, count, component, type_, None, None);
        if normalized {
            if let Some(acc) = self.root.accessors.get_mut(a.value()) {
                acc.normalized = true;
            }
        }
        a
    }

    /// The input's materials, textures, samplers and images, to be spliced
    /// into the JSON by [`Builder::into_parts`]; embedded images go into the
    /// binary chunk now.
    fn add_materials(&mut self, m: &Materials, image_stem: &str) {
        let mut images = Vec::with_capacity(m.images.len());
        for (k, img) in m.images.iter().enumerate() {
            let mut obj = img.json.clone();
            match &img.source {
                ImageSource::Embedded => {
                    pad4(&mut self.bin);
                    let offset = self.offset();
                    self.bin.extend_from_slice(&img.bytes);
                    let view = self.view(offset, img.bytes.len(), None);
                    obj.insert("bufferView".into(), serde_json::json!(view.value()));
                    let mime = img.mime_type.as_deref().unwrap_or("image/png");
                    obj.insert("mimeType".into(), serde_json::json!(mime));
                }
                ImageSource::External { .. } => {
                    let name = img.file_name(image_stem, k).unwrap_or_default();
                    obj.insert(
                        "uri".into(),
                        serde_json::json!(urlencoding::encode(&name).into_owned()),
                    );
                    if let Some(mime) = &img.mime_type {
                        obj.insert("mimeType".into(), serde_json::json!(mime));
                    }
                }
            }
            images.push(serde_json::Value::Object(obj));
        }
        self.root.extensions_used = crate::mesh::io_attributes::material_extensions(m);
        self.root.extensions_required = m.extensions_required.clone();
        self.materials = Some([
            ("materials", m.materials.clone()),
            ("textures", m.textures.clone()),
            ("samplers", m.samplers.clone()),
            ("images", images),
        ]);
    }

    /// The mesh of `positions` (`#V`) on `surface`: per-vertex layout,
    /// positions, normals, texture coordinates, colours, indices, one
    /// primitive per material group, with optional morph targets and their
    /// names. `None` for no positions.
    #[track_caller]
    fn surface_mesh(
        &mut self,
        name: &str,
        surface: &Surface,
        positions: &[Point3<f64>],
        image_stem: &str,
        morph: Option<(Vec<json::mesh::MorphTarget>, &[&str])>,
    ) -> Option<Index<json::Mesh>> {
        use json::accessor::{ComponentType, Type};
        use json::buffer::Target;
        use json::mesh::Semantic;
        assert_eq!(
            positions.len(),
            surface.vertex_count,
            "one position per surface vertex"
        );
        if positions.is_empty() {
            return None;
        }
        let layout = surface.layout(positions);
        let p: Vec<[f32; 3]> = layout.iter().map(to_f32).collect();
        let offset = self.append_vec3(&p);
        let pos = self.vec3_accessor(offset, &p, true, Some(Target::ArrayBuffer));
        drop(p);
        let mut attributes = BTreeMap::from([(Checked::Valid(Semantic::Positions), pos)]);
        let triangles = surface.layout_triangles();
        let a = &surface.attributes;
        let mut primitives_indices = Vec::new();
        let mode = if triangles.is_empty() {
            primitives_indices.push((None, None));
            json::mesh::Mode::Points
        } else {
            let n = surface.normals(positions);
            let n: Vec<[f32; 3]> = surface.layout(&n).iter().map(vec_f32).collect();
            let offset = self.append_vec3(&n);
            let nrm = self.vec3_accessor(offset, &n, false, Some(Target::ArrayBuffer));
            attributes.insert(Checked::Valid(Semantic::Normals), nrm);
            for set in 0..a.texcoords.len() {
                let uv = surface.layout_texcoords(set);
                let component = a.texcoords[set].component;
                let (ct, size) = component_type(component);
                let acc = self.vertex_accessor(
                    uv.iter().map(|v| encode(v, component)),
                    uv.len(),
                    2 * size,
                    ct,
                    Type::Vec2,
                    component != Component::F32,
                );
                attributes.insert(Checked::Valid(Semantic::TexCoords(set as u32)), acc);
            }
            if let Some(c) = &a.colors {
                let values = surface.layout(&c.values);
                let dims = if c.alpha { 4 } else { 3 };
                let (ct, size) = component_type(c.component);
                let acc = self.vertex_accessor(
                    values.iter().map(|v| {
                        let v: Vec<f64> = v[..dims].iter().map(|&x| f64::from(x)).collect();
                        encode(&v, c.component)
                    }),
                    values.len(),
                    dims * size,
                    ct,
                    if c.alpha { Type::Vec4 } else { Type::Vec3 },
                    c.component != Component::F32,
                );
                attributes.insert(Checked::Valid(Semantic::Colors(0)), acc);
            }
            // One index accessor per material group (all faces when none).
            let groups: Vec<(usize, usize, Option<u32>)> = match &a.materials {
                Some(_) if !a.face_groups.is_empty() => a
                    .face_groups
                    .iter()
                    .map(|g| (g.start, g.count, g.material))
                    .collect(),
                _ => vec![(0, triangles.len(), None)],
            };
            for (start, len, material) in groups {
                let tris = &triangles[start..start + len];
                pad4(&mut self.bin);
                let offset = self.offset();
                for i in tris.iter().flatten() {
                    self.bin.extend_from_slice(&i.to_le_bytes());
                }
                let view = self.view(offset, tris.len() * 12, Some(Target::ElementArrayBuffer));
                let max = tris.iter().flatten().copied().max().unwrap_or(0);
                let min = tris.iter().flatten().copied().min().unwrap_or(0);
                let indices = self.accessor(
                    view,
                    tris.len() * 3,
                    ComponentType::U32,
                    Type::Scalar,
                    Some(serde_json::json!([min])),
                    Some(serde_json::json!([max])),
                );
                primitives_indices.push((Some(indices), material));
            }
            json::mesh::Mode::Triangles
        };
        let has_materials = match &a.materials {
            Some(m) => {
                if self.materials.is_none() {
                    self.add_materials(m, image_stem);
                }
                true
            }
            None => false,
        };
        let default = (!has_materials).then(|| self.default_material());
        let (targets, extras, weights) = match morph {
            Some((targets, names)) if !targets.is_empty() => {
                let extras = serde_json::value::to_raw_value(&serde_json::json!({
                    "targetNames": names,
                }))
                .ok();
                let weights = vec![0.0; targets.len()];
                (Some(targets), extras, Some(weights))
            }
            _ => (None, None, None),
        };
        let primitives = primitives_indices
            .into_iter()
            .map(|(indices, material)| json::mesh::Primitive {
                attributes: attributes.clone(),
                extensions: None,
                extras: None,
                indices,
                material: match default {
                    Some(d) => Some(d),
                    None => material.map(Index::new),
                },
                mode: Checked::Valid(mode),
                targets: targets.clone(),
            })
            .collect();
        Some(self.root.push(json::Mesh {
            extensions: None,
            extras,
            name: Some(name.to_owned()),
            primitives,
            weights,
        }))
    }

    fn node(&mut self, name: &str, mesh: Index<json::Mesh>) -> Index<json::Node> {
        self.root.push(json::Node {
            mesh: Some(mesh),
            name: Some(name.to_owned()),
            ..Default::default()
        })
    }

    /// The JSON chunk and the binary chunk, with a scene of `nodes`.
    fn into_parts(mut self, nodes: Vec<Index<json::Node>>) -> (Vec<u8>, Vec<u8>) {
        pad4(&mut self.bin);
        if self.offset() > 0 {
            self.root.push(json::Buffer {
                byte_length: USize64::from(self.offset()),
                name: None,
                uri: None,
                extensions: None,
                extras: None,
            });
        }
        // An empty scene cannot be written (`scene.nodes` must not be
        // empty), so a document without nodes has no scene at all.
        if !nodes.is_empty() {
            let scene = self.root.push(json::Scene {
                extensions: None,
                extras: None,
                name: None,
                nodes,
            });
            self.root.scene = Some(scene);
        }
        let mut value = serde_json::to_value(&self.root)
            .expect("serializing a glTF document built in memory cannot fail");
        if let (Some(arrays), Some(obj)) = (self.materials, value.as_object_mut()) {
            for (key, items) in arrays {
                if !items.is_empty() {
                    obj.insert(key.into(), serde_json::Value::Array(items));
                }
            }
        }
        let json_bytes = serde_json::to_vec(&value)
            .expect("serializing a glTF document built in memory cannot fail");
        (json_bytes, self.bin)
    }

    fn finish(self, nodes: Vec<Index<json::Node>>) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_to(nodes, &mut out)
            .expect("writing a GLB into memory cannot fail");
        out
    }

    /// The GLB file (header, JSON chunk, binary chunk) into `w`.
    fn write_to(
        self,
        nodes: Vec<Index<json::Node>>,
        w: &mut impl std::io::Write,
    ) -> std::io::Result<()> {
        let (json_bytes, bin) = self.into_parts(nodes);
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length: 0, // to_writer computes the real length
            },
            json: json_bytes.into(),
            bin: (!bin.is_empty()).then(|| bin.into()),
        };
        glb.to_writer(w).map_err(|e| match e {
            gltf::Error::Io(e) => e,
            other => std::io::Error::other(other.to_string()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(5.0, 5.0, 5.0), // isolated: normal falls back to +Z
        ];
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn mesh_glb_parses_with_bounds_and_unit_normals() {
        let (p, t) = quad();
        let bytes = mesh_glb_bytes(&p, &t);
        let g = gltf::Gltf::from_slice(&bytes).unwrap();
        let acc: Vec<_> = g.accessors().collect();
        let prim = g.meshes().next().unwrap().primitives().next().unwrap();
        let pos = prim.get(&gltf::Semantic::Positions).unwrap();
        assert!(pos.min().is_some() && pos.max().is_some());
        assert_eq!(pos.max().unwrap(), serde_json::json!([5.0, 5.0, 5.0]));
        assert_eq!(prim.indices().unwrap().count(), 6);
        for a in acc {
            let v = a.view().unwrap();
            assert_eq!(v.offset() % 4, 0);
        }
        let blob = g.blob.as_ref().unwrap();
        let reader = prim.reader(|_| Some(&blob[..]));
        for n in reader.read_normals().unwrap() {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn empty_inputs_still_make_valid_files() {
        let bytes = mesh_glb_bytes(&[], &[]);
        let g = gltf::Gltf::from_slice(&bytes).unwrap();
        assert_eq!(g.meshes().count(), 0);
        let bytes = mesh_glb_bytes(&[Point3::origin()], &[]);
        let g = gltf::Gltf::from_slice(&bytes).unwrap();
        let prim = g.meshes().next().unwrap().primitives().next().unwrap();
        assert_eq!(prim.mode(), gltf::mesh::Mode::Points);
    }

    #[test]
    #[should_panic(expected = "outside")]
    fn bad_index_is_a_caller_bug() {
        mesh_glb_bytes(&[Point3::origin()], &[[0, 1, 2]]);
    }
}
