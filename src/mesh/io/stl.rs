//! STL bytes (ascii or binary) → [`Raw`]: one vertex per corner in the
//! file, welded exactly in order of first appearance (`welded_from` maps
//! each corner to its vertex).

use super::{one_line, Ctx, Raw};
use crate::limits::MAX_TRIANGLES;
use crate::mesh::{MeshError, TriMesh};
use crate::util::text::excerpt;
use nalgebra::Point3;

pub(super) fn read_stl(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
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
    let weld = crate::mesh::weld::Weld::new(&corners, 0.0);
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
