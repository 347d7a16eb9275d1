//! `tubemorph merge DIR`: the single-file outputs of a render done in
//! shards (`render --shard K/N`), from the files the shards left.
//!
//! Each shard leaves `shards/shard-KKKK-of-NNNN.json` (its record, written
//! last, atomically: a shard that did not finish has none): the tubemorph
//! version, the scene file (absolute path and BLAKE3 of its bytes), the
//! mesh's rig key ([`crate::deform::cache::rig_key`]), the report's head,
//! its frame records (checksums included), its contact-sheet thumbnails
//! with their checksums, its frames' target centerlines (shape-space
//! scenes), where its positions are when the scene writes no frame GLBs,
//! and its timings.
//!
//! `merge` checks that the records are of one render (same version, scene
//! bytes, mesh, shard count, heads equal apart from timings) and that every
//! shard is there — a missing one is an error naming its frames — then
//! streams the frames in order from the frame GLBs' `POSITION` data (or the
//! shards' positions files), each checked against its checksum, into the
//! same writers a full render uses ([`super::singles`]), and writes
//! `report.json`, `report.html`, `timings.html` and `centerlines.json`
//! like a full render. The frames are not deformed again; the rig is not
//! built, except for an unfolding scene (whose output surface is the slit
//! of the straightened tube), which uses the shards' rig cache when it is
//! valid. Every output is byte-identical to a full render's, `report.json`
//! apart from `timings_ms` (and `timings.html`); merging twice gives the
//! same bytes.

use super::shard::{Shard, RECORD_FORMAT, SHARD_DIR};
use super::singles::{Singles, Sink};
use super::{io_err, report, Job, SequenceError};
use crate::mesh::weld::Weld;
use crate::mesh::Surface;
use crate::output::lock::{remove_stale_temporaries, FolderLock};
use crate::sandbox::{FileId, Sandbox};
use crate::scene::Scene;
use image::RgbaImage;
use nalgebra::Point3;
use serde_json::{json, Value};
use std::collections::HashSet;
use std::io::Read;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Largest shard record read (a few hundred bytes per frame).
const MAX_RECORD_BYTES: u64 = 1 << 30;

/// The scene file a shard rendered: its absolute path and the BLAKE3 of its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneIdentity {
    pub path: PathBuf,
    pub hash: String,
}

/// What one shard leaves for `merge` (see the module docs).
#[derive(Clone, Debug)]
pub struct ShardRecord {
    pub shard: Shard,
    pub frames: RangeInclusive<usize>,
    pub scene: SceneIdentity,
    /// Hex of the mesh's rig key.
    pub mesh_key: String,
    pub images: bool,
    pub allow_folding: bool,
    pub rig_cache: Option<PathBuf>,
    /// The report's head (scene, mesh, skeleton, rig).
    pub head: Value,
    /// The frame records, in order.
    pub records: Value,
    /// `{frame, file, checksum}` of each contact-sheet thumbnail, in order.
    pub thumbnails: Vec<Value>,
    /// `{file, layout_vertices}` of the positions file, when the scene writes no frame GLBs.
    pub positions: Option<Value>,
    /// The target centerline of each of its frames (shape-space scenes).
    pub centerlines: Option<Vec<Vec<Point3<f64>>>>,
    pub timings: Value,
}

impl ShardRecord {
    /// The record as written.
    pub fn to_json(&self) -> Value {
        json!({
            "format": RECORD_FORMAT,
            "tubemorph": env!("CARGO_PKG_VERSION"),
            "shard": [self.shard.index, self.shard.count],
            "frames": [self.frames.start(), self.frames.end()],
            "scene_path": self.scene.path.display().to_string(),
            "scene_hash": self.scene.hash,
            "mesh_key": self.mesh_key,
            "images": self.images,
            "allow_folding": self.allow_folding,
            "rig_cache": self.rig_cache.as_ref().map(|p| p.display().to_string()),
            "head": self.head,
            "records": self.records,
            "thumbnails": self.thumbnails,
            "positions": self.positions,
            "centerlines": self.centerlines.as_ref().map(|cs| cs
                .iter()
                .map(|c| c.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>())
                .collect::<Vec<_>>()),
            "timings_ms": self.timings,
        })
    }

