#[derive(clap::Subcommand)]
pub enum EvalCommand {
    /// Placeholder.
    List,
}

pub fn run(_cmd: EvalCommand) -> anyhow::Result<()> {
    anyhow::bail!("'eval' is not implemented yet")
}
