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
use tubemorph::sequence::{self, RenderOptions, Shard};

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
    #[arg(long, value_parser = parse_range, conflicts_with = "shard")]
    pub frames: Option<FrameRange>,
    /// Render shard K of N (a render farm): the K-th of N contiguous,
    /// near-equal frame blocks, plus a record in DIR/shards/ for
    /// `tubemorph merge DIR`, which writes the single-file outputs once
    /// every shard is done. `env` reads K and N from a Slurm array task
    /// (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or a Kubernetes
    /// Indexed Job (JOB_COMPLETION_INDEX, with --shards N).
    #[arg(long, value_name = "K/N|env")]
    pub shard: Option<String>,
    /// The shard count for `--shard env` with JOB_COMPLETION_INDEX (a
    /// Kubernetes Indexed Job's completions); checked against a Slurm array's.
    #[arg(long, value_name = "N", requires = "shard")]
    pub shards: Option<usize>,
    /// Load the rig from FILE when it holds this mesh's rig with these
    /// settings (built by `tubemorph rig` or an earlier render); else build
    /// it and write FILE. A stale or damaged cache is rebuilt with a note.
    #[arg(long, value_name = "FILE")]
    pub rig_cache: Option<PathBuf>,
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
    let shard = match args.shard.as_deref() {
        None => {
            if args.shards.is_some() {
                anyhow::bail!("--shards N goes with --shard env");
            }
            None
        }
        Some("env") => Some(
            Shard::from_env(&|k| std::env::var(k).ok(), args.shards).map_err(|e| {
                let hint = if args.shards.is_none()
                    && std::env::var_os("JOB_COMPLETION_INDEX").is_some()
                {
                    " (give it as --shards N)"
                } else {
                    ""
                };
                anyhow::anyhow!("--shard env: {e}{hint}")
            })?,
        ),
        Some(s) => {
            if args.shards.is_some() {
                anyhow::bail!("--shards N goes with --shard env, not --shard {s}");
            }
            Some(Shard::parse(s).map_err(|e| anyhow::anyhow!("--shard: {e}"))?)
        }
    };
    let mut scene = Scene::load_in(&args.scene, sandbox)?;
    scene.allow_folding |= args.allow_folding;
    let out = args.out.clone().unwrap_or_else(|| default_out_dir(&scene));
    render_scene(
        scene,
        &out,
        Slice {
            range: args.frames.as_ref().map(|r| r.0.clone()),
            shard,
        },
        args.rig_cache.as_deref(),
        !args.no_images,
        args.quiet,
    )
}

/// Which frames a render writes: all, a `--frames` range or a `--shard`.
#[derive(Clone, Debug, Default)]
struct Slice {
    range: Option<RangeInclusive<usize>>,
    shard: Option<Shard>,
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
    render_scene(scene, &out, Slice::default(), None, true, false)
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
    slice: Slice,
    rig_cache: Option<&Path>,
    images: bool,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let t_all = Instant::now();
    if images {
        // A frame's image buffers are tens of MB, freed and asked for again every frame.
        tubemorph::util::memory::keep_freed_memory();
    }
    let name = scene.name.clone();
    let n = scene.frames;
    let Slice { range, shard } = slice;
    if let Some(s) = shard {
        s.frames(n)
            .map_err(|e| anyhow::anyhow!("--shard {s}: {e}"))?;
    }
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
    // One render per folder at a time (shards share it); held until the last file is written.
    let _lock = match shard {
        Some(_) => FolderLock::acquire_shared(out),
        None => FolderLock::acquire(out),
    }
    .with_context(|| format!("{}", out.display()))?;
    let spinner = bar(quiet, None);
    spinner.set_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("valid template"),
    );
    spinner.set_message(format!("{name}: loading the mesh and building the rig"));
    spinner.enable_steady_tick(Duration::from_millis(120));
    let prepared = sequence::prepare_with_cache(scene, rig_cache)?;
    spinner.finish_and_clear();
    if let Some(note) = prepared.rig_cache.as_ref().and_then(|c| c.note.as_ref()) {
        super::note(note);
    }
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
            prepared.mesh.positions(),
            prepared.mesh.triangles(),
            &skeleton_polylines(&prepared.rig.skeleton),
        );
        write_atomic(&path, &bytes).with_context(|| format!("writing {}", path.display()))?;
    }

    let count = match (&shard, &range) {
        (Some(s), _) => s.frames(n).map_or(n, |r| r.count()),
        (None, Some(r)) => r.end() - r.start() + 1,
        (None, None) => n,
    };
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
        shard,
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
            "tubemorph: {name}: {frames} frames into {}/ in {secs:.1} s ({} {:.2} s, frames {:.1} frames/s); {} {}",
            out.display(),
            if prepared.rig_cache.as_ref().is_some_and(|c| c.used) { "rig loaded from the cache in" } else { "rig" },
            prepared.rig_ms / 1e3,
            frames as f64 / (summary.frames_ms / 1e3).max(1e-9),
            if shard.is_some() { "shard record (tubemorph merge when every shard is done)" } else { "report" },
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