    /// Read a record back, checking every field's type; `Err` says which is wrong.
    pub fn from_json(v: &Value) -> Result<ShardRecord, String> {
        let field = |k: &str| v.get(k).ok_or_else(|| format!("no \"{k}\""));
        let uint = |x: &Value, k: &str| {
            x.as_u64()
                .map(|x| x as usize)
                .ok_or_else(|| format!("\"{k}\" is not a whole number"))
        };
        let pair = |k: &str| -> Result<(usize, usize), String> {
            match field(k)?.as_array().map(|a| a.as_slice()) {
                Some([a, b]) => Ok((uint(a, k)?, uint(b, k)?)),
                _ => Err(format!("\"{k}\" is not a pair of numbers")),
            }
        };
        let text = |k: &str| -> Result<String, String> {
            field(k)?
                .as_str()
                .map(str::to_owned)
                .ok_or_else(|| format!("\"{k}\" is not text"))
        };
        let flag = |k: &str| {
            field(k)?
                .as_bool()
                .ok_or_else(|| format!("\"{k}\" is not true or false"))
        };
        if field("format")?.as_u64() != Some(RECORD_FORMAT) {
            return Err(format!(
                "a shard record of another format (this tubemorph reads format {RECORD_FORMAT})"
            ));
        }
        let (k, n) = pair("shard")?;
        let shard = Shard::new(k, n).map_err(|e| e.to_string())?;
        let (a, b) = pair("frames")?;
        let head = field("head")?.clone();
        if !head.is_object() {
            return Err("\"head\" is not an object".into());
        }
        let records = field("records")?.clone();
        if !records.is_array() {
            return Err("\"records\" is not a list".into());
        }
        let thumbnails = field("thumbnails")?
            .as_array()
            .ok_or("\"thumbnails\" is not a list")?
            .clone();
        let centerlines = match field("centerlines")? {
            Value::Null => None,
            Value::Array(cs) => Some(
                cs.iter()
                    .map(|c| {
                        c.as_array()
                            .ok_or("a centerline is not a list")?
                            .iter()
                            .map(|p| match p.as_array().map(|a| a.as_slice()) {
                                Some([x, y, z]) => match (x.as_f64(), y.as_f64(), z.as_f64()) {
                                    (Some(x), Some(y), Some(z)) => Ok(Point3::new(x, y, z)),
                                    _ => Err("a centerline point is not three numbers"),
                                },
                                _ => Err("a centerline point is not three numbers"),
                            })
                            .collect::<Result<Vec<_>, _>>()
                    })
                    .collect::<Result<Vec<_>, _>>()?,
            ),
            _ => return Err("\"centerlines\" is not a list".into()),
        };
        Ok(ShardRecord {
            shard,
            frames: a..=b,
            scene: SceneIdentity {
                path: PathBuf::from(text("scene_path")?),
                hash: text("scene_hash")?,
            },
            mesh_key: text("mesh_key")?,
            images: flag("images")?,
            allow_folding: flag("allow_folding")?,
            rig_cache: field("rig_cache")?.as_str().map(PathBuf::from),
            head,
            records,
            thumbnails,
            positions: field("positions")?
                .as_object()
                .map(|o| Value::Object(o.clone())),
            centerlines,
            timings: field("timings_ms")?.clone(),
        })
    }
}

/// The outcome of a merge.
#[derive(Clone, Debug)]
pub struct MergeSummary {
    pub scene: String,
    pub frames: usize,
    pub shards: usize,
    pub refused: Vec<usize>,
    pub flagged: Vec<usize>,
    pub sequence_files: Vec<PathBuf>,
    pub report_path: PathBuf,
    pub merge_ms: f64,
}

fn merge_err(dir: &Path, why: impl std::fmt::Display) -> SequenceError {
    SequenceError::Merge(format!("merge {}: {why}", dir.display()))
}

