//! `tubemorph deform MESH --target RON --out OUT.(obj|ply|glb) [--twist DEG]
//! [--stretch F] [--report R.json] [--allow-folding]`: the input's vertices
//! in the same order and the same faces, bent onto the target curve.

use super::report::{
    check_outputs, load_with_warnings, warn_sections, write_report, SkeletonOpts, SkeletonPart,
};
use super::EXIT_REFUSED;
use anyhow::Context;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use tubemorph::curve::Target;
use tubemorph::deform::fixed::FixingStats;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::Threads;
use tubemorph::mesh::Surface;
use tubemorph::output::write_surface;
use tubemorph::report::{timings, RccFacts, RigFacts};
use tubemorph::sandbox::Sandbox;
use tubemorph::util::timing::ms;

#[derive(clap::Args, Debug)]
pub struct DeformArgs {
    /// The tube mesh (.obj, .ply, .stl, .off, .gltf, .glb).
    pub mesh: PathBuf,
    /// Target curve as RON: 'Line()', 'Arc(radius: 4.0)', 'Helix(radius: 2.0, pitch: 3.0)',
    /// 'Sine(amplitude: 1.0, wavelength: 6.0)', 'Spline(points: [(0,0,0), ...])', 'Polyline(file: "c.txt")', 'Source',
    /// and the targets made of them, as in a scene: 'Geodesic(from: Source, to: Line(), t: 0.5)',
    /// 'Morph(from: Source, to: Helix(radius: 3.0, pitch: 4.0), amount: 0.5)',
    /// 'Path(through: [Source, Line(), Arc(radius: 4.0)], t: 1.5)'.
    #[arg(long)]
    pub target: String,
    /// Output mesh (.obj, .ply, .glb, .stl, .off).
    #[arg(long)]
    pub out: PathBuf,
    /// Total twist in degrees from the first to the last cross section, linear in arc length.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub twist: f64,
    /// Target length as a multiple of the source centerline length (1e-3 to 1e3).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub stretch: f64,
    /// Write a JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the output even when the target violates the relative curvature condition.
    #[arg(long)]
    pub allow_folding: bool,
    #[command(flatten)]
    pub skeleton: SkeletonOpts,
}

/// `--report`: the mesh, the skeleton and the rig, the deformation's
/// safety (its `crossing_ranges` are the surface audit's, not the
/// skeleton's), the arguments and the timings.
#[derive(serde::Serialize)]
struct DeformReport {
    #[serde(flatten)]
    base: SkeletonPart,
    #[serde(flatten)]
    rig: RigFacts,
    free_vertices: FixingStats,
    refused: bool,
    folding_allowed: bool,
    flagged: bool,
    refusal: Option<String>,
    crossing_ranges: Vec<(f64, f64)>,
    non_finite_vertices: usize,
    #[serde(flatten)]
    rcc: RccFacts,
    new_self_intersecting_faces: usize,
    target: String,
    twist_degrees: f64,
    stretch: f64,
    output_written: bool,
    timings_ms: Map<String, Value>,
}

pub fn run(args: &DeformArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let t_all = Instant::now();
    if !(args.twist.is_finite() && args.twist.abs() <= tubemorph::limits::MAX_TWIST_DEGREES) {
        anyhow::bail!(
            "--twist must be a finite number of degrees within ±{}, got {}",
            tubemorph::limits::MAX_TWIST_DEGREES,
            args.twist
        );
    }
    tubemorph::limits::check_stretch(args.stretch)
        .map_err(|e| anyhow::anyhow!("--stretch: {e}"))?;
    let target = Target::parse(&args.target).map_err(anyhow::Error::msg)?;
    let target = target
        .load_files_in(Path::new("."), sandbox)
        .map_err(anyhow::Error::msg)?;
    let settings = RigSettings {
        skeleton: args.skeleton.settings(sandbox)?,
        ..Default::default()
    };
    let t = Instant::now();
    let (mut loaded, mesh_report, weld) =
        load_with_warnings(&args.mesh, args.skeleton.weld_tolerance, sandbox)?;
    let load_ms = ms(t);
    check_outputs(
        sandbox,
        &[
            ("--out", Some(&args.out)),
            ("--report", args.report.as_deref()),
        ],
    )?;
    let t = Instant::now();
    let rig = Rig::from_weld(weld, &settings, t)
        .with_context(|| format!("building the rig of {}", args.mesh.display()))?;
    warn_sections(&args.mesh, &rig.skeleton);
    let rig_ms = ms(t);
    let twist_rad = args.twist.to_radians();
    let twist = move |a: f64| twist_rad * a;
    let t = Instant::now();
    let mut frame = rig.deform(&target, &twist, args.stretch)?;
    let frame_ms = ms(t);
    let t = Instant::now();
    rig.audit(&mut frame, Threads::All);
    let audit_ms = ms(t);
    let new_intersections = frame.safety.new_crossing_faces.unwrap_or(0);
    let refused = frame.safety.refused();
    if frame.safety.non_finite_vertices > 0 {
        // Never written, even with --allow-folding: no file format holds it.
        anyhow::bail!(
            "{}: the deformation gave {} non-finite positions; nothing written",
            args.mesh.display(),
            frame.safety.non_finite_vertices
        );
    }
    let mut write_ms = 0.0;
    if !refused || args.allow_folding {
        let t = Instant::now();
        let surface = Surface::welded(rig.weld(), std::mem::take(&mut loaded.attributes));
        write_surface(&args.out, &surface, &frame.positions)?;
        write_ms = ms(t);
    }
    if let Some(path) = &args.report {
        let mut stages = vec![("load".to_string(), load_ms)];
        stages.extend(
            rig.stats
                .timings_ms
                .iter()
                .filter(|(k, _)| k != "total")
                .cloned(),
        );
        stages.push(("rig".into(), rig_ms));
        stages.push(("frame".into(), frame_ms));
        stages.push(("self_intersection_audit".into(), audit_ms));
        stages.push(("write".into(), write_ms));
        stages.push(("total".into(), ms(t_all)));
        let report = DeformReport {
            base: SkeletonPart::of(&mesh_report, &rig.skeleton),
            rig: RigFacts::of(&rig.stats),
            free_vertices: rig.stats.free_vertices,
            refused: refused && !args.allow_folding,
            folding_allowed: args.allow_folding,
            // Written although it folds (--allow-folding): flagged.
            flagged: refused && args.allow_folding,
            refusal: refused.then(|| frame.safety.describe()),
            crossing_ranges: frame.safety.crossing_ranges.clone(),
            non_finite_vertices: frame.safety.non_finite_vertices,
            rcc: RccFacts::of(&frame.safety),
            new_self_intersecting_faces: new_intersections,
            target: args.target.clone(),
            twist_degrees: args.twist,
            stretch: args.stretch,
            output_written: !refused || args.allow_folding,
            timings_ms: timings(&stages),
        };
        write_report(path, &report)?;
    }
    super::flush_notes();
    if refused {
        let line = format!("{}: {}", args.mesh.display(), frame.safety.describe());
        if args.allow_folding {
            eprintln!("tubemorph: warning: {line} (written anyway: --allow-folding)");
        } else {
            eprintln!("tubemorph: refused: {line}; nothing written (use --allow-folding to write it anyway)");
            return Ok(ExitCode::from(EXIT_REFUSED));
        }
    }
    Ok(ExitCode::SUCCESS)
}
