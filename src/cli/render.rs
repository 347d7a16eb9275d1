//! `tubemorph render SCENE.ron [--out DIR] [--frames A..B] [--no-images]
//! [--quiet] [--allow-folding]` and the built-in demo (`tubemorph` with no
//! arguments renders `scenes/demo.ron`, embedded in the binary, into
//! `out/demo/`). The frame loop and the file layout are in
//! `tubemorph::sequence`.

use super::skeleton::skeleton_polylines;
use super::EXIT_REFUSED;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tubemorph::output::atomic::write_atomic;
use tubemorph::output::gltf::skeleton_glb_bytes;
use tubemorph::output::lock::FolderLock;
use tubemorph::sandbox::Sandbox;
use tubemorph::scene::{default_out_dir, Scene};
use tubemorph::sequence::{self, RenderOptions};

/// The demo scene, rendered by `tubemorph` with no arguments.
pub const DEMO_SCENE: &str = include_str!("../../scenes/demo.ron");

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file (.ron); mesh and curve files in it are relative to it.
    pub scene: PathBuf,
    /// Output folder (default: out/<scene name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Render only frames A..B (1-based, inclusive) with the full sequence's
    /// numbering and bytes, e.g. `--frames 10..20`; single-file outputs
    /// (morph GLB, PC2, contact sheet, report.json) are written by full renders only.
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<FrameRange>,
    /// Skip the renders (EXR, PNG, contact sheet).
    #[arg(long)]
    pub no_images: bool,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    /// Write frames that would fold the surface instead of refusing them.
    #[arg(long)]
    pub allow_folding: bool,
}

/// A `--frames` range.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameRange(pub RangeInclusive<usize>);

fn parse_range(s: &str) -> Result<FrameRange, String> {
    let bad = || format!("'{s}' is not a frame range A..B (1-based, inclusive), e.g. 10..20");
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (a, b.strip_prefix('=').unwrap_or(b)),
        None => (s, s),
    };
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = b.trim().parse().map_err(|_| bad())?;
    if a == 0 || b < a {
        return Err(bad());
    }
    Ok(FrameRange(a..=b))
}

pub fn run(args: &RenderArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let mut scene = Scene::load_in(&args.scene, sandbox)?;
    scene.allow_folding |= args.allow_folding;
    let out = args.out.clone().unwrap_or_else(|| default_out_dir(&scene));
    render_scene(
        scene,
        &out,
        args.frames.as_ref().map(|r| r.0.clone()),
        !args.no_images,
        args.quiet,
    )
}

/// `tubemorph` with no arguments.
pub fn run_demo() -> anyhow::Result<ExitCode> {
    let scene = Scene::parse(DEMO_SCENE, Path::new("scenes/demo.ron"))
        .context("the built-in demo scene (a bug: please report it)")?;
    let out = default_out_dir(&scene);
    eprintln!(
        "tubemorph: rendering the built-in demo scene into {}/ (tubemorph --help for the commands)",
        out.display()
    );
    render_scene(scene, &out, None, true, false)
}

fn bar(quiet: bool, len: Option<u64>) -> ProgressBar {
    let target = if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    ProgressBar::with_draw_target(len, target)
}

/// Build the rig (spinner), write the skeleton, render the frames (bar), report.
fn render_scene(
    scene: Scene,
    out: &Path,
    range: Option<RangeInclusive<usize>>,
    images: bool,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let t_all = Instant::now();
    let name = scene.name.clone();
    let n = scene.frames;
    if let Some(r) = &range {
        if *r.end() > n {
            anyhow::bail!(
                "--frames {}..{}: the scene {} has frames 1..{n}",
                r.start(),
                r.end(),
                scene.path.display()
            );
        }
    }
    // One render per folder at a time; held until the last file is written.
    let _lock = FolderLock::acquire(out).with_context(|| format!("{}", out.display()))?;
    let spinner = bar(quiet, None);
    spinner.set_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("valid template"),
    );
    spinner.set_message(format!("{name}: loading the mesh and building the rig"));
    spinner.enable_steady_tick(Duration::from_millis(120));
    let prepared = sequence::prepare(scene)?;
    spinner.finish_and_clear();
    for note in &prepared.mesh_notes {
        super::note(&format!("{}: {note}", prepared.mesh_name));
    }
    if let (Some(slit), false) = (&prepared.slit, quiet) {
        eprintln!(
            "tubemorph: {name}: unfolding: slit at {:.1}°, {} vertices duplicated, so every frame has {} vertices ({} in); index map {}",
            slit.slit_angle_degrees(),
            slit.duplicated_vertices(),
            slit.output_vertex_count(),
            slit.input_vertex_count(),
            out.join(format!("{name}_index_map.json")).display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if prepared.scene.outputs.skeleton {
        let path = out.join(format!("{name}_skeleton.glb"));
        let mut inputs = prepared.scene.sandbox.files_read();
        inputs.extend(
            tubemorph::sandbox::FileId::of(&prepared.scene.path)
                .map(|id| (id, prepared.scene.path.clone())),
        );
        tubemorph::output::atomic::check_outputs(&inputs, &[("the skeleton", &path)])
            .map_err(anyhow::Error::msg)?;
        let bytes = skeleton_glb_bytes(
            &prepared.mesh.positions,
            &prepared.mesh.triangles,
            &skeleton_polylines(&prepared.rig.skeleton),
        );
        write_atomic(&path, &bytes).with_context(|| format!("writing {}", path.display()))?;
    }

    let count = range.as_ref().map_or(n, |r| r.end() - r.start() + 1);
    let pb = bar(quiet, Some(count as u64));
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_prefix(name.clone());
    let options = RenderOptions {
        out_dir: out.to_path_buf(),
        range,
        images,
    };
    let summary = prepared.render(&options, &mut |r| {
        pb.inc(1);
        if let Some(fold) = &r.fold {
            let what = if r.refused { "refused" } else { "warning" };
            pb.suspend(|| eprintln!("tubemorph: {what}: {name} frame {}: {fold}", r.frame));
        }
    })?;
    pb.finish_and_clear();
    super::flush_notes();

    let frames = summary.records.len();
    if !quiet {
        let secs = t_all.elapsed().as_secs_f64();
        eprintln!(
            "tubemorph: {name}: {frames} frames into {}/ in {secs:.1} s (rig {:.2} s, frames {:.1} frames/s); report {}",
            out.display(),
            prepared.rig_ms / 1e3,
            frames as f64 / (summary.frames_ms / 1e3).max(1e-9),
            summary.report_path.display()
        );
    }
    let crossing: Vec<usize> = summary
        .records
        .iter()
        .filter(|r| r.new_self_intersecting_faces.unwrap_or(0) > 0)
        .map(|r| r.frame)
        .collect();
    if !crossing.is_empty() {
        eprintln!(
            "tubemorph: warning: {name}: faces intersect that did not at rest in frames {}",
            tubemorph::output::report_html::ranges(&crossing)
        );
    }
    if !summary.flagged.is_empty() {
        eprintln!(
            "tubemorph: warning: {name}: frames {} violate the relative curvature condition (written: folding allowed)",
            tubemorph::output::report_html::ranges(&summary.flagged)
        );
    }
    if !summary.refused.is_empty() {
        eprintln!(
            "tubemorph: refused: {name}: frames {} would fold the surface; they were not written, nor were the single-file outputs (allow_folding: true in the scene, or --allow-folding, writes them anyway)",
            tubemorph::output::report_html::ranges(&summary.refused)
        );
        return Ok(ExitCode::from(EXIT_REFUSED));
    }
    Ok(ExitCode::SUCCESS)
}
