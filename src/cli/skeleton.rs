//! `tubemorph skeleton MESH --out SKEL.glb [--sections N] [--report R.json]`:
//! the mesh, the centerline (line strip) and every cross section (line loop,
//! green when the RCC holds, orange when its plane was interpolated, red
//! when it still violates) in one glTF.

use super::report::{
    check_outputs, load_with_warnings, warn_sections, write_report, SkeletonOpts, SkeletonPart,
};
use anyhow::Context;
use serde_json::{Map, Value};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use tubemorph::output::gltf::{skeleton_glb_bytes, DebugPolyline};
use tubemorph::report::timings;
use tubemorph::sandbox::Sandbox;
use tubemorph::skeleton::{extract_skeleton_of_welded, Skeleton};
use tubemorph::util::timing::ms;

#[derive(clap::Args, Debug)]
pub struct SkeletonArgs {
    /// The tube mesh (.obj, .ply, .stl, .off, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output glTF binary (.glb).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub skeleton: SkeletonOpts,
    /// Write a JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `--report`: the mesh and the skeleton (with its crossing ranges) and the timings.
#[derive(serde::Serialize)]
struct SkeletonReport {
    #[serde(flatten)]
    base: SkeletonPart,
    crossing_ranges: Vec<(f64, f64)>,
    timings_ms: Map<String, Value>,
}

/// Colours of the debug polylines.
pub const CENTERLINE_COLOR: [f32; 3] = [1.0, 0.85, 0.1];
pub const OK_COLOR: [f32; 3] = [0.1, 0.8, 0.2];
pub const INTERPOLATED_COLOR: [f32; 3] = [1.0, 0.5, 0.0];
pub const VIOLATING_COLOR: [f32; 3] = [0.9, 0.05, 0.05];

/// The centerline and each section as debug polylines, in centerline order.
pub fn skeleton_polylines(skeleton: &Skeleton) -> Vec<DebugPolyline> {
    let mut lines = vec![DebugPolyline {
        points: skeleton.centerline.clone(),
        closed: false,
        color: CENTERLINE_COLOR,
        name: "centerline".into(),
    }];
    for (i, s) in skeleton.sections.iter().enumerate() {
        let color = if s.interpolated {
            INTERPOLATED_COLOR
        } else if s.rcc >= 1.0 {
            VIOLATING_COLOR
        } else {
            OK_COLOR
        };
        lines.push(DebugPolyline {
            points: s.loop_points.clone(),
            closed: true,
            color,
            name: format!("section_{i:04}"),
        });
    }
    lines
}

pub fn run(args: &SkeletonArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let t_all = Instant::now();
    let t = Instant::now();
    let settings = args.skeleton.settings(sandbox)?;
    let (loaded, mesh_report, weld) =
        load_with_warnings(&args.mesh, args.skeleton.weld_tolerance, sandbox)?;
    let load_ms = ms(t);
    check_outputs(
        sandbox,
        &[
            ("--out", Some(&args.out)),
            ("--report", args.report.as_deref()),
        ],
    )?;
    let skeleton = extract_skeleton_of_welded(&weld.mesh, &settings)
        .with_context(|| format!("extracting the skeleton of {}", args.mesh.display()))?
        .in_input_order(&weld);
    warn_sections(&args.mesh, &skeleton);
    let t = Instant::now();
    let bytes = skeleton_glb_bytes(
        loaded.mesh.positions(),
        loaded.mesh.triangles(),
        &skeleton_polylines(&skeleton),
    );
    tubemorph::output::atomic::write_atomic(&args.out, &bytes)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let write_ms = ms(t);
    if let Some(path) = &args.report {
        let mut stages = vec![("load".to_string(), load_ms)];
        stages.extend(
            skeleton
                .stats
                .timings_ms
                .iter()
                .filter(|(k, _)| k != "total")
                .cloned(),
        );
        stages.push((
            "skeleton".into(),
            skeleton
                .stats
                .timings_ms
                .iter()
                .find(|(k, _)| k == "total")
                .map_or(0.0, |x| x.1),
        ));
        stages.push(("write".into(), write_ms));
        stages.push(("total".into(), ms(t_all)));
        let report = SkeletonReport {
            base: SkeletonPart::of(&mesh_report, &skeleton),
            crossing_ranges: skeleton.stats.crossing_ranges.clone(),
            timings_ms: timings(&stages),
        };
        write_report(path, &report)?;
    }
    let s = &skeleton.stats;
    super::flush_notes();
    eprintln!(
        "tubemorph: {} sections over length {:.4}; violating before {}, after {}; {} smoothing iterations, {} interpolated",
        skeleton.sections.len(),
        skeleton.length(),
        s.violating_sections_before,
        s.violating_sections_after,
        s.smoothing_iterations,
        s.interpolated_sections
    );
    Ok(ExitCode::SUCCESS)
}