/// Read every shard record under `dir/shards/`, sorted by shard.
///
/// # Errors
/// [`SequenceError::Merge`]: no records, an unreadable or malformed one,
/// records of different renders.
pub fn read_records(dir: &Path) -> Result<Vec<ShardRecord>, SequenceError> {
    let shard_dir = dir.join(SHARD_DIR);
    let entries = std::fs::read_dir(&shard_dir).map_err(|e| {
        merge_err(
            dir,
            format!("no shard records in {} ({e}); render the scene with --shard K/N into this folder first", shard_dir.display()),
        )
    })?;
    let files = Sandbox::new();
    let mut out: Vec<ShardRecord> = Vec::new();
    let mut names: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                n.starts_with("shard-") && n.ends_with(".json")
            })
        })
        .collect();
    names.sort();
    for path in names {
        let bytes = files
            .read(&path, MAX_RECORD_BYTES)
            .map_err(|e| merge_err(dir, e))?;
        let v: Value = serde_json::from_slice(&bytes)
            .map_err(|e| merge_err(dir, format!("{}: not a shard record ({e})", path.display())))?;
        let r = ShardRecord::from_json(&v)
            .map_err(|e| merge_err(dir, format!("{}: {e}", path.display())))?;
        let version = v["tubemorph"].as_str().unwrap_or("?");
        if version != env!("CARGO_PKG_VERSION") {
            return Err(merge_err(
                dir,
                format!(
                    "shard {} was rendered by tubemorph {version}, this is {}; render it again",
                    r.shard,
                    env!("CARGO_PKG_VERSION")
                ),
            ));
        }
        if path.file_name().map(|n| n.to_string_lossy().into_owned()) != Some(r.shard.record_name())
        {
            return Err(merge_err(
                dir,
                format!("{} holds the record of shard {}", path.display(), r.shard),
            ));
        }
        out.push(r);
    }
    if out.is_empty() {
        return Err(merge_err(
            dir,
            format!(
                "no shard records in {}; render the scene with --shard K/N into this folder first",
                shard_dir.display()
            ),
        ));
    }
    out.sort_by_key(|r| r.shard.index);
    Ok(out)
}

/// The head without its timings (`timings_ms` removed at every level).
fn without_timings(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "timings_ms")
                .map(|(k, v)| (k.clone(), without_timings(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timings).collect()),
        other => other.clone(),
    }
}

/// Check that `records` are every shard of one render of `frames` frames.
fn check_complete(dir: &Path, records: &[ShardRecord]) -> Result<usize, SequenceError> {
    let first = &records[0];
    let count = first.shard.count;
    let frames = first.head["frame_count"]
        .as_u64()
        .ok_or_else(|| merge_err(dir, "shard 1's record has no frame count"))?
        as usize;
    let head = without_timings(&first.head);
    for r in records {
        if r.shard.count != count {
            return Err(merge_err(
                dir,
                format!(
                    "{} holds records of {count} and of {} shards; remove the stale ones",
                    SHARD_DIR, r.shard.count
                ),
            ));
        }
        if r.scene != first.scene || r.mesh_key != first.mesh_key {
            return Err(merge_err(
                dir,
                format!(
                    "shard {} rendered another scene or mesh than shard {} (scene {} vs {})",
                    r.shard,
                    first.shard,
                    r.scene.path.display(),
                    first.scene.path.display()
                ),
            ));
        }
        if r.images != first.images || r.allow_folding != first.allow_folding {
            return Err(merge_err(
                dir,
                format!(
                    "shard {} was rendered with other options (--no-images, --allow-folding) than shard {}",
                    r.shard, first.shard
                ),
            ));
        }
        if without_timings(&r.head) != head {
            return Err(merge_err(
                dir,
                format!(
                    "shard {}'s report differs from shard {}'s",
                    r.shard, first.shard
                ),
            ));
        }
        let want = r
            .shard
            .frames(frames)
            .map_err(|e| merge_err(dir, format!("shard {}: {e}", r.shard)))?;
        if r.frames != want {
            return Err(merge_err(
                dir,
                format!(
                    "shard {} holds frames {}..{}, not its {}..{}",
                    r.shard,
                    r.frames.start(),
                    r.frames.end(),
                    want.start(),
                    want.end()
                ),
            ));
        }
        let listed: Vec<usize> = r
            .records
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|f| f["frame"].as_u64())
                    .map(|k| k as usize)
                    .collect()
            })
            .unwrap_or_default();
        if listed != want.clone().collect::<Vec<_>>() {
            return Err(merge_err(
                dir,
                format!(
                    "shard {}'s record does not list its frames in order",
                    r.shard
                ),
            ));
        }
    }
    let have: HashSet<usize> = records.iter().map(|r| r.shard.index).collect();
    let missing: Vec<Shard> = (1..=count)
        .filter(|k| !have.contains(k))
        .map(|k| Shard { index: k, count })
        .collect();
    if !missing.is_empty() {
        let mut frames_missing = Vec::new();
        for s in &missing {
            frames_missing.extend(s.frames(frames).map_err(|e| merge_err(dir, e))?);
        }
        let names: Vec<String> = missing.iter().map(|s| s.to_string()).collect();
        return Err(merge_err(
            dir,
            format!(
                "shard{} {} of {count} missing (no record in {SHARD_DIR}/): frames {} not rendered",
                if missing.len() > 1 { "s" } else { "" },
                names.join(", "),
                crate::output::report_html::ranges(&frames_missing)
            ),
        ));
    }
    Ok(frames)
}

