//! OFF bytes (also `COFF`, `NOFF`, `CNOFF`; `#` comments) → [`Raw`]:
//! the header counts checked against the lines present, polygons
//! fan-triangulated, extra per-vertex and per-face values ignored.

use super::{checked_index, parse_f64, Ctx, Raw};
use crate::limits::MAX_TRIANGLES;
use crate::mesh::MeshError;
use crate::util::text::excerpt;
use nalgebra::Point3;

pub(super) fn read_off(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    let text = String::from_utf8_lossy(bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes));
    // Content lines with their numbers, comments and blank lines dropped.
    let mut lines = text.lines().enumerate().filter_map(|(i, l)| {
        let content = match l.find('#') {
            Some(k) => &l[..k],
            None => l,
        };
        let content = content.trim();
        (!content.is_empty()).then_some((i + 1, content))
    });

    let (header_line, header) = lines
        .next()
        .ok_or_else(|| ctx.parse("empty file, expected an `OFF` header"))?;
    let mut header_tokens = header.split_ascii_whitespace();
    let magic = header_tokens.next().unwrap_or("");
    if !matches!(
        magic,
        "OFF" | "COFF" | "NOFF" | "CNOFF" | "STOFF" | "STCOFF" | "STNOFF"
    ) {
        return Err(ctx.at_line(
            header_line,
            format!("expected an `OFF` header, found `{}`", excerpt(magic, 24)),
        ));
    }
    let rest: Vec<&str> = header_tokens.collect();
    if rest.first() == Some(&"BINARY") {
        return Err(ctx.at_line(header_line, "binary OFF is not supported"));
    }
    // The counts may follow the keyword on the same line.
    let (counts_line, counts): (usize, Vec<&str>) = if rest.is_empty() {
        let (l, c) = lines
            .next()
            .ok_or_else(|| ctx.parse("the file ends before the vertex and face counts"))?;
        (l, c.split_ascii_whitespace().collect())
    } else {
        (header_line, rest)
    };
    let count = |k: usize, what: &str| -> Result<usize, MeshError> {
        let token = counts
            .get(k)
            .ok_or_else(|| ctx.at_line(counts_line, format!("missing the {what} count")))?;
        token
            .parse::<usize>()
            .ok()
            .filter(|&c| c <= u32::MAX as usize)
            .ok_or_else(|| {
                ctx.at_line(
                    counts_line,
                    format!("bad {what} count `{}`", excerpt(token, 24)),
                )
            })
    };
    let nv = count(0, "vertex")?;
    let nf = count(1, "face")?;
    // Each vertex line holds at least `0 0 0\n`, each face line `3 0 0 0\n`.
    let present = bytes.len() as u64;
    if nv as u64 * 6 + nf as u64 * 8 > present {
        return Err(ctx.at_line(
            counts_line,
            format!(
                "the header promises {nv} vertices and {nf} faces, which need at least {} \
                 bytes, but the file has {present}",
                nv as u64 * 6 + nf as u64 * 8
            ),
        ));
    }
    ctx.check_size(nv as u64, nf as u64)?;

    let mut raw = Raw::default();
    raw.positions.reserve(nv);
    let mut last_line = counts_line;
    for v in 0..nv {
        let (line_no, line) = lines.next().ok_or_else(|| {
            ctx.parse(format!(
                "the header (line {counts_line}) promises {nv} vertices and {nf} faces, but \
                 the file ends after {v} vertices (line {last_line})"
            ))
        })?;
        last_line = line_no;
        let mut xyz = [0.0f64; 3];
        let mut tokens = line.split_ascii_whitespace();
        for (k, c) in xyz.iter_mut().enumerate() {
            let token = tokens.next().ok_or_else(|| {
                ctx.at_line(
                    line_no,
                    format!("vertex {v} has {k} coordinates, expected 3"),
                )
            })?;
            *c = parse_f64(token).ok_or_else(|| {
                ctx.at_line(line_no, format!("`{}` is not a number", excerpt(token, 24)))
            })?;
        }
        raw.positions.push(Point3::from(xyz));
    }
    let mut polygon: Vec<u32> = Vec::new();
    for f in 0..nf {
        let (line_no, line) = lines.next().ok_or_else(|| {
            ctx.parse(format!(
                "the header (line {counts_line}) promises {nv} vertices and {nf} faces, but \
                 the file ends after {f} faces (line {last_line})"
            ))
        })?;
        last_line = line_no;
        let mut tokens = line.split_ascii_whitespace();
        let first = tokens.next().unwrap_or("");
        let k: usize = first.parse().map_err(|_| {
            ctx.at_line(
                line_no,
                format!("face {f}: `{}` is not a vertex count", excerpt(first, 24)),
            )
        })?;
        if k < 3 {
            return Err(ctx.at_line(
                line_no,
                format!("face {f} has {k} vertices, at least 3 needed"),
            ));
        }
        if raw.triangles.len() + k - 2 > MAX_TRIANGLES {
            ctx.check_size(nv as u64, (raw.triangles.len() + k - 2) as u64)?;
        }
        polygon.clear();
        for j in 0..k {
            let token = tokens.next().ok_or_else(|| {
                ctx.at_line(
                    line_no,
                    format!("face {f} announces {k} vertices but lists {j}"),
                )
            })?;
            let index: i64 = token.parse().map_err(|_| {
                ctx.at_line(
                    line_no,
                    format!("face {f}: `{}` is not a vertex index", excerpt(token, 24)),
                )
            })?;
            polygon.push(checked_index(ctx, f, index, nv)?);
        }
        raw.push_polygon(&polygon);
    }
    Ok(raw)
}
