//! PLY bytes (ascii, binary little and big endian) → [`Raw`]: vertex
//! `x y z` of any numeric type, face index lists, texture coordinates and
//! colours through [`PlyLayout`]; every count checked against the bytes
//! present and the limits before it is read.

use super::{checked_index, one_line, Ctx, Raw};
use crate::limits::{MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::io_attributes::PlyLayout;
use crate::mesh::MeshError;
use crate::util::text::excerpt;
use nalgebra::Point3;

/// One PLY element as read by ply-rs-bw: the coordinates of a vertex (and
/// its texture coordinates and colour, see [`PlyLayout::slot`]), or the
/// index list of a face. Other properties are ignored.
#[derive(Default)]
struct PlyRecord {
    xyz: [f64; 3],
    extra: [f64; 6],
    ints: Vec<i32>,
    uints: Vec<u32>,
    other: Vec<i64>,
}

impl PlyRecord {
    fn set_coord(&mut self, name: &str, value: f64) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult;
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return match PlyLayout::slot(name) {
                    Some(k) => {
                        self.extra[k] = value;
                        PropertyAccessResult::Set
                    }
                    None => PropertyAccessResult::Ignored,
                }
            }
        };
        self.xyz[k] = value;
        PropertyAccessResult::Set
    }

    fn is_index_list(name: &str) -> bool {
        name == "vertex_indices" || name == "vertex_index"
    }

    fn set_other(
        &mut self,
        name: &str,
        values: impl Iterator<Item = i64>,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult;
        if Self::is_index_list(name) {
            self.other = values.collect();
            PropertyAccessResult::Set
        } else {
            PropertyAccessResult::Ignored
        }
    }

    fn indices(&self) -> impl Iterator<Item = i64> + '_ {
        self.ints
            .iter()
            .map(|&i| i as i64)
            .chain(self.uints.iter().map(|&i| i as i64))
            .chain(self.other.iter().copied())
    }
}

