//! The attribute side of the loaders in [`super::io`]: texture coordinates,
//! vertex colours and glTF materials, read per format (see
//! [`super::attributes`] for what is kept). Kept apart from the geometry
//! readers so each format's reader only calls in here.

use super::attributes::{
    sniff_mime_type, Attributes, Colors, Component, FaceGroup, Image, ImageSource, Materials,
    TexCoords,
};

// ---------------------------------------------------------------- OBJ

/// `vt` statements, the `vt` of each face corner, and `v x y z r g b` colours.
#[derive(Default)]
pub(super) struct ObjAttributes {
    vt: Vec<[f64; 2]>,
    /// Per triangle corner, the 0-based `vt` index (`u32::MAX`: none), and
    /// the 1-based index as written with its line, for errors at the end.
    corners: Vec<[u32; 3]>,
    /// The current polygon's corners.
    polygon: Vec<(u32, i64)>,
    any_corner: bool,
    colors: Vec<[f32; 4]>,
    /// Vertices without a colour (`v x y z` in a file that colours others).
    uncoloured: usize,
    /// First `vt` reference past the list: (line, index as written).
    bad: Option<(usize, i64)>,
}

impl ObjAttributes {
    /// The tokens after a `v`'s `x y z`: three more numbers are a colour
    /// (one more is the homogeneous `w`, ignored).
    pub(super) fn vertex<'a>(&mut self, rest: impl Iterator<Item = &'a str>) {
        let extra: Vec<f64> = rest.map_while(|t| t.parse::<f64>().ok()).collect();
        if extra.len() >= 3 {
            // Pad earlier uncoloured vertices only once colours start.
            self.colors
                .push([extra[0] as f32, extra[1] as f32, extra[2] as f32, 1.0]);
        } else {
            self.colors.push([1.0; 4]);
            self.uncoloured += 1;
        }
    }

    /// A `vt u [v [w]]` statement.
    pub(super) fn texcoord<'a>(
        &mut self,
        mut tokens: impl Iterator<Item = &'a str>,
    ) -> Result<(), String> {
        let mut uv = [0.0f64; 2];
        for (k, c) in uv.iter_mut().enumerate() {
            match tokens.next() {
                Some(t) => {
                    *c = t.parse().map_err(|_| {
                        format!("`{}` is not a number", crate::util::text::excerpt(t, 24))
                    })?
                }
                None if k == 1 => {} // `vt u`: v defaults to 0
                None => return Err("texture coordinate without a value".into()),
            }
        }
        self.vt.push(uv);
        Ok(())
    }

    /// One corner token `v/vt/vn` of a face, after its vertex was read:
    /// remembers its `vt` (relative indices resolved against the `vt` so far).
    pub(super) fn corner(&mut self, token: &str, line: usize) -> Result<(), String> {
        let vt = token.split('/').nth(1).unwrap_or("");
        if vt.is_empty() {
            self.polygon.push((u32::MAX, 0));
            return Ok(());
        }
        let index: i64 = vt.parse().map_err(|_| {
            format!(
                "`{}` has a bad texture coordinate reference",
                crate::util::text::excerpt(token, 24)
            )
        })?;
        let defined = self.vt.len() as i64;
        let resolved = match index {
            i if i > 0 => i - 1,
            i if i < 0 && -i <= defined => defined + i,
            _ => {
                return Err(format!(
                    "`{token}`: texture coordinate {index} does not exist ({defined} defined before it)"
                ))
            }
        };
        if resolved >= u32::MAX as i64 {
            return Err(format!(
                "`{}`: texture coordinate index too large",
                crate::util::text::excerpt(token, 24)
            ));
        }
        if self.bad.is_none() && resolved >= defined {
            // Forward references are checked at the end.
            self.bad = Some((line, index));
        }
        self.any_corner = true;
        self.polygon.push((resolved as u32, index));
        Ok(())
    }

    /// The face is complete: fan-triangulate its corners as the vertices are.
    pub(super) fn end_face(&mut self) {
        let p = std::mem::take(&mut self.polygon);
        for i in 1..p.len().saturating_sub(1) {
            self.corners.push([p[0].0, p[i].0, p[i + 1].0]);
        }
    }

    /// The attributes, once the file is read; an error names a `vt`
    /// reference past the end of the list (line, index as written).
    pub(super) fn finish(mut self, notes: &mut Vec<String>) -> Result<Attributes, (usize, i64)> {
        if let Some((line, index)) = self.bad {
            if self
                .corners
                .iter()
                .flatten()
                .any(|&c| c != u32::MAX && c as usize >= self.vt.len())
            {
                return Err((line, index));
            }
        }
        let mut a = Attributes::default();
        if self.any_corner {
            a.texcoords.push(TexCoords {
                values: std::mem::take(&mut self.vt),
                corners: Some(self.corners),
                component: Component::F32,
            });
        }
        let n = self.colors.len();
        if self.uncoloured < n {
            if self.uncoloured > 0 {
                notes.push(format!(
                    "{} of {n} vertices have no colour (`v x y z r g b`): they get white",
                    self.uncoloured
                ));
            }
            a.colors = Some(Colors {
                values: self.colors,
                alpha: false,
                component: Component::F32,
            });
        }
        Ok(a)
    }
}

