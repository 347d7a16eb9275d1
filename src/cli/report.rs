//! Shared pieces of the `skeleton` and `deform` commands: loading the mesh
//! with its warnings, the skeleton options, and the JSON report.

use anyhow::Context;
use nalgebra::Point3;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use tubemorph::curve::target::read_polyline_file_in;
use tubemorph::mesh::{analyze_welded, load_mesh_in, LoadedMesh, MeshReport, Weld};
use tubemorph::sandbox::Sandbox;
use tubemorph::skeleton::{Skeleton, SkeletonSettings};

/// Options that shape the skeleton, shared by `skeleton` and `deform`.
#[derive(clap::Args, Debug, Clone)]
pub struct SkeletonOpts {
    /// Number of centerline points / cross sections (default: from length and radius, 200..1000; at most 2000).
    #[arg(long)]
    pub sections: Option<usize>,
    /// The tube's two end points, `x,y,z:x,y,z` (default: found automatically).
    #[arg(long, value_parser = parse_ends)]
    pub ends: Option<EndsArg>,
    /// A centerline polyline file (`x y z` per line) to use instead of extracting one.
    #[arg(long)]
    pub centerline: Option<PathBuf>,
    /// Weld vertices closer than this fraction of the bounding-box diagonal
    /// (UV seams, duplicate positions); 0 welds exactly equal positions only.
    #[arg(long, default_value_t = tubemorph::mesh::weld::DEFAULT_WELD_TOLERANCE, allow_negative_numbers = true)]
    pub weld_tolerance: f64,
}

/// Two end points given on the command line.
#[derive(Clone, Debug)]
pub struct EndsArg(pub [Point3<f64>; 2]);

fn parse_point(s: &str) -> Result<Point3<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
            Ok(Point3::new(v[0], v[1], v[2]))
        }
        _ => Err(format!("'{s}' is not a point 'x,y,z'")),
    }
}

fn parse_ends(s: &str) -> Result<EndsArg, String> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 2 {
        return Err(format!("'{s}' is not two points 'x,y,z:x,y,z'"));
    }
    Ok(EndsArg([parse_point(parts[0])?, parse_point(parts[1])?]))
}

impl SkeletonOpts {
    /// The library settings, reading the centerline file if one is given.
    pub fn settings(&self, sandbox: &Sandbox) -> anyhow::Result<SkeletonSettings> {
        if let Some(n) = self.sections {
            if n < 3 {
                anyhow::bail!("--sections must be at least 3, got {n}");
            }
            tubemorph::limits::check_sections(n).map_err(|e| anyhow::anyhow!("--sections: {e}"))?;
        }
        let centerline = match &self.centerline {
            Some(p) => Some(read_polyline_file_in(p, sandbox).map_err(anyhow::Error::msg)?),
            None => None,
        };
        Ok(SkeletonSettings {
            sections: self.sections,
            ends: self.ends.as_ref().map(|e| e.0),
            centerline,
            max_iterations: None,
            weld_tolerance: Some(
                tubemorph::mesh::weld::check_tolerance(self.weld_tolerance)
                    .map_err(|e| anyhow::anyhow!("--weld-tolerance: {e}"))?,
            ),
        })
    }
}

/// Load a mesh (the files it names through `sandbox`), weld it with
/// `weld_tolerance` (relative to the diagonal), and queue the loader's notes
/// and the validator's warnings (on the welded surface) for stderr (printed
/// once the command gets past its checks, see [`super::note`]).
pub fn load_with_warnings(
    path: &Path,
    weld_tolerance: f64,
    sandbox: &Sandbox,
) -> anyhow::Result<(LoadedMesh, MeshReport, Weld)> {
    let loaded = load_mesh_in(path, sandbox)?;
    let weld = Weld::new(&loaded.mesh, weld_tolerance);
    let report = analyze_welded(&weld);
    let name = tubemorph::util::text::printable(&path.display().to_string());
    for note in &loaded.notes {
        super::note(&format!("{name}: {note}"));
    }
    if weld.welded_vertices() > 0 {
        super::note(&format!(
            "{name}: welded {} of {} vertices into others (UV seams, repeated positions; tolerance {:e} of the diagonal): {} surface vertices; the output keeps all {}",
            weld.welded_vertices(),
            weld.input.positions().len(),
            weld.tolerance,
            weld.mesh.positions().len(),
            weld.input.positions().len()
        ));
    }
    if report.component_sizes.len() > 1 {
        super::note(&format!(
            "{name}: {} connected components; the largest ({} vertices) is the tube, the other {} vertices follow their nearest cross section rigidly",
            report.component_sizes.len(),
            report.component_sizes[0],
            report.component_sizes[1..].iter().sum::<usize>()
        ));
    }
    if report.non_manifold_edges > 0 {
        super::note(&format!(
            "{name}: {} non-manifold edges",
            report.non_manifold_edges
        ));
    }
    if report.degenerate_faces > 0 {
        super::note(&format!(
            "{name}: {} degenerate faces",
            report.degenerate_faces
        ));
    }
    if report.duplicate_faces > 0 {
        super::note(&format!(
            "{name}: {} duplicated faces (left out of the surface's topology, kept in the output)",
            report.duplicate_faces
        ));
    }
    Ok((loaded, report, weld))
}

