//! glTF / GLB bytes → [`Raw`]: the default scene's node tree with world
//! transforms, every triangle primitive (strips and fans converted), the
//! accessors read with their strides and bounds checked, buffers and images
//! through one sandboxed URI resolver; attributes and materials through
//! [`super::crate::mesh::io_attributes`].

use super::{one_line, Ctx, Raw};
use crate::limits::{self, MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::io_attributes::GltfAttributes;
use crate::mesh::MeshError;
use crate::sandbox::Sandbox;
use crate::util::text::excerpt;
use nalgebra::{Matrix4, Point3};
use std::path::Path;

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

pub(super) fn read_gltf(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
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
) -> Result<Option<crate::mesh::attributes::Materials>, MeshError> {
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
    crate::mesh::io_attributes::gltf_materials(&json, &view_bytes, &mut |uri| {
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

/// Why an accessor cannot be read: the accessor, view, index or counts it
/// is about (the loader adds the primitive and attribute).
#[derive(Debug, PartialEq, thiserror::Error)]
pub(crate) enum AccessorError {
    #[error("unexpected accessor type {0:?}")]
    Type(gltf::accessor::Dimensions),
    #[error("expected {expected} components per element, found {found:?}")]
    Dimensions {
        expected: usize,
        found: gltf::accessor::Dimensions,
    },
    #[error("missing buffer data")]
    MissingBuffer,
    #[error("buffer view overflows")]
    ViewOverflows,
    #[error("buffer view {view} runs past its buffer")]
    ViewPastBuffer { view: usize },
    #[error(
        "accessor {accessor} has {count} elements, more than the limit of {MAX_ACCESSOR_ELEMENTS}"
    )]
    TooManyElements { accessor: usize, count: usize },
    #[error("not enough memory for {count} accessor elements")]
    OutOfMemory { count: usize },
    #[error("sparse index {index} is past the accessor's {count} elements")]
    SparseIndex { index: usize, count: usize },
    #[error("accessor range overflows")]
    RangeOverflows,
    /// `elements` of the accessor end at byte `needs` of a view of `bytes`.
    #[error("{elements} elements need {needs} bytes, the buffer view has {bytes}")]
    PastView {
        elements: usize,
        needs: usize,
        bytes: usize,
    },
}

/// Read an accessor's components as f64, `count × dims` values, applying
/// sparse substitution and integer normalization. Every range is checked.
fn read_accessor(
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
    dims: usize,
) -> Result<Vec<f64>, AccessorError> {
    use gltf::accessor::{DataType, Dimensions};

    let multiplicity = match accessor.dimensions() {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        other => return Err(AccessorError::Type(other)),
    };
    if multiplicity != dims {
        return Err(AccessorError::Dimensions {
            expected: dims,
            found: accessor.dimensions(),
        });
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
    let view_bytes = |view: &gltf::buffer::View| -> Result<&[u8], AccessorError> {
        let data = buffers
            .get(view.buffer().index())
            .ok_or(AccessorError::MissingBuffer)?;
        let end = view
            .offset()
            .checked_add(view.length())
            .ok_or(AccessorError::ViewOverflows)?;
        data.get(view.offset()..end)
            .ok_or(AccessorError::ViewPastBuffer { view: view.index() })
    };
    // Budget first: an accessor without a buffer view (zeros, perhaps with
    // sparse values) has a count that no bytes in the file back.
    if count > MAX_ACCESSOR_ELEMENTS {
        return Err(AccessorError::TooManyElements {
            accessor: accessor.index(),
            count,
        });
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
        .map_err(|_| AccessorError::OutOfMemory { count })?;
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
                return Err(AccessorError::SparseIndex { index: i, count });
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
) -> Result<Vec<&[u8]>, AccessorError> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let end = (n - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(offset))
        .and_then(|s| s.checked_add(size))
        .ok_or(AccessorError::RangeOverflows)?;
    if end > bytes.len() {
        return Err(AccessorError::PastView {
            elements: n,
            needs: end,
            bytes: bytes.len(),
        });
    }
    Ok((0..n)
        .map(|i| &bytes[offset + i * stride..offset + i * stride + size])
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accessor_ranges_are_typed_errors_with_their_counts() {
        let bytes = [0u8; 10];
        let err = strided(&bytes, 0, 4, 3, 4).unwrap_err();
        assert_eq!(
            err,
            AccessorError::PastView {
                elements: 3,
                needs: 12,
                bytes: 10
            }
        );
        assert_eq!(
            err.to_string(),
            "3 elements need 12 bytes, the buffer view has 10"
        );
        assert_eq!(
            strided(&bytes, usize::MAX, 1, 2, 1).unwrap_err(),
            AccessorError::RangeOverflows
        );
        assert_eq!(strided(&bytes, 2, 4, 2, 4).unwrap().len(), 2);
        assert!(strided(&bytes, 99, 4, 0, 4).unwrap().is_empty());
    }
}
