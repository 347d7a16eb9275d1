//! A built [`Rig`] on disk, so that render-farm shards (and repeated renders)
//! load it instead of building it again (`tubemorph rig SCENE --out FILE`,
//! `tubemorph render SCENE --rig-cache FILE`).
//!
//! The file holds the rig's skeleton, fixed vertices with their sweep
//! parameters, rigid groups and every region's assembled bending-energy
//! system (`Q_UU`, `Q_UF`); loading re-welds the mesh and factorizes those
//! systems again (faer's factor has no stable on-disk form; the
//! factorization is a small part of a build: see the README's farm table).
//! A loaded rig deforms bit for bit like the one that was saved.
//!
//! Layout (little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 16 | magic `tubemorph rig\n\0\0` |
//! | 4 | format version ([`FORMAT`]) |
//! | 2 + n | the tubemorph version that wrote it |
//! | 32 | key: BLAKE3 of the format, tubemorph version, mesh and rig settings ([`rig_key`]) |
//! | 8 | payload length |
//! | 32 | BLAKE3 of the payload |
//! | … | payload: the rig, postcard-encoded |
//!
//! Nothing is trusted before it is checked: the magic, format and key
//! first (another mesh, other settings or another tubemorph give
//! [`CacheError::Stale`]), then the payload length against the bytes, its
//! hash, its decoding (postcard reads lengths from the bytes it has, and
//! serde never pre-allocates more than a small bound), then every index and
//! length against the re-welded mesh ([`CacheError::Corrupt`]).

use super::bilaplacian::{RegionParts, RegionSystem};
use super::fixed::FixedVertex;
use super::{RigSettings, RigStats, RigidGroup};
use crate::mesh::weld::Weld;
use crate::mesh::TriMesh;
use crate::skeleton::{weld_settings, Skeleton};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::path::Path;

use super::Rig;

/// The file's first bytes.
pub const MAGIC: &[u8; 16] = b"tubemorph rig\n\0\0";
/// The layout version; a file of another is stale.
pub const FORMAT: u32 = 1;

/// Why a cache file was not used.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// The file does not start like a rig cache (never overwritten).
    #[error("is not a tubemorph rig cache")]
    NotACache,
    /// A rig cache of another mesh, other settings or another tubemorph.
    #[error("is a rig cache of {0}")]
    Stale(String),
    /// A rig cache whose contents do not check out.
    #[error("is a damaged rig cache ({0})")]
    Corrupt(String),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// What the file stores, borrowed for writing.
#[derive(serde::Serialize)]
struct Stored<'a> {
    skeleton: &'a Skeleton,
    crossing_pairs: &'a [(usize, usize)],
    fixed: &'a [FixedVertex],
    regions: Vec<&'a RegionParts>,
    region_sections: &'a [usize],
    rigid: &'a [RigidGroup],
    reference_normal: &'a Vector3<f64>,
    stats: &'a RigStats,
}

/// What the file stores, owned for reading (same fields, same order).
#[derive(serde::Deserialize)]
struct Loaded {
    skeleton: Skeleton,
    crossing_pairs: Vec<(usize, usize)>,
    fixed: Vec<FixedVertex>,
    regions: Vec<RegionParts>,
    region_sections: Vec<usize>,
    rigid: Vec<RigidGroup>,
    reference_normal: Vector3<f64>,
    stats: RigStats,
}

/// The key of a rig of `mesh` built with `settings`: BLAKE3 over the cache
/// format, the tubemorph version, the mesh's positions (f64 bits) and
/// triangles, and the settings.
pub fn rig_key(mesh: &TriMesh, settings: &RigSettings) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(MAGIC);
    h.update(&FORMAT.to_le_bytes());
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(&(mesh.positions.len() as u64).to_le_bytes());
    let mut buf = Vec::with_capacity(1 << 16);
    for p in &mesh.positions {
        for c in p.coords.iter() {
            buf.extend_from_slice(&c.to_bits().to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            h.update(&buf);
            buf.clear();
        }
    }
    h.update(&buf);
    buf.clear();
    h.update(&(mesh.triangles.len() as u64).to_le_bytes());
    for t in &mesh.triangles {
        for v in t {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            h.update(&buf);
            buf.clear();
        }
    }
    h.update(&buf);
    // `Debug` prints every float so that it reads back to the same bits.
    h.update(format!("{settings:?}").as_bytes());
    *h.finalize().as_bytes()
}