// ---------------------------------------------------------------- PLY

/// Which PLY vertex properties carry texture coordinates and colours.
pub(super) struct PlyLayout {
    uv: Option<[String; 2]>,
    color: Option<(Component, bool)>,
}

/// Texture coordinate property pairs PLY writers use, in order of preference.
const PLY_UV: [[&str; 2]; 3] = [["u", "v"], ["s", "t"], ["texture_u", "texture_v"]];

impl PlyLayout {
    /// From the vertex element's scalar properties (name → is an integer
    /// type of `bytes` bytes, or a float type when `bytes` is 0).
    pub(super) fn new(scalar: &dyn Fn(&str) -> Option<usize>) -> PlyLayout {
        let uv = PLY_UV
            .iter()
            .find(|[a, b]| scalar(a).is_some() && scalar(b).is_some())
            .map(|[a, b]| [a.to_string(), b.to_string()]);
        let color = match (scalar("red"), scalar("green"), scalar("blue")) {
            (Some(r), Some(_), Some(_)) => Some((
                match r {
                    0 => Component::F32,
                    2 => Component::U16,
                    _ => Component::U8, // bytes, and 0..255 in wider integers
                },
                scalar("alpha").is_some(),
            )),
            _ => None,
        };
        PlyLayout { uv, color }
    }

    /// The slot of a vertex property in a record's extra values (u, v, r, g, b, a), if it is one.
    pub(super) fn slot(name: &str) -> Option<usize> {
        match name {
            "u" | "s" | "texture_u" => Some(0),
            "v" | "t" | "texture_v" => Some(1),
            "red" => Some(2),
            "green" => Some(3),
            "blue" => Some(4),
            "alpha" => Some(5),
            _ => None,
        }
    }

    /// The attributes of the vertices' extra values, `#V`.
    pub(super) fn attributes(&self, extra: &[[f64; 6]]) -> Attributes {
        let mut a = Attributes::default();
        if self.uv.is_some() {
            a.texcoords.push(TexCoords {
                values: extra.iter().map(|e| [e[0], e[1]]).collect(),
                corners: None,
                component: Component::F32,
            });
        }
        if let Some((component, alpha)) = self.color {
            let scale = match component {
                Component::F32 => 1.0,
                Component::U8 => 255.0,
                Component::U16 => 65535.0,
            };
            a.colors = Some(Colors {
                values: extra
                    .iter()
                    .map(|e| {
                        let c = |x: f64| (x / scale) as f32;
                        [c(e[2]), c(e[3]), c(e[4]), if alpha { c(e[5]) } else { 1.0 }]
                    })
                    .collect(),
                alpha,
                component,
            });
        }
        a
    }
}

// ---------------------------------------------------------------- glTF

/// Per-vertex attributes of the concatenated glTF primitives, gathered as
/// the primitives are read.
#[derive(Default)]
pub(super) struct GltfAttributes {
    /// Texture coordinate sets, `#V` so far each (zeros where a primitive has none).
    sets: Vec<(Vec<[f64; 2]>, Option<Component>)>,
    colors: Option<(Vec<[f32; 4]>, bool, Option<Component>)>,
    vertices: usize,
    groups: Vec<FaceGroup>,
    any_material: bool,
}

