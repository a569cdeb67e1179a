//! `cogstereo entities`: the entities of a knowledge base and their nodes.

use crate::output;
use cogstereo_store::report::EntitySummary;
use cogstereo_store::KnowledgeBase;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file).
    #[arg(long)]
    kb: PathBuf,
    /// Print one JSON line per entity instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let entities = KnowledgeBase::open_read_only(&args.kb)?.entities()?;
    if !args.json && entities.is_empty() {
        println!("{}: no entities", args.kb.display());
    }
    for e in &entities {
        let summary = EntitySummary::of(e);
        if args.json {
            output::json_line(&summary)?;
        } else {
            println!("{}", summary.text());
            for n in &summary.nodes {
                println!("  {}", n.text());
            }
        }
    }
    Ok(())
}
