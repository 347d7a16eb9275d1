//! `tubemorph merge DIR`: once every shard of a farm render (`render
//! --shard K/N --out DIR`) is done, write the single-file outputs — morph
//! GLB, PC2, USD stage, contact sheet, `report.json`, `report.html` — as a
//! full render would (`tubemorph::sequence::merge`).

use super::EXIT_REFUSED;
use std::path::PathBuf;
use std::process::ExitCode;
use tubemorph::sandbox::Sandbox;

#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// The render folder the shards wrote into.
    pub dir: PathBuf,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: &MergeArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    let s = tubemorph::sequence::merge::merge(&args.dir, sandbox)?;
    let ranges = tubemorph::output::report_html::ranges;
    if !s.flagged.is_empty() {
        super::say(&format!(
            "warning: {}: frames {} violate the relative curvature condition (written: folding allowed)",
            s.scene,
            ranges(&s.flagged)
        ));
    }
    if !s.refused.is_empty() {
        super::say(&format!(
            "refused: {}: frames {} would fold the surface; the shards did not write them, nor did merge write the single-file outputs",
            s.scene,
            ranges(&s.refused)
        ));
        return Ok(ExitCode::from(EXIT_REFUSED));
    }
    if !args.quiet {
        let names: Vec<String> = s
            .sequence_files
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        super::say(&format!(
            "{}: {} shards, {} frames merged into {}/ in {:.1} s ({}); report {}",
            s.scene,
            s.shards,
            s.frames,
            args.dir.display(),
            s.merge_ms / 1e3,
            if names.is_empty() {
                "no single-file outputs".to_owned()
            } else {
                names.join(", ")
            },
            s.report_path.display()
        ));
    }
    Ok(ExitCode::SUCCESS)
}
