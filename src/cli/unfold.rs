//! `tubemorph unfold MESH --out OUT.(obj|ply|glb) [--opening F]
//! [--slit-angle DEG | --slit least-curvature] [--index-map MAP.json]
//! [--report R.json] [--render IMG.png]`: straighten a tube onto a line,
//! slit it open along one longitudinal line and unroll it toward a
//! half-cylinder (paper §6.4). The only command whose output has more
//! vertices than its input: the vertices on the slit are duplicated, after
//! the input's own, and `--index-map` says which is which.

use super::report::{
    check_outputs, load_with_warnings, warn_sections, write_report, SkeletonOpts, SkeletonPart,
};
use super::EXIT_REFUSED;
use anyhow::{bail, Context};
use nalgebra::Point3;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::{self, Threads};
use tubemorph::mesh::Surface;
use tubemorph::output::write_surface;
use tubemorph::render::{self, framing, Camera, ColorMode, RenderSettings};
use tubemorph::report::{timings, SlitFacts};
use tubemorph::sandbox::Sandbox;
use tubemorph::unfold::{unfold_positions, Slit, SlitChoice};
use tubemorph::util::timing::ms;

/// How to choose the slit line when no angle is given.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlitArg {
    /// The longitudinal line that crosses the least mean curvature (avoids folds).
    LeastCurvature,
}

/// `--report`: the mesh and the skeleton, the slit and how the opened wall
/// lies on its half-cylinder, the new self-intersections, the timings.
#[derive(serde::Serialize)]
struct UnfoldReport {
    #[serde(flatten)]
    base: SkeletonPart,
    crossing_ranges: Vec<(f64, f64)>,
    #[serde(flatten)]
    slit: SlitFacts,
    opening: f64,
    half_cylinder_radius: f64,
    wall_relief: WallRelief,
    axis: AxisFacts,
    half_cylinder_deviation: Deviation,
    new_self_intersecting_faces: usize,
    new_self_intersecting_slit_faces: usize,
    straightened_new_self_intersecting_faces: usize,
    folding_allowed: bool,
    flagged: bool,
    timings_ms: Map<String, Value>,
}

/// The straight axis the tube was unrolled about.
#[derive(serde::Serialize)]
struct AxisFacts {
    origin: [f64; 3],
    direction: [f64; 3],
    length: f64,
}

#[derive(clap::Args, Debug)]
pub struct UnfoldArgs {
    /// The tube mesh (.obj, .ply, .stl, .off, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output mesh (.obj, .ply, .glb, .stl, .off): the input's vertices in order, then the slit's duplicates.
    #[arg(long)]
    pub out: PathBuf,
    /// Opening, 0 (the straightened tube) to 1 (a half-cylinder).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub opening: f64,
    /// Slit angle in degrees, in the first cross section's frame (from u toward v).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "slit")]
    pub slit_angle: Option<f64>,
    /// Choose the slit line automatically [default: least-curvature].
    #[arg(long, value_enum)]
    pub slit: Option<SlitArg>,
    /// Write the index map (original vertex → output vertices) as JSON here.
    #[arg(long)]
    pub index_map: Option<PathBuf>,
    /// Write a JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Render the opened surface seen from the inside, mean-curvature colours, to this PNG.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Width of the render in pixels (the height follows the sheet's shape).
    #[arg(long, default_value_t = 2400)]
    pub render_width: u32,
    /// Write the result even when the straightening or the opening makes faces cross (flagged in the report).
    #[arg(long)]
    pub allow_folding: bool,
    #[command(flatten)]
    pub skeleton: SkeletonOpts,
}