/// Write `rig` (built from a mesh whose [`rig_key`] is `key`) to `path`,
/// atomically. Returns the file's size.
///
/// # Errors
/// The I/O error.
pub fn save(rig: &Rig, key: &[u8; 32], path: &Path) -> std::io::Result<u64> {
    let stored = Stored {
        skeleton: &rig.skeleton,
        crossing_pairs: &rig.skeleton.stats.crossing_pairs,
        fixed: &rig.fixed,
        regions: rig.regions.iter().map(|r| r.parts()).collect(),
        region_sections: &rig.region_sections,
        rigid: &rig.rigid,
        reference_normal: &rig.reference_normal,
        stats: &rig.stats,
    };
    let payload = postcard::to_stdvec(&stored).map_err(std::io::Error::other)?;
    let bytes = encode(&payload, key);
    crate::output::atomic::write_atomic(path, &bytes)?;
    Ok(bytes.len() as u64)
}

/// A cache file's bytes: the header for `key` (this format and tubemorph
/// version) and `payload`.
pub fn encode(payload: &[u8], key: &[u8; 32]) -> Vec<u8> {
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let mut bytes = Vec::with_capacity(payload.len() + 128);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(version.len() as u16).to_le_bytes());
    bytes.extend_from_slice(version);
    bytes.extend_from_slice(key);
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(blake3::hash(payload).as_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

/// Whether `path` starts with the cache magic (a file that does not is never overwritten).
pub fn looks_like_cache(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 16];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| &head == MAGIC)
}

/// Read the rig of `mesh` with `settings` from `path` (see the module docs
/// for what is checked, in order).
///
/// # Errors
/// [`CacheError`]: not a cache, stale, damaged, or unreadable.
pub fn load(path: &Path, mesh: &TriMesh, settings: &RigSettings) -> Result<Rig, CacheError> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(CacheError::NotACache);
    }
    load_bytes(&std::fs::read(path)?, mesh, settings)
}

/// [`load`] from the file's bytes.
///
/// # Errors
/// As [`load`].
pub fn load_bytes(bytes: &[u8], mesh: &TriMesh, settings: &RigSettings) -> Result<Rig, CacheError> {
    let key = rig_key(mesh, settings);
    let mut r = Reader(bytes);
    if r.take(16) != Some(&MAGIC[..]) {
        return Err(CacheError::NotACache);
    }
    let format = r.u32().ok_or(CacheError::NotACache)?;
    if format != FORMAT {
        return Err(CacheError::Stale(format!(
            "format {format} (this tubemorph reads {FORMAT})"
        )));
    }
    let vlen = r.u16().ok_or_else(|| corrupt("truncated header"))? as usize;
    let version = r.take(vlen).ok_or_else(|| corrupt("truncated header"))?;
    let version = String::from_utf8_lossy(version).into_owned();
    let stored_key = r.take(32).ok_or_else(|| corrupt("truncated header"))?;
    if version != env!("CARGO_PKG_VERSION") {
        return Err(CacheError::Stale(format!("tubemorph {version}")));
    }
    if stored_key != key {
        return Err(CacheError::Stale(
            "another mesh or other rig settings".into(),
        ));
    }
    let len = r.u64().ok_or_else(|| corrupt("truncated header"))?;
    let hash = r.take(32).ok_or_else(|| corrupt("truncated header"))?;
    if r.0.len() as u64 != len {
        return Err(corrupt(&format!(
            "{} payload bytes, the header says {len}",
            r.0.len()
        )));
    }
    if blake3::hash(r.0).as_bytes() != hash {
        return Err(corrupt("the payload's checksum does not match"));
    }
    let mut data: Loaded =
        postcard::from_bytes(r.0).map_err(|e| corrupt(&format!("undecodable payload: {e}")))?;
    let weld = Weld::new(
        mesh,
        weld_settings(&settings.skeleton).map_err(|e| corrupt(&e.to_string()))?,
    );
    check(&data, weld.mesh.positions.len()).map_err(|e| corrupt(&e))?;
    data.skeleton.stats.crossing_pairs = data.crossing_pairs;
    let regions = data
        .regions
        .into_par_iter()
        .map(RegionSystem::factorize)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| corrupt(&e.to_string()))?;
    let centre_index = crate::mesh::spatial::PointIndex::new(&data.skeleton.centerline);
    let loop_balls = super::safety::LoopBalls::new(&data.skeleton);
    Ok(Rig {
        skeleton: data.skeleton,
        rest: mesh.positions.clone(),
        weld,
        fixed: data.fixed,
        regions,
        region_sections: data.region_sections,
        rigid: data.rigid,
        reference_normal: data.reference_normal,
        stats: data.stats,
        rest_crossings: Default::default(),
        centre_index,
        loop_balls,
    })
}