/// Decodes an accessor as f64, `count × dims` values, range-checked.
pub(super) type AccessorReader<'r> =
    dyn Fn(&gltf::Accessor, usize) -> Result<Vec<f64>, super::io::gltf::AccessorError> + 'r;

/// The component type of an accessor, for writing it back the same way.
fn component_of(accessor: &gltf::Accessor) -> Component {
    use gltf::accessor::DataType;
    match (accessor.data_type(), accessor.normalized()) {
        (DataType::U8, true) => Component::U8,
        (DataType::U16, true) => Component::U16,
        _ => Component::F32,
    }
}

/// The component two primitives agree on (F32 when they differ).
fn merge_component(a: Option<Component>, b: Component) -> Option<Component> {
    match a {
        None => Some(b),
        Some(x) if x == b => Some(x),
        Some(_) => Some(Component::F32),
    }
}

impl GltfAttributes {
    /// One primitive's attributes: `count` vertices appended after the
    /// earlier primitives' (0 when it shares an earlier primitive's
    /// vertices), `faces` triangles starting at face `first_face`.
    /// `read(accessor, dims)` decodes an accessor as f64 (range-checked).
    pub(super) fn primitive(
        &mut self,
        primitive: &gltf::Primitive,
        count: usize,
        first_face: usize,
        faces: usize,
        read: &AccessorReader,
    ) -> Result<(), String> {
        let mut n = 0;
        while let Some(acc) = primitive
            .get(&gltf::Semantic::TexCoords(n))
            .filter(|_| count > 0)
        {
            let values = read(&acc, 2).map_err(|e| format!("TEXCOORD_{n}: {e}"))?;
            if values.len() != 2 * count {
                return Err(format!(
                    "TEXCOORD_{n} has {} elements, POSITION {count}",
                    values.len() / 2
                ));
            }
            if self.sets.len() <= n as usize {
                self.sets.push((vec![[0.0; 2]; self.vertices], None));
            }
            let set = &mut self.sets[n as usize];
            set.1 = merge_component(set.1, component_of(&acc));
            set.0.extend(values.chunks_exact(2).map(|c| [c[0], c[1]]));
            n += 1;
        }
        if let Some(acc) = primitive
            .get(&gltf::Semantic::Colors(0))
            .filter(|_| count > 0)
        {
            let dims = match acc.dimensions() {
                gltf::accessor::Dimensions::Vec4 => 4,
                _ => 3,
            };
            let values = read(&acc, dims).map_err(|e| format!("COLOR_0: {e}"))?;
            if values.len() != dims * count {
                return Err(format!(
                    "COLOR_0 has {} elements, POSITION {count}",
                    values.len() / dims
                ));
            }
            let c = self
                .colors
                .get_or_insert_with(|| (vec![[1.0; 4]; self.vertices], false, None));
            c.1 |= dims == 4;
            c.2 = merge_component(c.2, component_of(&acc));
            c.0.extend(values.chunks_exact(dims).map(|v| {
                let a = if dims == 4 { v[3] as f32 } else { 1.0 };
                [v[0] as f32, v[1] as f32, v[2] as f32, a]
            }));
        }
        self.vertices += count;
        for set in &mut self.sets {
            set.0.resize(self.vertices, [0.0; 2]);
        }
        if let Some(c) = &mut self.colors {
            c.0.resize(self.vertices, [1.0; 4]);
        }
        let material = primitive.material().index().map(|m| m as u32);
        self.any_material |= material.is_some();
        match self.groups.last_mut() {
            Some(g) if g.material == material && g.start + g.count == first_face => {
                g.count += faces
            }
            _ => self.groups.push(FaceGroup {
                start: first_face,
                count: faces,
                material,
            }),
        }
        Ok(())
    }