/// Merge the shards rendered into `dir` (see the module docs). `sandbox`
/// governs what the scene may read, as for `render`.
///
/// # Errors
/// [`SequenceError::Merge`] for missing, mismatched or damaged shards (one
/// line naming them), a changed scene or mesh; I/O errors.
pub fn merge(dir: &Path, sandbox: &Sandbox) -> Result<MergeSummary, SequenceError> {
    let t_all = Instant::now();
    let lock = FolderLock::acquire(dir).map_err(io_err(dir))?;
    let written = Mutex::new(Vec::new());
    let result = merge_locked(dir, sandbox, &written, t_all);
    if result.is_err() {
        for p in written.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            let _ = std::fs::remove_file(p);
        }
    }
    drop(lock);
    result
}

fn merge_locked(
    dir: &Path,
    sandbox: &Sandbox,
    written: &Mutex<Vec<PathBuf>>,
    t_all: Instant,
) -> Result<MergeSummary, SequenceError> {
    let records = read_records(dir)?;
    let n = check_complete(dir, &records)?;
    let first = &records[0];

    // The scene the shards rendered, byte for byte, and its mesh.
    let scene_path = &first.scene.path;
    let bytes = sandbox
        .read(scene_path, crate::limits::MAX_TEXT_FILE_BYTES)
        .map_err(|e| merge_err(dir, format!("the shards' scene: {e}")))?;
    if hash_hex(&bytes) != first.scene.hash {
        return Err(merge_err(
            dir,
            format!(
                "the scene {} changed since the shards were rendered; render them again",
                scene_path.display()
            ),
        ));
    }
    let mut scene = Scene::load_in(scene_path, sandbox)?;
    scene.allow_folding = first.allow_folding;
    let loaded = scene.load_mesh()?;
    if super::hex(&crate::deform::cache::rig_key(&loaded.mesh, &scene.rig)) != first.mesh_key {
        return Err(merge_err(
            dir,
            format!(
                "the mesh {} changed since the shards were rendered; render them again",
                loaded.path.display()
            ),
        ));
    }
    // The output surface: the welded input, or the slit of an unfolding scene.
    let (surface, rest): (Surface, Vec<Point3<f64>>) = if scene.unfold.is_some() {
        let prepared = super::prepare_with_cache(scene.clone(), first.rig_cache.as_deref())?;
        (
            prepared.output_surface().clone(),
            prepared.output_rest().to_vec(),
        )
    } else {
        let weld = Weld::new(
            &loaded.mesh,
            crate::skeleton::weld_settings(&scene.rig.skeleton).map_err(|e| merge_err(dir, e))?,
        );
        let rest = loaded.mesh.positions.clone();
        (Surface::welded(&weld, loaded.attributes), rest)
    };

    let mut inputs: HashSet<FileId> = sandbox.files_read().into_iter().map(|(id, _)| id).collect();
    inputs.extend(FileId::of(scene_path));
    inputs.extend(FileId::of(&loaded.path));
    let images = first.images;
    let o = &scene.outputs;
    let job = Job::new(dir, images, written, &inputs);
    let name = scene.name.clone();
    let paths = super::singles::Paths::of(dir, &name);
    let pages = report::Pages::of(dir);
    let report_path = dir.join("report.json");
    remove_stale_temporaries(&[dir.to_path_buf(), dir.join("mesh")]);
    for p in [
        &report_path,
        &paths.morph,
        &paths.pc2,
        &paths.usd,
        &paths.rest,
        &paths.sheet,
    ]
    .into_iter()
    .chain(pages.all().iter())
    {
        if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()) {
            super::guard(&job, p)?;
            std::fs::remove_file(p).map_err(io_err(p))?;
        }
    }

    let all_records: Vec<Value> = records
        .iter()
        .flat_map(|r| r.records.as_array().cloned().unwrap_or_default())
        .collect();
    let refused: Vec<usize> = all_records
        .iter()
        .filter(|f| f["refused"].as_bool() == Some(true))
        .filter_map(|f| f["frame"].as_u64().map(|k| k as usize))
        .collect();
    let flagged: Vec<usize> = all_records
        .iter()
        .filter(|f| f["refused"].as_bool() != Some(true) && f["rcc"].as_str() != Some("ok"))
        .filter_map(|f| f["frame"].as_u64().map(|k| k as usize))
        .collect();

    let sink = Sink {
        scene: &scene,
        surface: &surface,
        rest: &rest,
    };
    let contact = images && o.images && o.contact_sheet;
    let mut sequence_files = Vec::new();
    let mut sheet_layout = None;
    let t_stream = Instant::now();
    if refused.is_empty() {
        let mut singles = Singles::open(&sink, &job, contact)?;
        let files = Sandbox::new();
        let layout_n = surface.layout_vertex_count();
        for r in &records {
            let mut spool = match &r.positions {
                Some(p) => Some(open_positions(dir, r, p, layout_n, &files)?),
                None => None,
            };
            if singles.wants_positions() {
                for f in r.records.as_array().into_iter().flatten() {
                    let k = f["frame"].as_u64().unwrap_or(0) as usize;
                    // Layout-order positions, f32 values as the frame GLB stores them.
                    let stored = match &mut spool {
                        Some(file) => {
                            let mut raw = vec![0u8; 12 * layout_n];
                            file.read_exact(&mut raw).map_err(|e| {
                                merge_err(
                                    dir,
                                    format!(
                                        "shard {}'s positions end before frame {k} ({e})",
                                        r.shard
                                    ),
                                )
                            })?;
                            raw.chunks_exact(12)
                                .map(|b| {
                                    let c = |i: usize| {
                                        f64::from(f32::from_le_bytes([
                                            b[4 * i],
                                            b[4 * i + 1],
                                            b[4 * i + 2],
                                            b[4 * i + 3],
                                        ]))
                                    };
                                    Point3::new(c(0), c(1), c(2))
                                })
                                .collect()
                        }
                        None => {
                            let path = super::frame_mesh_path(dir, &name, k);
                            let p = crate::output::gltf::read_glb_positions_in(&path, &files)
                                .map_err(|e| merge_err(dir, e))?;
                            if p.len() != layout_n {
                                return Err(merge_err(
                                    dir,
                                    format!(
                                        "{}: {} positions, not this render's {layout_n} (is it a frame of this render?)",
                                        path.display(),
                                        p.len()
                                    ),
                                ));
                            }
                            p
                        }
                    };
                    let sum = format!("fnv1a64:{:016x}", super::positions_checksum(&stored));
                    if f["checksum"].as_str() != Some(sum.as_str()) {
                        return Err(merge_err(
                            dir,
                            format!(
                                "frame {k}'s positions do not match shard {}'s checksum (changed since it was rendered?)",
                                r.shard
                            ),
                        ));
                    }
                    singles.add(&sink, k, &from_layout(&surface, &stored, rest.len()))?;
                }
            }
            if contact {
                for t in &r.thumbnails {
                    singles.add_thumbnail(read_thumbnail(dir, t, &files)?);
                }
            }
        }
        (sequence_files, sheet_layout) = singles.finish(&sink, &job)?;
    }
    let stream_ms = super::ms(t_stream);

    // The report: the shards' head and frames, as a full render writes it.
    let sum = |key: &str| -> f64 {
        (records
            .iter()
            .map(|r| r.timings[key].as_f64().unwrap_or(0.0))
            .sum::<f64>()
            * 1e3)
            .round()
            / 1e3
    };
    let most = |key: &str| -> f64 {
        records
            .iter()
            .map(|r| r.timings[key].as_f64().unwrap_or(0.0))
            .fold(0.0, f64::max)
    };
    let timings = json!({
        "load": most("load"),
        "rig": most("rig"),
        "slit": most("slit"),
        "frames_wall": sum("frames_wall"),
        "deform_sum": sum("deform_sum"),
        "render_sum": sum("render_sum"),
        "write_sum": sum("write_sum"),
        "self_intersection_audit_sum": sum("self_intersection_audit_sum"),
        "sequence_files": stream_ms,
        "merge": super::ms(t_all),
        "total": most("total") + super::ms(t_all),
        "shards": records.iter().map(|r| json!({"shard": r.shard.to_string(), "timings_ms": r.timings})).collect::<Vec<_>>(),
    });
    let tail = report::Tail {
        range: (1, n),
        full: true,
        refused: &refused,
        flagged: &flagged,
        sequence_files: &sequence_files,
        frames: Value::Array(all_records),
        timings,
        contact_sheet: sheet_layout,
    };
    let mut report_value = report::assemble(first.head.clone(), tail);
    let curves = if scene.wants_shape_space() && n <= crate::limits::MAX_SHAPE_SPACE_FRAMES {
        let mut all = Vec::with_capacity(n);
        for r in &records {
            all.extend(r.centerlines.clone().ok_or_else(|| {
                merge_err(
                    dir,
                    format!("shard {}'s record has no target centerlines", r.shard),
                )
            })?);
        }
        if all.len() != n {
            return Err(merge_err(
                dir,
                "the shards' target centerlines are not one per frame",
            ));
        }
        Some(all)
    } else {
        None
    };
    report::write(
        &job,
        &mut report_value,
        &report::Finish {
            scene: &scene,
            full: true,
            curves,
            report_path: &report_path,
            pages: &pages,
            page_pngs: images && o.png,
        },
    )?;
    Ok(MergeSummary {
        scene: name,
        frames: n,
        shards: records.len(),
        refused,
        flagged,
        sequence_files,
        report_path,
        merge_ms: super::ms(t_all),
    })
}