fn corrupt(why: &str) -> CacheError {
    CacheError::Corrupt(why.to_owned())
}

/// Every length and index of a decoded rig against `vertices` welded vertices.
fn check(d: &Loaded, vertices: usize) -> Result<(), String> {
    let sk = &d.skeleton;
    let n = sk.centerline.len();
    if n < 2 {
        return Err("fewer than two sections".into());
    }
    let lengths = [
        sk.initial_centerline.len(),
        sk.tangents.len(),
        sk.curvature.len(),
        sk.normals.len(),
        sk.frames.len(),
        sk.sections.len(),
    ];
    if lengths.iter().any(|&l| l != n) || sk.in_tube.len() != vertices {
        return Err("skeleton arrays of the wrong length".into());
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let points_finite =
        sk.centerline
            .iter()
            .chain(&sk.initial_centerline)
            .all(|p| finite(p.coords.as_slice()))
            && sk
                .tangents
                .iter()
                .chain(&sk.normals)
                .all(|v| finite(v.as_slice()))
            && sk.frames.iter().all(|f| {
                finite(f.t.as_slice()) && finite(f.u.as_slice()) && finite(f.v.as_slice())
            })
            && finite(&sk.curvature)
            && sk.spacing.is_finite()
            && sk.spacing > 0.0;
    if !points_finite {
        return Err("a non-finite skeleton value".into());
    }
    for s in &sk.sections {
        if s.loop_edges.len() != s.loop_points.len()
            || s.loop_edges
                .iter()
                .flatten()
                .any(|&v| v as usize >= vertices)
            || !s.loop_points.iter().all(|p| finite(p.coords.as_slice()))
        {
            return Err("a section loop out of range".into());
        }
    }
    if d.crossing_pairs.iter().any(|&(i, j)| i >= n || j >= n) {
        return Err("a crossing pair out of range".into());
    }
    if d.fixed.windows(2).any(|w| w[0].vertex >= w[1].vertex) {
        return Err("fixed vertices out of order".into());
    }
    for f in &d.fixed {
        if f.vertex as usize >= vertices
            || f.segment as usize + 1 >= n
            || !f.weight.is_finite()
            || !finite(f.offset.as_slice())
        {
            return Err("a fixed vertex out of range".into());
        }
    }
    for r in &d.regions {
        r.check(vertices)?;
    }
    if d.region_sections.len() != d.regions.len() || d.region_sections.iter().any(|&s| s >= n) {
        return Err("region sections out of range".into());
    }
    for g in &d.rigid {
        if g.section >= n || g.vertices.iter().any(|&v| v as usize >= vertices) {
            return Err("a rigid group out of range".into());
        }
    }
    if !finite(d.reference_normal.as_slice()) {
        return Err("a non-finite reference normal".into());
    }
    Ok(())
}

/// A cursor over the header's bytes.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.0.len() < n {
            return None;
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Some(a)
    }
    fn u16(&mut self) -> Option<u16> {
        self.take(2).map(|b| u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::Target;
    use crate::mesh::procedural;

    fn rig_and_mesh() -> (Rig, TriMesh) {
        let tube = procedural::arc_tube(0.5, 4.0, 1.5, 24, 120, false);
        let rig = Rig::build(&tube.mesh, &RigSettings::default()).unwrap();
        (rig, tube.mesh)
    }

    #[test]
    fn a_loaded_rig_deforms_bit_for_bit_like_the_built_one() {
        let (rig, mesh) = rig_and_mesh();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rig.bin");
        let settings = RigSettings::default();
        save(&rig, &rig_key(&mesh, &settings), &path).unwrap();
        let loaded = load(&path, &mesh, &settings).unwrap();
        let target = Target::parse("Helix(radius: 1.0, pitch: 2.0)")
            .unwrap()
            .load_files(Path::new("."))
            .unwrap();
        let a = rig.deform(&target, &|s| s, 1.1).unwrap();
        let b = loaded.deform(&target, &|s| s, 1.1).unwrap();
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.centerline, b.centerline);
        assert_eq!(rig.stats.fixed_vertices, loaded.stats.fixed_vertices);
        assert_eq!(rig.regions.len(), loaded.regions.len());
    }

    #[test]
    fn stale_foreign_and_damaged_files_are_told_apart() {
        let (rig, mesh) = rig_and_mesh();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rig.bin");
        let settings = RigSettings::default();
        save(&rig, &rig_key(&mesh, &settings), &path).unwrap();
        // Another mesh: stale.
        let mut moved = mesh.clone();
        moved.positions[0].x += 1e-9;
        assert!(matches!(
            load(&path, &moved, &settings),
            Err(CacheError::Stale(_))
        ));
        // Other settings: stale.
        let mut other = settings.clone();
        other.epsilon_factor = 0.2;
        assert!(matches!(
            load(&path, &mesh, &other),
            Err(CacheError::Stale(_))
        ));
        // Not a cache at all.
        let foreign = dir.path().join("foreign.bin");
        std::fs::write(&foreign, b"solid tube\nendsolid\n").unwrap();
        assert!(matches!(
            load(&foreign, &mesh, &settings),
            Err(CacheError::NotACache)
        ));
        assert!(!looks_like_cache(&foreign) && looks_like_cache(&path));
        // Every truncation and a flipped payload byte: damaged, never a panic.
        let bytes = std::fs::read(&path).unwrap();
        let damaged = dir.path().join("damaged.bin");
        for cut in [20, 60, 100, bytes.len() / 2, bytes.len() - 1] {
            std::fs::write(&damaged, &bytes[..cut]).unwrap();
            let r = load(&damaged, &mesh, &settings);
            assert!(
                matches!(r, Err(CacheError::Corrupt(_)) | Err(CacheError::NotACache)),
                "cut at {cut}"
            );
        }
        let mut flipped = bytes.clone();
        let last = flipped.len() - 7;
        flipped[last] ^= 0x40;
        std::fs::write(&damaged, &flipped).unwrap();
        assert!(matches!(
            load(&damaged, &mesh, &settings),
            Err(CacheError::Corrupt(_))
        ));
    }

    #[test]
    fn a_crafted_payload_with_the_right_checksum_is_checked_index_by_index() {
        let (rig, mesh) = rig_and_mesh();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rig.bin");
        let settings = RigSettings::default();
        // A fixed vertex pointing past the mesh (the last, so the order
        // holds), then two out of order, each with a correct header and checksum.
        let mut past = rig.fixed.clone();
        past.last_mut().unwrap().vertex = u32::MAX;
        let mut swapped = rig.fixed.clone();
        swapped.swap(0, 1);
        for (fixed, why_expected) in [
            (past, "fixed vertex out of range"),
            (swapped, "out of order"),
        ] {
            let stored = Stored {
                skeleton: &rig.skeleton,
                crossing_pairs: &[],
                fixed: &fixed,
                regions: rig.regions.iter().map(|r| r.parts()).collect(),
                region_sections: &rig.region_sections,
                rigid: &rig.rigid,
                reference_normal: &rig.reference_normal,
                stats: &rig.stats,
            };
            let payload = postcard::to_stdvec(&stored).unwrap();
            std::fs::write(&path, encode(&payload, &rig_key(&mesh, &settings))).unwrap();
            match load(&path, &mesh, &settings) {
                Err(CacheError::Corrupt(why)) => assert!(why.contains(why_expected), "{why}"),
                other => panic!("expected a damaged cache, got {:?}", other.err()),
            }
        }
    }
}
