//! `tubemorph rig SCENE.ron --out FILE`: build a scene's rig once and write
//! it as a rig cache (`tubemorph::deform::cache`), for `render --rig-cache
//! FILE` — every shard of a render farm then loads it instead of building it.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use tubemorph::sandbox::Sandbox;
use tubemorph::scene::Scene;

#[derive(clap::Args, Debug)]
pub struct RigArgs {
    /// The scene file (.ron) whose mesh and rig settings to build.
    pub scene: PathBuf,
    /// The rig cache to write (replaced if it holds a stale rig; a file
    /// that is not a rig cache is refused).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: &RigArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let scene = Scene::load_in(&args.scene, sandbox)?;
    let name = scene.name.clone();
    let (rig, rig_ms, cache) = tubemorph::sequence::rig_of(&scene, Some(&args.out))
        .with_context(|| format!("building the rig of {}", args.scene.display()))?;
    let cache = cache.expect("rig_of with a path reports the cache");
    if let Some(note) = &cache.note {
        super::note(note);
    }
    if !args.quiet {
        let size = std::fs::metadata(&args.out).map_or(0, |m| m.len());
        super::note(&if cache.used {
            format!(
                "{name}: {} already holds this rig (checked and loaded in {:.2} s)",
                args.out.display(),
                rig_ms / 1e3
            )
        } else {
            format!(
                "{name}: rig built in {:.2} s ({} sections, {} fixed vertices), written to {} ({}) in {:.2} s",
                rig_ms / 1e3,
                rig.skeleton.sections.len(),
                rig.stats.fixed_vertices,
                args.out.display(),
                tubemorph::limits::human_bytes(size.into()),
                cache.write_ms / 1e3
            )
        });
    }
    Ok(ExitCode::SUCCESS)
}
