//! Before the first frame: the scene's mesh loaded, its rig built or
//! loaded from a rig cache, an unfolding scene's slit cut, and what the
//! frames reuse (the output surface, section radii for framing, the rest
//! mesh's crossing faces).

use super::*;

/// What became of a rig cache in [`prepare_with_cache`].
#[derive(Clone, Debug)]
pub struct RigCacheUse {
    pub path: PathBuf,
    /// The rig was loaded from it (else built, and the file written).
    pub used: bool,
    /// Why it was rebuilt (stale or damaged), for a one-line note.
    pub note: Option<String>,
    /// Milliseconds spent writing it (0 when it was used).
    pub write_ms: f64,
}

/// Load the scene's mesh and build its rig (skeleton, fixed vertices, factorizations).
///
/// # Errors
/// [`SequenceError::Mesh`] if the mesh cannot be loaded,
/// [`SequenceError::Rig`] if it is not a usable tube.
pub fn prepare(scene: Scene) -> Result<Prepared, SequenceError> {
    prepare_with_cache(scene, None)
}

/// The rig of `scene`'s mesh alone (`tubemorph rig`): the mesh loaded and
/// the rig built, or loaded from `cache` as [`prepare_with_cache`] does,
/// without the rest of what a render prepares. Returns the rig, the
/// milliseconds it took and what became of the cache.
///
/// # Errors
/// As [`prepare_with_cache`].
pub fn rig_of(
    scene: &Scene,
    cache: Option<&Path>,
) -> Result<(Rig, f64, Option<RigCacheUse>), SequenceError> {
    let loaded = scene.load_mesh()?;
    rig_for(
        scene,
        &loaded.mesh,
        &loaded.path.display().to_string(),
        cache,
    )
}

/// Build the rig of `mesh` for `scene`, or load it from `cache` when that
/// holds this mesh's rig with these settings (see [`crate::deform::cache`]).
/// A missing, stale or damaged cache is (re)built and written; a file that
/// is not a rig cache, or is one of the render's inputs, is refused.
pub(super) fn rig_for(
    scene: &Scene,
    mesh: &TriMesh,
    mesh_name: &str,
    cache: Option<&Path>,
) -> Result<(Rig, f64, Option<RigCacheUse>), SequenceError> {
    use crate::deform::cache::{self, CacheError};
    let build = || {
        let t = Instant::now();
        Rig::build(mesh, &scene.rig)
            .map(|rig| (rig, ms(t)))
            .map_err(|error| SequenceError::Rig {
                mesh: mesh_name.to_owned(),
                error,
            })
    };
    let Some(path) = cache else {
        let (rig, rig_ms) = build()?;
        return Ok((rig, rig_ms, None));
    };
    let refuse = |error| SequenceError::RigCache {
        path: path.to_path_buf(),
        error,
    };
    let mut inputs = scene.sandbox.files_read();
    inputs.extend(FileId::of(&scene.path).map(|id| (id, scene.path.clone())));
    crate::output::atomic::check_outputs(&inputs, &[("the rig cache", path)])
        .map_err(|e| refuse(CacheError::Io(std::io::Error::other(e))))?;
    let mut note = None;
    if std::fs::symlink_metadata(path).is_ok() {
        let t = Instant::now();
        match cache::load(path, mesh, &scene.rig) {
            Ok(rig) => {
                let rig_ms = ms(t);
                return Ok((
                    rig,
                    rig_ms,
                    Some(RigCacheUse {
                        path: path.to_path_buf(),
                        used: true,
                        note: None,
                        write_ms: 0.0,
                    }),
                ));
            }
            Err(CacheError::NotACache) => {
                return Err(refuse(std::io::Error::other(
                    "is not a tubemorph rig cache; refusing to replace it (remove it or choose another --rig-cache)",
                ).into()))
            }
            Err(CacheError::Io(e)) => return Err(refuse(CacheError::Io(e))),
            Err(e @ (CacheError::Stale(_) | CacheError::Corrupt(_))) => {
                note = Some(format!("rig cache {} {e}; rebuilding it", path.display()));
            }
        }
    }
    let (rig, rig_ms) = build()?;
    let t = Instant::now();
    cache::save(&rig, &cache::rig_key(mesh, &scene.rig), path)
        .map_err(|e| refuse(CacheError::Io(e)))?;
    Ok((
        rig,
        rig_ms,
        Some(RigCacheUse {
            path: path.to_path_buf(),
            used: false,
            note,
            write_ms: ms(t),
        }),
    ))
}

