//! What a mesh file carries besides positions and faces, passed through to
//! the outputs: texture coordinates, vertex colours, and glTF materials
//! with their textures, samplers and images.
//!
//! [`Attributes`] is plain data in the input's vertex and face order, read
//! by the loaders in [`super::io`] (glTF `TEXCOORD_n`, `COLOR_0` and
//! materials; OBJ `vt` and `v x y z r g b`; PLY `u v` / `s t` /
//! `texture_u texture_v` and `red green blue [alpha]`) and written by
//! `output::write_surface` and the glTF writers in `output::gltf`
//! (the output layer, above this one). Nothing here depends on positions, so a
//! deformation leaves it untouched; normals and tangents are not kept (they
//! change with the shape: outputs recompute normals, viewers tangents).
//!
//! Texture coordinates are either per vertex (glTF, PLY) or per face corner
//! (OBJ, whose `vt` indices need not follow the `v` indices). Per-corner
//! coordinates keep the file's `vt` list and each corner's index into it.

use std::borrow::Cow;

/// How a glTF accessor stores an attribute's components (kept so that a
/// glTF input's texture coordinates are written back byte for byte).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Component {
    /// 32-bit float (OBJ and PLY values are written as this).
    #[default]
    F32,
    /// Unsigned byte, normalized to [0, 1].
    U8,
    /// Unsigned short, normalized to [0, 1].
    U16,
}

/// One set of texture coordinates (glTF `TEXCOORD_n`; OBJ `vt`; PLY `u v`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TexCoords {
    /// The coordinates: one per vertex (`#V`) when `corners` is `None`, else
    /// the file's list (OBJ `vt`, in file order).
    pub values: Vec<[f64; 2]>,
    /// Per face corner, the index into `values`, `#F` (`u32::MAX`: the
    /// corner has none). `None`: `values` is per vertex.
    pub corners: Option<Vec<[u32; 3]>>,
    /// How a glTF input stored them.
    pub component: Component,
}

/// Vertex colours (glTF `COLOR_0`; PLY `red green blue [alpha]`; OBJ `v x y z r g b`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Colors {
    /// Linear RGBA in [0, 1] (alpha 1 when the file has none), `#V`.
    pub values: Vec<[f32; 4]>,
    /// Whether the file had an alpha channel.
    pub alpha: bool,
    /// How the file stored them (PLY `uchar` colours are [`Component::U8`]).
    pub component: Component,
}

/// Where an image of a glTF material came from.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageSource {
    /// Inside the input (a GLB buffer view or a `data:` URI): written into
    /// each output GLB's binary chunk.
    Embedded,
    /// A file beside the input, at this relative URI (as written in the
    /// file). Outputs get a copy of it beside them, named [`Image::file_name`].
    External { uri: String },
}

/// An image of a glTF material: its bytes and how to name them.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// The encoded image (PNG, JPEG, …), as stored.
    pub bytes: Vec<u8>,
    /// Its media type (`image/png`, …), from the file or sniffed from the bytes.
    pub mime_type: Option<String>,
    pub source: ImageSource,
    /// The image's other JSON members (`name`, `extras`, `extensions`), as written.
    pub json: serde_json::Map<String, serde_json::Value>,
}

impl Image {
    /// For an external image, the file name its copy gets beside an output
    /// whose file stem is `stem`: `<stem>_image<index>_<name>`, `<name>` the
    /// last segment of its URI, percent-decoded, with anything but letters,
    /// digits, `.`, `-` and `_` replaced by `_` (so it can name no other
    /// folder). The prefix keeps outputs of different inputs in one folder
    /// from overwriting each other's textures.
    pub fn file_name(&self, stem: &str, index: usize) -> Option<String> {
        let ImageSource::External { uri } = &self.source else {
            return None;
        };
        let last = uri.rsplit(['/', '\\']).next().unwrap_or(uri);
        let decoded = urlencoding::decode(last).map_or(Cow::Borrowed(last), |d| d);
        let clean: String = decoded
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        Some(format!("{stem}_image{index}_{clean}"))
    }
}

/// The materials of a glTF input: `materials`, `textures`, `samplers` and
/// `images` copied as written (their indices into each other unchanged),
/// with the images' bytes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Materials {
    /// The `materials` array, as JSON.
    pub materials: Vec<serde_json::Value>,
    /// The `textures` array, as JSON.
    pub textures: Vec<serde_json::Value>,
    /// The `samplers` array, as JSON.
    pub samplers: Vec<serde_json::Value>,
    /// The images, in the input's order.
    pub images: Vec<Image>,
    /// `extensionsRequired` of the input that these objects use.
    pub extensions_required: Vec<String>,
}

/// A run of consecutive faces with one material (a glTF primitive).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaceGroup {
    /// The first face and the number of faces.
    pub start: usize,
    pub count: usize,
    /// Index into [`Materials::materials`]; `None` is glTF's default material.
    pub material: Option<u32>,
}

/// Everything of a mesh file besides positions and faces that outputs keep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Attributes {
    /// Texture coordinate sets in order (glTF `TEXCOORD_0`, `_1`, …; OBJ and
    /// PLY have one). Only the first set may be per corner.
    pub texcoords: Vec<TexCoords>,
    pub colors: Option<Colors>,
    /// glTF materials, textures, samplers and images.
    pub materials: Option<Materials>,
    /// The faces of each material, covering every face in order; empty when
    /// the input has no materials.
    pub face_groups: Vec<FaceGroup>,
}

impl Attributes {
    /// Whether there is nothing to pass through.
    pub fn is_empty(&self) -> bool {
        self.texcoords.is_empty() && self.colors.is_none() && self.materials.is_none()
    }

