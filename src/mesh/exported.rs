//! Procedural tubes as exporters write them, for tests and examples: a
//! [`sweep_tube`](super::procedural::sweep_tube) mesh split the way glTF
//! exporters split a UV-mapped tube — one seam line along the tube (the
//! wall's u = 0 and u = 1 columns are separate vertices), and each cap an
//! island of its own — with texture coordinates, vertex colours and a
//! textured material whose PNG is embedded.

use super::attributes::{
    Attributes, Colors, Component, FaceGroup, Image, ImageSource, Materials, TexCoords,
};
use super::procedural::ProceduralTube;
use super::TriMesh;
use std::f64::consts::TAU;

/// A split tube and how its vertices relate to the unsplit one.
#[derive(Clone, Debug)]
pub struct ExportedTube {
    /// The split mesh: wall vertices ring by ring (`around + 1` per ring, the
    /// last of each ring a copy of its first), then each cap's rim copies and
    /// centre. Faces: the unsplit tube's, in its order.
    pub mesh: TriMesh,
    /// `TEXCOORD_0` (wall: u around, v along; caps: a disc in the texture's
    /// corner), `COLOR_0` (u8, a gradient along the tube) and one textured
    /// material with an embedded 64 × 64 checker PNG.
    pub attributes: Attributes,
    /// For each split vertex, the vertex of the unsplit tube it copies.
    pub original_of: Vec<u32>,
}

/// Split `tube` (built by `sweep_tube`, `rings × around` wall vertices then
/// two cap centres when capped) as a glTF exporter would.
///
/// # Panics
/// If `tube` is not laid out as `sweep_tube` makes it (a caller bug).
#[track_caller]
pub fn exported_tube(tube: &ProceduralTube) -> ExportedTube {
    let around = tube.around;
    let wall = tube.axis.len() * around;
    let n = tube.mesh.positions.len();
    assert!(
        n == wall || n == wall + 2,
        "not a sweep_tube mesh: {n} vertices for {} rings of {around}",
        tube.axis.len()
    );
    let capped = n == wall + 2;
    let rings = tube.axis.len();
    let mut original_of: Vec<u32> = Vec::new();
    let mut uv: Vec<[f64; 2]> = Vec::new();
    for k in 0..rings {
        for j in 0..=around {
            original_of.push((k * around + j % around) as u32);
            uv.push([
                j as f64 / around as f64,
                0.25 + 0.75 * k as f64 / (rings - 1) as f64,
            ]);
        }
    }
    let wall_index = |k: usize, j: usize| (k * (around + 1) + j) as u32;
    // Each wall face (k, j) of the unsplit tube: corners at angle j and j + 1.
    let mut triangles = Vec::with_capacity(tube.mesh.triangles.len());
    for k in 0..rings - 1 {
        for j in 0..around {
            triangles.push([wall_index(k, j), wall_index(k, j + 1), wall_index(k + 1, j)]);
            triangles.push([
                wall_index(k + 1, j),
                wall_index(k, j + 1),
                wall_index(k + 1, j + 1),
            ]);
        }
    }
    if capped {
        // The caps: rim copies and a centre per cap, in the unsplit order of
        // their faces (start and end fans interleaved).
        let mut rim = [Vec::new(), Vec::new()];
        let mut centre = [0u32; 2];
        for (c, k) in [(0usize, 0usize), (1, rings - 1)] {
            let offset = if c == 0 { 0.125 } else { 0.375 };
            for j in 0..around {
                let a = TAU * j as f64 / around as f64;
                rim[c].push(original_of.len() as u32);
                original_of.push((k * around + j) as u32);
                uv.push([offset + 0.1 * a.cos(), 0.125 + 0.1 * a.sin()]);
            }
            centre[c] = original_of.len() as u32;
            original_of.push((wall + c) as u32);
            uv.push([offset, 0.125]);
        }
        for j in 0..around {
            let (a, b) = (j, (j + 1) % around);
            triangles.push([centre[0], rim[0][b], rim[0][a]]);
            triangles.push([centre[1], rim[1][a], rim[1][b]]);
        }
    }
    let positions = original_of
        .iter()
        .map(|&o| tube.mesh.positions[o as usize])
        .collect();
    let colors = (0..original_of.len())
        .map(|i| {
            let t = uv[i][1] as f32;
            // Exactly representable as u8.
            [
                (t * 255.0).round() / 255.0,
                128.0 / 255.0,
                ((1.0 - t) * 255.0).round() / 255.0,
                1.0,
            ]
        })
        .collect();
    let faces = triangles.len();
    ExportedTube {
        mesh: TriMesh::from_valid(positions, triangles),
        attributes: Attributes {
            texcoords: vec![TexCoords {
                values: uv,
                corners: None,
                component: Component::F32,
            }],
            colors: Some(Colors {
                values: colors,
                alpha: false,
                component: Component::U8,
            }),
            materials: Some(checker_material()),
            face_groups: vec![FaceGroup {
                start: 0,
                count: faces,
                material: Some(0),
            }],
        },
        original_of,
    }
}

/// One material textured with an embedded 64 × 64 checker PNG.
pub fn checker_material() -> Materials {
    let img = image::RgbaImage::from_fn(64, 64, |x, y| {
        if (x / 8 + y / 8) % 2 == 0 {
            image::Rgba([230, 180, 60, 255])
        } else {
            image::Rgba([40, 90, 50, 255])
        }
    });
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("encoding a PNG in memory cannot fail");
    Materials {
        materials: vec![serde_json::json!({
            "name": "skin",
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": 0 },
                "metallicFactor": 0.0,
                "roughnessFactor": 0.7
            }
        })],
        textures: vec![serde_json::json!({ "sampler": 0, "source": 0 })],
        samplers: vec![serde_json::json!({
            "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497
        })],
        images: vec![Image {
            bytes: png,
            mime_type: Some("image/png".into()),
            source: ImageSource::Embedded,
            json: serde_json::Map::from_iter([("name".to_string(), serde_json::json!("checker"))]),
        }],
        extensions_required: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;
    use crate::mesh::weld::Weld;

    #[test]
    fn splits_at_one_seam_and_two_cap_islands_and_welds_back() {
        let tube = procedural::arc_tube(1.0, 4.0, 1.5, 16, 20, true);
        let e = exported_tube(&tube);
        assert_eq!(e.mesh.positions.len(), 20 * 17 + 2 * 17);
        assert_eq!(e.mesh.triangles.len(), tube.mesh.triangles.len());
        let islands = crate::mesh::topology::connected_components(&e.mesh);
        assert_eq!(islands.count(), 3, "wall and two caps");
        let w = Weld::new(&e.mesh, 0.0);
        assert_eq!(w.mesh.positions.len(), tube.mesh.positions.len());
        assert_eq!(
            crate::mesh::topology::connected_components(&w.mesh).count(),
            1
        );
        assert!(e
            .attributes
            .check(e.mesh.positions.len(), e.mesh.triangles.len())
            .is_ok());
    }
}