/// [`prepare`], with the rig from `cache` when it holds it (`render
/// --rig-cache`; see [`rig_for`] for a missing, stale or foreign file).
///
/// # Errors
/// As [`prepare`]; [`SequenceError::RigCache`] for a cache that is not one
/// or cannot be written.
pub fn prepare_with_cache(scene: Scene, cache: Option<&Path>) -> Result<Prepared, SequenceError> {
    let t = Instant::now();
    let loaded = scene.load_mesh()?;
    let load_ms = ms(t);
    let mesh_name = loaded.path.display().to_string();
    if scene.outputs.morph {
        crate::limits::check_morph_glb(
            loaded.mesh.positions.len(),
            loaded.mesh.triangles.len(),
            scene.frames,
            scene.outputs.morph_normals,
        )
        .map_err(|e| SequenceError::Limit(format!("{}: {e}", scene.path.display())))?;
    }
    let (rig, rig_ms, rig_cache) = rig_for(&scene, &loaded.mesh, &mesh_name, cache)?;
    let t = Instant::now();
    let slit = match &scene.unfold {
        Some(u) => Some(cut_slit(&rig, u.slit, &mesh_name)?),
        None => None,
    };
    let slit_ms = if slit.is_some() { ms(t) } else { 0.0 };
    let mesh = loaded.mesh;
    let out_rest = match &slit {
        Some(s) => duplicate(&mesh.positions, s),
        None => mesh.positions.clone(),
    };
    let surface = match &slit {
        Some(s) => s.surface(&loaded.attributes),
        None => Surface::welded(rig.weld(), loaded.attributes),
    };
    let unfold_sections = slit
        .as_ref()
        .map(|s| straight_sections(s, rig.skeleton.centerline.len()))
        .unwrap_or_default();
    let section_radii = section_radii(&rig, &mesh.positions);
    let rest_curvature =
        matches!(&scene.color, crate::scene::raw::RawColor::Curvature(c) if c.range.is_none())
            .then(|| {
                let (p, t) = surface.welded_view(&out_rest);
                render::curvature_range(&render::mean_curvature(&p, t))
            });
    let out_triangles = slit.as_ref().map_or(&mesh.triangles[..], |s| s.triangles());
    let audit = scene.outputs.self_intersections.then(|| match &slit {
        None => FrameAudit::Rig,
        Some(_) => {
            let audit = intersect::Audit::new(&out_rest, out_triangles);
            let rest = audit.faces(&out_rest, Threads::All);
            FrameAudit::Slit(Box::new(audit), rest)
        }
    });
    Ok(Prepared {
        scene,
        mesh,
        mesh_name,
        mesh_notes: loaded.notes,
        rig,
        load_ms,
        rig_ms,
        rig_cache,
        section_radii,
        rest_curvature,
        audit,
        slit,
        slit_ms,
        out_rest,
        unfold_sections,
        surface,
    })
}

/// Straighten the rig onto `Line()` (no twist, stretch 1) and slit it.
pub(super) fn cut_slit(rig: &Rig, choice: SlitChoice, mesh: &str) -> Result<Slit, SequenceError> {
    let line = ResolvedTarget::Line;
    let straight = rig
        .deform(&line, &|_| 0.0, 1.0)
        .map_err(|error| SequenceError::Rig {
            mesh: mesh.to_owned(),
            error,
        })?;
    Slit::from_deformed(&straight, rig.triangles(), choice).map_err(|error| SequenceError::Unfold {
        mesh: mesh.to_owned(),
        error,
    })
}

/// `positions` (`#V`) in the slit's output topology (`#V_out`): each
/// duplicate at its original's place.
pub(super) fn duplicate(positions: &[Point3<f64>], slit: &Slit) -> Vec<Point3<f64>> {
    slit.source_vertices()
        .iter()
        .map(|&v| positions[v as usize])
        .collect()
}

/// For each output vertex, the section of the straight centerline (`n`
/// points, evenly spaced) nearest its arc length, caps clamped to the ends.
pub(super) fn straight_sections(slit: &Slit, n: usize) -> Vec<usize> {
    let (_, length) = slit.axis_span();
    let last = n.saturating_sub(1);
    let spacing = length / last.max(1) as f64;
    let coords = slit.coordinates();
    slit.source_vertices()
        .iter()
        .map(|&v| {
            let s = coords[v as usize].s / spacing;
            if s.is_finite() {
                (s.round().max(0.0) as usize).min(last)
            } else {
                0
            }
        })
        .collect()
}

pub(super) fn section_radii(rig: &Rig, positions: &[Point3<f64>]) -> Vec<f64> {
    let centres = &rig.skeleton.centerline;
    let index = crate::mesh::spatial::PointIndex::new(centres);
    let mut radii = vec![0.0f64; centres.len()];
    for p in positions {
        if let Some((i, d)) = index.nearest(p) {
            radii[i] = radii[i].max(d);
        }
    }
    radii
}