    /// Whether the first texture coordinate set is per face corner (OBJ).
    pub fn per_corner(&self) -> bool {
        self.texcoords.first().is_some_and(|t| t.corners.is_some())
    }

    /// These attributes for a mesh whose vertex `k` copies vertex
    /// `source[k]` of this one and whose faces are this one's, in order (an
    /// unfolded tube: `#V_out` vertices, the slit's duplicates copying the
    /// vertex they come from). Per-vertex values are gathered; per-corner
    /// ones and face groups stay as they are.
    ///
    /// # Panics
    /// If `source` names a vertex outside the per-vertex arrays (a caller bug).
    #[track_caller]
    pub fn gathered(&self, source: &[u32]) -> Attributes {
        let gather = |v: &[[f64; 2]]| source.iter().map(|&s| v[s as usize]).collect();
        Attributes {
            texcoords: self
                .texcoords
                .iter()
                .map(|t| match &t.corners {
                    Some(_) => t.clone(),
                    None => TexCoords {
                        values: gather(&t.values),
                        corners: None,
                        component: t.component,
                    },
                })
                .collect(),
            colors: self.colors.as_ref().map(|c| Colors {
                values: source.iter().map(|&s| c.values[s as usize]).collect(),
                alpha: c.alpha,
                component: c.component,
            }),
            materials: self.materials.clone(),
            face_groups: self.face_groups.clone(),
        }
    }

    /// Check the shapes against a mesh of `vertices` and `faces`: per-vertex
    /// arrays have `vertices` entries, per-corner indices `faces` entries
    /// within the list, face groups cover the faces in order and name
    /// existing materials. For callers that build attributes by hand.
    ///
    /// # Errors
    /// A message saying what does not fit.
    pub fn check(&self, vertices: usize, faces: usize) -> Result<(), String> {
        for (n, t) in self.texcoords.iter().enumerate() {
            match &t.corners {
                None if t.values.len() != vertices => {
                    return Err(format!(
                        "texture coordinate set {n} has {} values for {vertices} vertices",
                        t.values.len()
                    ))
                }
                Some(_) if n > 0 => {
                    return Err(format!(
                        "texture coordinate set {n} is per corner; only the first may be"
                    ))
                }
                Some(c) if c.len() != faces => {
                    return Err(format!(
                        "texture coordinate set {n} has corners for {} faces, the mesh has {faces}",
                        c.len()
                    ))
                }
                Some(c) => {
                    if let Some(bad) = c
                        .iter()
                        .flatten()
                        .find(|&&i| i != u32::MAX && i as usize >= t.values.len())
                    {
                        return Err(format!(
                            "a corner refers to texture coordinate {bad} of {}",
                            t.values.len()
                        ));
                    }
                }
                None => {}
            }
        }
        if let Some(c) = &self.colors {
            if c.values.len() != vertices {
                return Err(format!(
                    "{} vertex colours for {vertices} vertices",
                    c.values.len()
                ));
            }
        }
        if !self.face_groups.is_empty() {
            let mut next = 0;
            let count = self.materials.as_ref().map_or(0, |m| m.materials.len());
            for g in &self.face_groups {
                if g.start != next {
                    return Err(format!("face group at face {} leaves a gap", g.start));
                }
                if g.material.is_some_and(|m| m as usize >= count) {
                    return Err(format!(
                        "face group at face {} names material {:?} of {count}",
                        g.start, g.material
                    ));
                }
                next += g.count;
            }
            if next != faces {
                return Err(format!(
                    "face groups cover {next} faces, the mesh has {faces}"
                ));
            }
        }
        Ok(())
    }
}

/// The media type of encoded image bytes, from their signature (PNG, JPEG,
/// WebP, KTX2), or `None`.
pub fn sniff_mime_type(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else if bytes.starts_with(b"\xabKTX 20\xbb\r\n\x1a\n") {
        Some("image/ktx2")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn external_image_names_cannot_leave_the_folder() {
        let img = |uri: &str| Image {
            bytes: Vec::new(),
            mime_type: None,
            source: ImageSource::External { uri: uri.into() },
            json: Default::default(),
        };
        assert_eq!(
            img("textures/skin%20a.png").file_name("out", 0).unwrap(),
            "out_image0_skin_a.png"
        );
        assert_eq!(
            img("../../etc/passwd").file_name("o", 3).unwrap(),
            "o_image3_passwd"
        );
        assert_eq!(img("..").file_name("o", 1).unwrap(), "o_image1_..");
        assert_eq!(
            img("a\\b\\c.jpg").file_name("o", 2).unwrap(),
            "o_image2_c.jpg"
        );
    }

    #[test]
    fn gathered_copies_per_vertex_values_of_the_source() {
        let a = Attributes {
            texcoords: vec![TexCoords {
                values: vec![[0.0, 0.0], [1.0, 0.5]],
                corners: None,
                component: Component::F32,
            }],
            colors: Some(Colors {
                values: vec![[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]],
                alpha: false,
                component: Component::U8,
            }),
            ..Default::default()
        };
        let g = a.gathered(&[0, 1, 1]);
        assert_eq!(
            g.texcoords[0].values,
            vec![[0.0, 0.0], [1.0, 0.5], [1.0, 0.5]]
        );
        assert_eq!(g.colors.unwrap().values[2], [0.0, 1.0, 0.0, 1.0]);
        assert!(a.check(2, 0).is_ok());
        assert!(a.check(3, 0).unwrap_err().contains("3 vertices"));
    }
}