    /// The attributes, with `materials` when the file has any.
    pub(super) fn finish(self, materials: Option<Materials>) -> Attributes {
        let has_materials = materials.as_ref().is_some_and(|m| !m.materials.is_empty());
        Attributes {
            texcoords: self
                .sets
                .into_iter()
                .map(|(values, component)| TexCoords {
                    values,
                    corners: None,
                    component: component.unwrap_or_default(),
                })
                .collect(),
            colors: self.colors.map(|(values, alpha, component)| Colors {
                values,
                alpha,
                component: component.unwrap_or_default(),
            }),
            face_groups: if has_materials && self.any_material {
                self.groups.into_iter().filter(|g| g.count > 0).collect()
            } else {
                Vec::new()
            },
            materials: materials.filter(|_| has_materials),
        }
    }
}

/// Extension names used anywhere inside `value` (keys of `extensions` objects).
fn extensions_in(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                if k == "extensions" {
                    if let Some(ext) = v.as_object() {
                        for name in ext.keys() {
                            if !out.contains(name) {
                                out.push(name.clone());
                            }
                        }
                    }
                }
                extensions_in(v, out);
            }
        }
        serde_json::Value::Array(items) => {
            for v in items {
                extensions_in(v, out);
            }
        }
        _ => {}
    }
}

/// Extension names used by `materials` (their materials, textures, samplers, images).
pub fn material_extensions(m: &Materials) -> Vec<String> {
    let mut out = Vec::new();
    for v in m.materials.iter().chain(&m.textures).chain(&m.samplers) {
        extensions_in(v, &mut out);
    }
    for img in &m.images {
        extensions_in(&serde_json::Value::Object(img.json.clone()), &mut out);
    }
    out
}

/// The materials, textures, samplers and images of a glTF document's raw
/// JSON. `view_bytes(k)` gives buffer view `k`'s bytes; `read_uri(uri)`
/// the bytes of a `data:` URI or of a file relative to the input (the
/// loader's one URI resolver, shared with buffers).
pub(super) fn gltf_materials(
    json: &serde_json::Value,
    view_bytes: &dyn Fn(usize) -> Result<Vec<u8>, String>,
    read_uri: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<Option<Materials>, String> {
    let array = |key: &str| -> Vec<serde_json::Value> {
        json.get(key)
            .and_then(|v| v.as_array())
            .cloned()
            .unwrap_or_default()
    };
    let materials = array("materials");
    if materials.is_empty() {
        return Ok(None);
    }
    let mut images = Vec::new();
    for (i, raw) in array("images").into_iter().enumerate() {
        let mut obj = match raw {
            serde_json::Value::Object(o) => o,
            _ => return Err(format!("image {i} is not an object")),
        };
        let mut mime_type = obj
            .remove("mimeType")
            .and_then(|m| m.as_str().map(str::to_owned));
        let view = obj.remove("bufferView");
        let uri = obj.remove("uri");
        let (bytes, source) = match (view, uri) {
            (Some(v), _) => {
                let k = v
                    .as_u64()
                    .ok_or_else(|| format!("image {i}: bufferView is not an index"))?;
                (
                    view_bytes(k as usize).map_err(|e| format!("image {i}: {e}"))?,
                    ImageSource::Embedded,
                )
            }
            (None, Some(serde_json::Value::String(uri))) => {
                let bytes = read_uri(&uri).map_err(|e| format!("image {i}: {e}"))?;
                if let Some(rest) = uri.strip_prefix("data:") {
                    if mime_type.is_none() {
                        mime_type = rest
                            .split([';', ','])
                            .next()
                            .filter(|m| m.starts_with("image/"))
                            .map(str::to_owned);
                    }
                    (bytes, ImageSource::Embedded)
                } else {
                    (bytes, ImageSource::External { uri })
                }
            }
            _ => return Err(format!("image {i} has neither a uri nor a bufferView")),
        };
        if mime_type.is_none() {
            mime_type = sniff_mime_type(&bytes).map(str::to_owned);
        }
        images.push(Image {
            bytes,
            mime_type,
            source,
            json: obj,
        });
    }
    let mut m = Materials {
        materials,
        textures: array("textures"),
        samplers: array("samplers"),
        images,
        extensions_required: Vec::new(),
    };
    let used = material_extensions(&m);
    m.extensions_required = array("extensionsRequired")
        .into_iter()
        .filter_map(|v| v.as_str().map(str::to_owned))
        .filter(|e| used.contains(e))
        .collect();
    Ok(Some(m))
}