pub fn run(args: &UnfoldArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let t_all = Instant::now();
    if !(args.opening.is_finite() && (0.0..=1.0).contains(&args.opening)) {
        bail!(
            "--opening must be a number from 0 to 1, got {}",
            args.opening
        );
    }
    let choice = match args.slit_angle {
        Some(d) if !d.is_finite() => {
            bail!("--slit-angle must be a finite number of degrees, got {d}")
        }
        Some(d) => SlitChoice::Degrees(d),
        None => SlitChoice::LeastCurvature,
    };
    if let Some(path) = &args.render {
        let ext = path.extension().and_then(|e| e.to_str());
        if !ext.is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            bail!(
                "{}: --render writes PNG (expected a .png file)",
                path.display()
            );
        }
        if !(64..=16384).contains(&args.render_width) {
            bail!(
                "--render-width must be 64..=16384 pixels, got {}",
                args.render_width
            );
        }
    }
    let mut stages: Vec<(String, f64)> = Vec::new();
    let settings = RigSettings {
        skeleton: args.skeleton.settings(sandbox)?,
        ..Default::default()
    };
    let t = Instant::now();
    let (loaded, mesh_report, weld) =
        load_with_warnings(&args.mesh, args.skeleton.weld_tolerance, sandbox)?;
    stages.push(("load".into(), ms(t)));
    check_outputs(
        sandbox,
        &[
            ("--out", Some(&args.out)),
            ("--index-map", args.index_map.as_deref()),
            ("--report", args.report.as_deref()),
            ("--render", args.render.as_deref()),
        ],
    )?;
    let t = Instant::now();
    let rig = Rig::from_weld(weld, &settings, t)
        .with_context(|| format!("building the rig of {}", args.mesh.display()))?;
    warn_sections(&args.mesh, &rig.skeleton);
    stages.push(("rig".into(), ms(t)));
    let line = tubemorph::curve::target::ResolvedTarget::Line;
    let t = Instant::now();
    let mut straight = rig.deform(&line, &|_| 0.0, 1.0)?;
    stages.push(("straighten".into(), ms(t)));
    let t = Instant::now();
    rig.audit(&mut straight, Threads::All);
    stages.push(("straighten_audit".into(), ms(t)));
    if straight.safety.refused() && !args.allow_folding {
        super::flush_notes();
        eprintln!(
            "tubemorph: refused: {}: straightening: {}; nothing written (use --allow-folding to write it anyway)",
            args.mesh.display(),
            straight.safety.describe()
        );
        return Ok(ExitCode::from(EXIT_REFUSED));
    }
    let t = Instant::now();
    let slit = Slit::from_deformed(&straight, rig.triangles(), choice)
        .with_context(|| format!("slitting {}", args.mesh.display()))?;
    stages.push(("slit".into(), ms(t)));
    let t = Instant::now();
    let unfolded = unfold_positions(&slit, args.opening);
    stages.push(("unfold".into(), ms(t)));

    let t = Instant::now();
    let rest_flags = intersect::self_intersecting_faces(loaded.mesh.positions(), rig.triangles());
    let straight_flags = intersect::self_intersecting_faces(&straight.positions, rig.triangles());
    let straightening_new = straight_flags
        .iter()
        .zip(&rest_flags)
        .filter(|(&s, &r)| s && !r)
        .count();
    let (new_off_slit, new_on_slit) = slit.new_self_intersecting_faces(&straight_flags, &unfolded);
    stages.push(("self_intersection_audit".into(), ms(t)));

    let opening_folds = new_off_slit + new_on_slit > 0;
    let flagged = opening_folds || straight.safety.refused();
    if opening_folds && !args.allow_folding {
        super::flush_notes();
        eprintln!(
            "tubemorph: refused: {}: opening to {} makes {} faces cross that do not cross in the straightened tube ({} of them on the slit); nothing written (use --allow-folding to write it anyway)",
            args.mesh.display(),
            args.opening,
            new_off_slit + new_on_slit,
            new_on_slit
        );
        return Ok(ExitCode::from(EXIT_REFUSED));
    }
    let t = Instant::now();
    let surface = slit.surface(&loaded.attributes);
    if args.render.is_some() {
        // The render's height follows the sheet: check its size before writing anything.
        let (_, height) = inside_camera(&slit, &unfolded, args.render_width);
        tubemorph::limits::check_image(args.render_width, height, 4)
            .map_err(|e| anyhow::anyhow!("--render: {e}"))?;
    }
    write_surface(&args.out, &surface, &unfolded)?;
    if let Some(path) = &args.index_map {
        write_index_map(path, &slit)?;
    }
    stages.push(("write".into(), ms(t)));

    if let Some(path) = &args.render {
        let t = Instant::now();
        render_inside(path, &slit, &surface, &unfolded, args.render_width)
            .with_context(|| format!("rendering {}", path.display()))?;
        stages.push(("render".into(), ms(t)));
    }

    if let Some(path) = &args.report {
        let relief = slit.relief();
        let (wall_relief, deviation) = wall_deviation(&slit, &unfolded, args.opening, &relief);
        let (origin, length) = slit.axis_span();
        stages.push(("total".into(), ms(t_all)));
        let report = UnfoldReport {
            base: SkeletonPart::of(&mesh_report, &rig.skeleton),
            crossing_ranges: rig.skeleton.stats.crossing_ranges.clone(),
            slit: SlitFacts::of(&slit, choice),
            opening: args.opening,
            half_cylinder_radius: slit.half_cylinder(args.opening).1,
            wall_relief,
            axis: AxisFacts {
                origin: origin.coords.into(),
                direction: slit.axis_direction().into(),
                length,
            },
            half_cylinder_deviation: deviation,
            new_self_intersecting_faces: new_off_slit,
            new_self_intersecting_slit_faces: new_on_slit,
            straightened_new_self_intersecting_faces: straightening_new,
            folding_allowed: args.allow_folding,
            flagged,
            timings_ms: timings(&stages),
        };
        write_report(path, &report)?;
    }
    super::flush_notes();
    eprintln!(
        "tubemorph: {}: slit at {:.1}°, {} vertices duplicated ({} in, {} out)",
        args.mesh.display(),
        slit.slit_angle_degrees(),
        slit.duplicated_vertices(),
        slit.input_vertex_count(),
        slit.output_vertex_count()
    );
    if flagged {
        eprintln!(
            "tubemorph: warning: written with --allow-folding although faces cross: {} from straightening, {} from opening",
            straightening_new,
            new_off_slit + new_on_slit
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Percentiles of |relief| on the wall's vertices, and how many.
#[derive(serde::Serialize)]
struct WallRelief {
    p50: f64,
    p95: f64,
    max: f64,
    vertices: usize,
}

/// How far the opened wall lies from its half-cylinder.
#[derive(serde::Serialize)]
struct Deviation {
    max_abs: f64,
    max_excess_over_relief: f64,
}

/// Percentiles of |relief| on the wall (the vertices whose relief the map
/// keeps exactly: full radial push, between the centerline's ends), and how far the wall lies from the half-cylinder:
/// `max_abs` of the distance, and `max_excess_over_relief` = max(distance − |relief|).
fn wall_deviation(
    slit: &Slit,
    unfolded: &[Point3<f64>],
    opening: f64,
    relief: &[f64],
) -> (WallRelief, Deviation) {
    let (c0, radius) = slit.half_cylinder(opening);
    let t = slit.axis_direction();
    let (_, length) = slit.axis_span();
    let coords = slit.coordinates();
    let push = slit.radial_push();
    let mut rel = Vec::new();
    let (mut max_dev, mut max_excess) = (0.0f64, f64::NEG_INFINITY);
    for (p, &v) in unfolded.iter().zip(slit.source_vertices()) {
        let v = v as usize;
        if push[v] < 1.0 || !(0.0..=length).contains(&coords[v].s) {
            continue;
        }
        let d = p - c0;
        let dev = ((d - t * d.dot(&t)).norm() - radius).abs();
        max_dev = max_dev.max(dev);
        max_excess = max_excess.max(dev - relief[v].abs());
        rel.push(relief[v].abs());
    }
    rel.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        rel.get(((rel.len().saturating_sub(1)) as f64 * q).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    (
        WallRelief {
            p50: pct(0.5),
            p95: pct(0.95),
            max: pct(1.0),
            vertices: rel.len(),
        },
        Deviation {
            max_abs: max_dev,
            max_excess_over_relief: if rel.is_empty() { 0.0 } else { max_excess },
        },
    )
}

/// The index map as JSON (see [`tubemorph::sequence::index_map_json`]).
fn write_index_map(path: &Path, slit: &Slit) -> anyhow::Result<()> {
    let text = serde_json::to_string(&tubemorph::sequence::index_map_json(slit))?;
    tubemorph::output::atomic::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing index map {}", path.display()))
}

/// Render the unfolded mesh looking along the slit's view direction (from
/// the inside of the half pipe), s to the right, orthographic, with
/// mean-curvature colours.
fn render_inside(
    path: &Path,
    slit: &Slit,
    surface: &Surface,
    positions: &[Point3<f64>],
    width: u32,
) -> anyhow::Result<()> {
    // The welded surface: no shading crease or colour seam at UV seams.
    let (positions, triangles) = surface.welded_view(positions);
    let positions = &positions[..];
    let camera_and_height = inside_camera(slit, positions, width);
    let (camera, height) = camera_and_height;
    let settings = RenderSettings {
        width,
        height,
        samples: 4,
        color_mode: ColorMode::MeanCurvature {
            range: Some(curvature_window(positions, triangles)),
        },
        two_sided: true,
        ..RenderSettings::default()
    };
    let image = render::render(positions, triangles, None, &[], &camera, &settings)?;
    tubemorph::output::image::write_png(path, &image)?;
    Ok(())
}

/// A mean-curvature colour range centred on the median (the half-cylinder's
/// own curvature) and as wide as the 90th percentile of |H − median| each
/// way: folds and valleys saturate to the two ends of the map instead of a
/// few sharp creases setting the range (CT colons have long tails).
fn curvature_window(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> (f32, f32) {
    let h: Vec<f64> = render::mean_curvature(positions, triangles)
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    if h.is_empty() {
        return (-1.0, 1.0);
    }
    let mut sorted = h.clone();
    let mid = sorted.len() / 2;
    let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut dev: Vec<f64> = h.iter().map(|x| (x - median).abs()).collect();
    let k = ((dev.len() - 1) as f64 * 0.9).round() as usize;
    let half = dev.select_nth_unstable_by(k, f64::total_cmp).1.max(1e-9);
    ((median - half) as f32, (median + half) as f32)
}

/// An orthographic camera looking along `slit.view_direction()` with the
/// axis to the right, framing `positions` with a 4 % margin, and the image
/// height for `width` pixels ([`framing::orthographic_along`]).
pub fn inside_camera(slit: &Slit, positions: &[Point3<f64>], width: u32) -> (Camera, u32) {
    framing::orthographic_along(
        positions,
        slit.axis_direction(),
        slit.across_direction(),
        slit.view_direction(),
        width,
    )
}
