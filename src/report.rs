//! The JSON report model, shared by the command line (`skeleton`, `deform`,
//! `unfold` with `--report`) and `sequence` (`report.json`): the mesh, the
//! skeleton, the rig, the slit and one deformation's safety → typed serde
//! records, each built from its stage's own statistics, that the reports
//! flatten or nest. A report is serialized through [`serde_json::Value`],
//! whose objects keep their keys sorted, so the field order here does not
//! change the text.

use crate::deform::safety::Safety;
use crate::deform::RigStats;
use crate::mesh::MeshReport;
use crate::skeleton::Skeleton;
use crate::unfold::{Slit, SlitChoice};
use serde::Serialize;
use serde_json::{Map, Value};

/// The input mesh as the validator saw it (on the welded surface).
#[derive(Clone, Debug, Serialize)]
pub struct MeshFacts {
    pub vertices: usize,
    pub faces: usize,
    pub components: usize,
    pub component_sizes: Vec<usize>,
    pub boundary_loops: usize,
    pub non_manifold_edges: usize,
    pub degenerate_faces: usize,
    pub duplicate_faces: usize,
    pub welded_vertices: usize,
    pub weld_tolerance: f64,
}

impl MeshFacts {
    pub fn of(mesh: &MeshReport) -> MeshFacts {
        MeshFacts {
            vertices: mesh.vertices,
            faces: mesh.faces,
            components: mesh.component_sizes.len(),
            component_sizes: mesh.component_sizes.clone(),
            boundary_loops: mesh.boundary_loops,
            non_manifold_edges: mesh.non_manifold_edges,
            degenerate_faces: mesh.degenerate_faces,
            duplicate_faces: mesh.duplicate_faces,
            welded_vertices: mesh.welded_vertices,
            weld_tolerance: mesh.weld_tolerance,
        }
    }
}

/// The skeleton's size, its RCC smoothing and its empty sections: what
/// every report says about it (`report.json` nests it as `skeleton`).
#[derive(Clone, Debug, Serialize)]
pub struct SkeletonFacts {
    pub sections: usize,
    pub centerline_length: f64,
    pub violating_sections_before: usize,
    pub violating_sections_after: usize,
    pub smoothing_iterations: usize,
    pub interpolated_sections: usize,
    pub typical_radius: f64,
    pub empty_sections: usize,
    pub missing_sections: usize,
}

impl SkeletonFacts {
    pub fn of(skeleton: &Skeleton) -> SkeletonFacts {
        let s = &skeleton.stats;
        SkeletonFacts {
            sections: skeleton.sections.len(),
            centerline_length: skeleton.length(),
            violating_sections_before: s.violating_sections_before,
            violating_sections_after: s.violating_sections_after,
            smoothing_iterations: s.smoothing_iterations,
            interpolated_sections: s.interpolated_sections,
            typical_radius: s.typical_radius,
            empty_sections: s.empty_sections,
            missing_sections: s.missing_sections,
        }
    }
}

/// [`SkeletonFacts`] and the extraction's details, as the command line's
/// reports give them (flat). The skeleton's `crossing_ranges` are left to
/// the report: `deform` reports the deformation's there instead.
#[derive(Clone, Debug, Serialize)]
pub struct SkeletonDetails {
    #[serde(flatten)]
    pub facts: SkeletonFacts,
    pub intersecting_neighbour_pairs: usize,
    pub crossing_section_pairs: usize,
    pub recentre_iterations: usize,
    pub recovered_sections: usize,
    pub open_ends: usize,
    pub section_spacing: f64,
}

impl SkeletonDetails {
    pub fn of(skeleton: &Skeleton) -> SkeletonDetails {
        let s = &skeleton.stats;
        SkeletonDetails {
            facts: SkeletonFacts::of(skeleton),
            intersecting_neighbour_pairs: s.intersecting_neighbour_pairs,
            crossing_section_pairs: s.crossing_section_pairs,
            recentre_iterations: s.recentre_iterations,
            recovered_sections: s.recovered_sections,
            open_ends: s.open_ends,
            section_spacing: skeleton.spacing,
        }
    }
}

/// The rig's fixed set and regions.
#[derive(Clone, Debug, Serialize)]
pub struct RigFacts {
    pub fixed_vertices: usize,
    pub regions: usize,
    pub largest_region: usize,
    pub rigid_vertices: usize,
    pub epsilon: f64,
}

impl RigFacts {
    pub fn of(rig: &RigStats) -> RigFacts {
        RigFacts {
            fixed_vertices: rig.fixed_vertices,
            regions: rig.regions,
            largest_region: rig.largest_region,
            rigid_vertices: rig.rigid_vertices,
            epsilon: rig.epsilon,
        }
    }
}

/// The slit of an unfolding: its cut and the directions it opens along.
#[derive(Clone, Debug, Serialize)]
pub struct SlitFacts {
    pub vertices_in: usize,
    pub vertices_out: usize,
    pub duplicated_vertices: usize,
    pub slit_faces: usize,
    /// `"angle"` (given) or `"least-curvature"` (chosen).
    pub slit_choice: &'static str,
    /// Rounded to 10⁻³ degree.
    pub slit_angle_degrees: f64,
    pub mean_radius: f64,
    pub view_direction: [f64; 3],
    pub across_direction: [f64; 3],
}

impl SlitFacts {
    pub fn of(slit: &Slit, choice: SlitChoice) -> SlitFacts {
        SlitFacts {
            vertices_in: slit.input_vertex_count(),
            vertices_out: slit.output_vertex_count(),
            duplicated_vertices: slit.duplicated_vertices(),
            slit_faces: slit.slit_faces().iter().filter(|&&f| f).count(),
            slit_choice: match choice {
                SlitChoice::Degrees(_) => "angle",
                SlitChoice::LeastCurvature => "least-curvature",
            },
            slit_angle_degrees: round3(slit.slit_angle_degrees()),
            mean_radius: slit.mean_radius(),
            view_direction: slit.view_direction().into(),
            across_direction: slit.across_direction().into(),
        }
    }
}

/// The relative curvature condition of one deformation (a frame, or
/// `tubemorph deform`'s one).
#[derive(Clone, Debug, Serialize)]
pub struct RccFacts {
    pub worst_rcc: f64,
    pub worst_rcc_at: f64,
    pub violating_ranges: Vec<(f64, f64)>,
}

impl RccFacts {
    pub fn of(safety: &Safety) -> RccFacts {
        RccFacts {
            worst_rcc: safety.worst_rcc,
            worst_rcc_at: safety.worst_at,
            violating_ranges: safety.violating_ranges.clone(),
        }
    }
}

/// `x` rounded to 10⁻³.
pub fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// Timings in milliseconds as a JSON object, one entry per stage, each
/// rounded to 10⁻³ ms (later entries with the same name win).
pub fn timings(stages: &[(String, f64)]) -> Map<String, Value> {
    let mut m = Map::new();
    for (k, v) in stages {
        m.insert(k.clone(), Value::from(round3(*v)));
    }
    m
}

/// A report record as JSON.
///
/// # Panics
/// Never for the records here (plain numbers, strings and lists).
pub fn to_json<T: Serialize>(record: &T) -> Value {
    serde_json::to_value(record).expect("a report record is plain JSON")
}
