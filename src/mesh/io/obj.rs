//! OBJ bytes → [`Raw`]: `v` (with optional `r g b`), `vt`, `f` (polygons
//! fan-triangulated, negative indices relative, `a/b/c` forms); other
//! statements ignored. Errors name the line and repeat OBJ's 1-based index.

use super::{parse_f64, Ctx, Raw};
use crate::limits::{MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::io_attributes::ObjAttributes;
use crate::mesh::MeshError;
use crate::util::text::excerpt;
use nalgebra::Point3;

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

pub(super) fn read_obj(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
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
