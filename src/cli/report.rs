//! Shared pieces of the `skeleton`, `deform` and `unfold` commands: loading
//! the mesh with its warnings, the skeleton options, and the JSON report's
//! common part (the mesh and the skeleton, from [`tubemorph::report`]).

use anyhow::Context;
use nalgebra::Point3;
use std::path::{Path, PathBuf};
use tubemorph::curve::target::read_polyline_file_in;
use tubemorph::mesh::{analyze_welded, load_mesh_in, LoadedMesh, MeshReport, Weld};
use tubemorph::report::{MeshFacts, SkeletonDetails};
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

/// The report keys shared by `skeleton`, `deform` and `unfold`: the mesh
/// and the skeleton, flat ([`tubemorph::report`]'s records).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SkeletonPart {
    #[serde(flatten)]
    pub mesh: MeshFacts,
    #[serde(flatten)]
    pub skeleton: SkeletonDetails,
}

impl SkeletonPart {
    pub fn of(mesh: &MeshReport, skeleton: &Skeleton) -> SkeletonPart {
        SkeletonPart {
            mesh: MeshFacts::of(mesh),
            skeleton: SkeletonDetails::of(skeleton),
        }
    }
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

/// Write a JSON report atomically (through [`serde_json::Value`], keys sorted).
pub fn write_report<T: serde::Serialize>(path: &Path, report: &T) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(&tubemorph::report::to_json(report))?;
    tubemorph::output::atomic::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing report {}", path.display()))
}