/// BLAKE3 of `bytes` as `blake3:<hex>`.
pub(super) fn hash_hex(bytes: &[u8]) -> String {
    format!("blake3:{}", blake3::hash(bytes).to_hex())
}

/// Open a shard's positions file after checking its size: `12 × layout
/// vertices` bytes per written frame.
fn open_positions(
    dir: &Path,
    r: &ShardRecord,
    p: &Value,
    layout_n: usize,
    files: &Sandbox,
) -> Result<std::io::BufReader<std::fs::File>, SequenceError> {
    let file = p["file"]
        .as_str()
        .ok_or_else(|| merge_err(dir, format!("shard {}'s positions have no file", r.shard)))?;
    if p["layout_vertices"].as_u64() != Some(layout_n as u64) {
        return Err(merge_err(
            dir,
            format!("shard {}'s positions are of another mesh", r.shard),
        ));
    }
    let path = inside(dir, file)?;
    let (f, len) = files.open(&path).map_err(|e| merge_err(dir, e))?;
    let written = r.records.as_array().map_or(0, |a| {
        a.iter()
            .filter(|f| f["refused"].as_bool() != Some(true))
            .count()
    });
    if len != (written * 12 * layout_n) as u64 {
        return Err(merge_err(
            dir,
            format!(
                "{}: {len} bytes, not the {} of {written} frames",
                path.display(),
                written * 12 * layout_n
            ),
        ));
    }
    Ok(std::io::BufReader::with_capacity(1 << 20, f))
}