impl ply_rs_bw::ply::PropertyAccess for PlyRecord {
    fn new() -> Self {
        Self::default()
    }
    fn set_char(&mut self, n: &str, v: i8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_uchar(&mut self, n: &str, v: u8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_short(&mut self, n: &str, v: i16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_ushort(&mut self, n: &str, v: u16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_int(&mut self, n: &str, v: i32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_uint(&mut self, n: &str, v: u32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_float(&mut self, n: &str, v: f32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v as f64)
    }
    fn set_double(&mut self, n: &str, v: f64) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_coord(n, v)
    }
    fn begin_list_int(&mut self, n: &str, _len: usize) -> ply_rs_bw::ply::BeginList<'_, i32> {
        if Self::is_index_list(n) {
            ply_rs_bw::ply::BeginList::Fill(&mut self.ints)
        } else {
            ply_rs_bw::ply::BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, n: &str, _len: usize) -> ply_rs_bw::ply::BeginList<'_, u32> {
        if Self::is_index_list(n) {
            ply_rs_bw::ply::BeginList::Fill(&mut self.uints)
        } else {
            ply_rs_bw::ply::BeginList::UseSetter
        }
    }
    fn set_list_char(&mut self, n: &str, v: Vec<i8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_uchar(&mut self, n: &str, v: Vec<u8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_short(&mut self, n: &str, v: Vec<i16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_ushort(&mut self, n: &str, v: Vec<u16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_int(&mut self, n: &str, v: Vec<i32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
    fn set_list_uint(&mut self, n: &str, v: Vec<u32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_other(n, v.into_iter().map(i64::from))
    }
}

pub(super) fn read_ply(ctx: &Ctx, bytes: &[u8]) -> Result<Raw, MeshError> {
    use ply_rs_bw::parser::{Parser, Reader};
    use ply_rs_bw::ply::{PropertyType, ScalarType};

    if !bytes.starts_with(b"ply") {
        return Err(ctx.parse("not a PLY file (it does not start with `ply`)"));
    }
    let parser = Parser::<PlyRecord>::new();
    let mut reader = Reader::new(std::io::Cursor::new(bytes));
    let ply_error =
        |e: ply_rs_bw::parser::ParseError| ctx.parse(format!("PLY: {}", ply_message(&e)));
    let header = parser.read_header(&mut reader).map_err(ply_error)?;
    check_ply_budget(
        ctx,
        &header,
        bytes.len() as u64 - reader.get_ref().position(),
    )?;

    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| ctx.parse("PLY header declares no `vertex` element"))?;
    for axis in ["x", "y", "z"] {
        match vertex.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => {
                return Err(ctx.parse(format!("PLY vertex property `{axis}` is a list")))
            }
            None => return Err(ctx.parse(format!("PLY vertex element has no `{axis}` property"))),
        }
    }
    let layout = PlyLayout::new(
        &|name| match vertex.properties.get(name).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(t)) => Some(match t {
                ScalarType::Char | ScalarType::UChar => 1,
                ScalarType::Short | ScalarType::UShort => 2,
                ScalarType::Int | ScalarType::UInt => 4,
                ScalarType::Float | ScalarType::Double => 0,
            }),
            _ => None,
        },
    );
    let nv = vertex.count;
    if nv > u32::MAX as usize {
        return Err(ctx.parse(format!(
            "PLY declares {nv} vertices, more than u32 indices hold"
        )));
    }
    let face_list = header.elements.get("face").map(|face| {
        face.properties
            .values()
            .find(|p| PlyRecord::is_index_list(&p.name))
            .map(|p| p.data_type.clone())
    });
    match face_list {
        Some(None) => {
            return Err(
                ctx.parse("PLY face element has no `vertex_indices` (or `vertex_index`) property")
            )
        }
        Some(Some(PropertyType::List(_, ScalarType::Float | ScalarType::Double))) => {
            return Err(ctx.parse("PLY face indices are floating point, expected integers"))
        }
        Some(Some(PropertyType::Scalar(_))) => {
            return Err(ctx.parse("PLY face `vertex_indices` is not a list"))
        }
        _ => {}
    }

    let mut raw = Raw::default();
    let mut polygon: Vec<u32> = Vec::new();
    let mut skipped: Vec<String> = Vec::new();
    for (name, element) in &header.elements {
        let records = parser
            .read_payload_for_element(&mut reader, element, &header)
            .map_err(ply_error)?;
        match name.as_str() {
            "vertex" => {
                raw.positions = records.iter().map(|r| Point3::from(r.xyz)).collect();
                let extra: Vec<[f64; 6]> = records.iter().map(|r| r.extra).collect();
                raw.attributes = layout.attributes(&extra);
            }
            "face" => {
                for (f, r) in records.iter().enumerate() {
                    if raw.triangles.len() + r.indices().count() > MAX_TRIANGLES + 2 {
                        return Err(ctx.over_limit(
                            raw.positions.len() as u64,
                            (raw.triangles.len() + r.indices().count()) as u64 - 2,
                        ));
                    }
                    polygon.clear();
                    for index in r.indices() {
                        polygon.push(checked_index(ctx, f, index, nv)?);
                    }
                    if polygon.len() < 3 {
                        return Err(ctx.parse(format!(
                            "PLY face {f} has {} vertices, at least 3 needed",
                            polygon.len()
                        )));
                    }
                    raw.push_polygon(&polygon);
                }
            }
            other => skipped.push(format!("`{}` ({})", excerpt(other, 24), element.count)),
        }
    }
    if !skipped.is_empty() {
        raw.notes
            .push(format!("ignored PLY elements {}", skipped.join(", ")));
    }
    Ok(raw)
}

/// A ply-rs error as one line, without the copy of the offending line it
/// includes (which could be any bytes of the file).
fn ply_message(e: &ply_rs_bw::parser::ParseError) -> String {
    let text = e.to_string();
    let kept: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("String:"))
        .collect();
    excerpt(&one_line(&kept.join(" ")), 200)
}

/// Check every element count of a PLY header against the bytes after the
/// header (each record needs at least its fixed-size properties and list
/// counts in binary, two characters per property in ascii) and against the
/// mesh limits, before ply-rs allocates a record for each.
fn check_ply_budget(
    ctx: &Ctx,
    header: &ply_rs_bw::ply::Header,
    payload: u64,
) -> Result<(), MeshError> {
    use ply_rs_bw::ply::{Encoding, PropertyType, ScalarType};
    let size = |t: &ScalarType| -> u64 {
        match t {
            ScalarType::Char | ScalarType::UChar => 1,
            ScalarType::Short | ScalarType::UShort => 2,
            ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
            ScalarType::Double => 8,
        }
    };
    let ascii = matches!(header.encoding, Encoding::Ascii);
    let mut needed: u64 = 0;
    for (name, element) in &header.elements {
        let count = element.count as u64;
        let min_record: u64 = if ascii {
            (2 * element.properties.len() as u64).max(1)
        } else {
            element
                .properties
                .values()
                .map(|p| match &p.data_type {
                    PropertyType::Scalar(t) => size(t),
                    PropertyType::List(index, _) => size(index),
                })
                .sum()
        };
        let name = excerpt(name, 24);
        if count > 0 && min_record == 0 {
            return Err(ctx.parse(format!(
                "PLY element `{name}` has no properties but declares {count} records"
            )));
        }
        let limit = if name == "vertex" {
            MAX_VERTICES
        } else {
            MAX_TRIANGLES
        };
        if count > limit as u64 {
            return Err(MeshError::Refused {
                path: ctx.path.to_path_buf(),
                reason: format!(
                    "PLY element `{name}` declares {count} records, more than the limit of \
                     {limit}"
                ),
            });
        }
        needed = needed.saturating_add(count.saturating_mul(min_record));
        if needed > payload {
            return Err(ctx.parse(format!(
                "PLY header declares {count} `{name}` records (at least {min_record} bytes \
                 each), but only {payload} bytes follow the header"
            )));
        }
    }
    Ok(())
}