/// The report keys shared by `skeleton` and `deform`.
pub fn skeleton_report(mesh: &MeshReport, skeleton: &Skeleton) -> Map<String, Value> {
    let s = &skeleton.stats;
    let mut m = Map::new();
    m.insert("vertices".into(), json!(mesh.vertices));
    m.insert("faces".into(), json!(mesh.faces));
    m.insert("components".into(), json!(mesh.component_sizes.len()));
    m.insert("component_sizes".into(), json!(mesh.component_sizes));
    m.insert("boundary_loops".into(), json!(mesh.boundary_loops));
    m.insert("non_manifold_edges".into(), json!(mesh.non_manifold_edges));
    m.insert("degenerate_faces".into(), json!(mesh.degenerate_faces));
    m.insert("duplicate_faces".into(), json!(mesh.duplicate_faces));
    m.insert("welded_vertices".into(), json!(mesh.welded_vertices));
    m.insert("weld_tolerance".into(), json!(mesh.weld_tolerance));
    m.insert("sections".into(), json!(skeleton.sections.len()));
    m.insert(
        "violating_sections_before".into(),
        json!(s.violating_sections_before),
    );
    m.insert(
        "violating_sections_after".into(),
        json!(s.violating_sections_after),
    );
    m.insert("smoothing_iterations".into(), json!(s.smoothing_iterations));
    m.insert(
        "interpolated_sections".into(),
        json!(s.interpolated_sections),
    );
    m.insert(
        "intersecting_neighbour_pairs".into(),
        json!(s.intersecting_neighbour_pairs),
    );
    m.insert(
        "crossing_section_pairs".into(),
        json!(s.crossing_section_pairs),
    );
    m.insert("crossing_ranges".into(), json!(s.crossing_ranges));
    m.insert("recentre_iterations".into(), json!(s.recentre_iterations));
    m.insert("empty_sections".into(), json!(s.empty_sections));
    m.insert("missing_sections".into(), json!(s.missing_sections));
    m.insert("recovered_sections".into(), json!(s.recovered_sections));
    m.insert("open_ends".into(), json!(s.open_ends));
    m.insert("centerline_length".into(), json!(skeleton.length()));
    m.insert("section_spacing".into(), json!(skeleton.spacing));
    m.insert("typical_radius".into(), json!(s.typical_radius));
    m
}

/// Warn about the sections the skeleton's verdict let pass (near the ends,
/// or too few to fail it): they fix no vertices.
pub fn warn_sections(path: &Path, skeleton: &Skeleton) {
    let s = &skeleton.stats;
    if s.empty_sections + s.missing_sections > 0 {
        super::note(&format!(
            "{}: warning: {} of {} cross sections cut no closed loop and {} miss the surface around the centerline (near an oblique open end, or where the centerline leaves the tube); they fix no vertices",
            path.display(),
            s.empty_sections,
            skeleton.sections.len(),
            s.missing_sections
        ));
    }
}

/// Timings as a JSON object, one entry per stage (later entries with the same name win).
pub fn timings(stages: &[(String, f64)]) -> Value {
    let mut m = Map::new();
    for (k, v) in stages {
        m.insert(k.clone(), json!((v * 1000.0).round() / 1000.0));
    }
    Value::Object(m)
}

/// Refuse to run when an output would overwrite one of the files read so
/// far (by identity) or another output, or is not a regular file.
pub fn check_outputs(sandbox: &Sandbox, outputs: &[(&str, Option<&Path>)]) -> anyhow::Result<()> {
    let outputs: Vec<(&str, &Path)> = outputs
        .iter()
        .filter_map(|(l, p)| p.map(|p| (*l, p)))
        .collect();
    tubemorph::output::atomic::check_outputs(&sandbox.files_read(), &outputs)
        .map_err(anyhow::Error::msg)
}

/// Write a JSON report atomically.
pub fn write_report(path: &Path, report: &Value) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(report)?;
    tubemorph::output::atomic::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing report {}", path.display()))
}
