#[derive(clap::Subcommand)]
pub enum KbCommand {
    /// Placeholder.
    List,
}

pub fn run(_cmd: KbCommand) -> anyhow::Result<()> {
    anyhow::bail!("'kb' is not implemented yet")
}
