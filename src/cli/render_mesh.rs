//! `tubemorph render-mesh`. PLACEHOLDER — implemented by the renderer work.
#[derive(clap::Args, Debug)]
pub struct RenderMeshArgs {
    pub mesh: std::path::PathBuf,
}
pub fn run(_args: &RenderMeshArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet implemented")
}