/// `file` (a path the record names) inside `dir`: relative, without `..`.
fn inside(dir: &Path, file: &str) -> Result<PathBuf, SequenceError> {
    let rel = Path::new(file);
    let ok = rel
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    if !ok || file.is_empty() {
        return Err(merge_err(
            dir,
            format!("a shard record names {file:?}, which is not inside the folder"),
        ));
    }
    Ok(dir.join(rel))
}

/// A contact-sheet thumbnail a shard left, checked against its checksum.
fn read_thumbnail(dir: &Path, t: &Value, files: &Sandbox) -> Result<RgbaImage, SequenceError> {
    let file = t["file"]
        .as_str()
        .ok_or_else(|| merge_err(dir, "a thumbnail without a file"))?;
    let path = inside(dir, file)?;
    let bytes = files
        .read(&path, crate::limits::MAX_IMAGE_FILE_BYTES)
        .map_err(|e| merge_err(dir, e))?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| merge_err(dir, format!("{}: {e}", path.display())))?
        .to_rgba8();
    let sum = format!(
        "fnv1a64:{:016x}",
        super::fnv1a64(super::FNV_OFFSET, img.as_raw())
    );
    if t["checksum"].as_str() != Some(sum.as_str()) {
        return Err(merge_err(
            dir,
            format!("{}: does not match its shard's checksum", path.display()),
        ));
    }
    Ok(img)
}

/// Positions of the output topology (`#V_out` = `vertices`) from the layout's.
fn from_layout(surface: &Surface, layout: &[Point3<f64>], vertices: usize) -> Vec<Point3<f64>> {
    match surface.split() {
        Some(split) => {
            let mut out = vec![Point3::origin(); vertices];
            for (&v, p) in split.vertex_of.iter().zip(layout) {
                out[v as usize] = *p;
            }
            out
        }
        None => layout[..vertices].to_vec(),
    }
}
