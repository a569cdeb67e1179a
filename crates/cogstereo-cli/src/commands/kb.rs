//! `cogstereo kb`: inspect and edit a knowledge base (list, show, forget, rename, export, import,
//! merge, stats).

use crate::output;
use anyhow::{Context, Result};
use cogstereo_store::report::{EntitySummary, NodeSummary};
use cogstereo_store::{EntityInfo, ExistingFile, ImportReport, KnowledgeBase, SessionId, Timestamp};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

/// The options every `kb` subcommand takes.
#[derive(clap::Args)]
pub struct KbArgs {
    /// The knowledge base (SQLite file).
    #[arg(long)]
    pub kb: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Subcommand)]
pub enum KbCommand {
    /// One line per entity: its nodes, counter-examples and samples.
    List {
        #[command(flatten)]
        kb: KbArgs,
    },
    /// One entity in full: each node's centre, sigma and sample count, and each sample's provenance.
    Show {
        #[command(flatten)]
        kb: KbArgs,
        label: String,
    },
    /// Forget an entity with all its sessions, or with --session only one session (the undo of a
    /// bad learn; an entity left with no session goes too).
    Forget {
        #[command(flatten)]
        kb: KbArgs,
        /// The entity to forget.
        #[arg(required_unless_present = "session", conflicts_with = "session")]
        label: Option<String>,
        /// The session to forget (its id is in `kb show`).
        #[arg(long, value_name = "ID")]
        session: Option<i64>,
    },
    /// Rename an entity.
    Rename {
        #[command(flatten)]
        kb: KbArgs,
        old: String,
        new: String,
    },
    /// Replace an entity's notes.
    Note {
        #[command(flatten)]
        kb: KbArgs,
        label: String,
        notes: String,
    },
    /// Write the whole knowledge base as a versioned JSON document (`-` for standard output).
    Export {
        #[command(flatten)]
        kb: KbArgs,
        file: PathBuf,
        /// Replace FILE if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Add the entities and sessions of an export; the file is checked whole first, and sessions
    /// already present are skipped.
    Import {
        #[command(flatten)]
        kb: KbArgs,
        file: PathBuf,
    },
    /// Add the entities and sessions of another knowledge base file (read only).
    Merge {
        #[command(flatten)]
        kb: KbArgs,
        other: PathBuf,
    },
    /// Counts, feature configuration, presets and size.
    Stats {
        #[command(flatten)]
        kb: KbArgs,
    },
}

/// What `export FILE` means by standard output.
const STDOUT: &str = "-";

pub fn run(cmd: KbCommand) -> Result<()> {
    match cmd {
        KbCommand::List { kb } => {
            let store = KnowledgeBase::open_read_only(&kb.kb)?;
            let entities = store.entities()?;
            if kb.json {
                for e in &entities {
                    output::json_line(&EntitySummary::of(e))?;
                }
            } else if entities.is_empty() {
                println!("{}: no entities", kb.kb.display());
            } else {
                for e in &entities {
                    println!("{}", EntitySummary::of(e).text());
                }
            }
            Ok(())
        }
        KbCommand::Show { kb, label } => {
            let entity = KnowledgeBase::open_read_only(&kb.kb)?.entity(&label)?;
            if kb.json {
                output::json_line(&entity)
            } else {
                print_entity_in_full(&entity);
                Ok(())
            }
        }
        KbCommand::Forget { kb, label, session } => forget(&kb, label, session),
        KbCommand::Rename { kb, old, new } => {
            KnowledgeBase::open(&kb.kb)?.rename(&old, &new)?;
            report(&kb, &serde_json::json!({ "renamed": old, "to": new }), || {
                format!("renamed '{old}' to '{new}'")
            })
        }
        KbCommand::Note { kb, label, notes } => {
            KnowledgeBase::open(&kb.kb)?.set_notes(&label, &notes)?;
            report(&kb, &serde_json::json!({ "label": label, "notes": notes }), || {
                format!("notes of '{label}' set")
            })
        }
        KbCommand::Export { kb, file, force } => export(&kb, &file, force),
        KbCommand::Import { kb, file } => {
            let r = KnowledgeBase::open(&kb.kb)?.import_file(&file)?;
            report(&kb, &r, || import_text("imported", &file, &r))
        }
        KbCommand::Merge { kb, other } => {
            let r = KnowledgeBase::open(&kb.kb)?.merge(&other)?;
            report(&kb, &r, || import_text("merged", &other, &r))
        }
        KbCommand::Stats { kb } => {
            let s = KnowledgeBase::open_read_only(&kb.kb)?.stats()?;
            let when = |t: Option<Timestamp>| t.map_or("-".to_string(), |t| t.to_string());
            report(&kb, &s, || {
                format!(
                    "{}\n  schema version  {}\n  entities        {}\n  sessions        {} ({} counter-example(s))\n  samples         {}\n  features        {}\n  presets         {}\n  size            {} bytes\n  learnt          {} .. {}",
                    kb.kb.display(),
                    s.schema_version,
                    s.entities,
                    s.sessions,
                    s.negative_sessions,
                    s.samples,
                    s.features.map_or("-".to_string(), |f| f.to_string()),
                    if s.presets.is_empty() { "-".to_string() } else { s.presets.join(", ") },
                    s.file_bytes,
                    when(s.first_learnt),
                    when(s.last_learnt),
                )
            })
        }
    }
}

/// The text report of an import or merge.
fn import_text(verb: &str, from: &std::path::Path, r: &ImportReport) -> String {
    format!(
        "{verb} {}: {} new entities, {} sessions added, {} already present",
        from.display(),
        r.entities_added,
        r.sessions_added,
        r.sessions_skipped
    )
}

/// Prints `value` as one JSON line with `--json`, else the text.
fn report<T: Serialize>(kb: &KbArgs, value: &T, text: impl FnOnce() -> String) -> Result<()> {
    if kb.json {
        output::json_line(value)
    } else {
        println!("{}", text());
        Ok(())
    }
}

fn forget(kb: &KbArgs, label: Option<String>, session: Option<i64>) -> Result<()> {
    let mut store = KnowledgeBase::open(&kb.kb)?;
    match (label, session) {
        (_, Some(id)) => {
            let gone = store.forget_session(SessionId(id))?;
            report(
                kb,
                &serde_json::json!({ "forgot": "session", "session": gone.id, "label": gone.label, "entity_removed": gone.entity_removed }),
                || {
                    let tail = if gone.entity_removed {
                        "; it was its last, so the entity went too"
                    } else {
                        ""
                    };
                    format!("forgot session {} of '{}'{tail}", gone.id, gone.label)
                },
            )
        }
        (Some(label), None) => {
            let sessions = store.forget(&label)?;
            report(
                kb,
                &serde_json::json!({ "forgot": "entity", "label": label, "sessions": sessions }),
                || format!("forgot '{label}' and its {sessions} session(s)"),
            )
        }
        (None, None) => anyhow::bail!("give a LABEL or --session ID"),
    }
}

fn export(kb: &KbArgs, file: &std::path::Path, force: bool) -> Result<()> {
    let store = KnowledgeBase::open_read_only(&kb.kb)?;
    if file.as_os_str() == STDOUT {
        let json = store.export()?.to_json()?;
        let mut out = std::io::stdout().lock();
        return out
            .write_all(json.as_bytes())
            .and_then(|()| out.flush())
            .context("cannot write to standard output");
    }
    let existing = if force {
        ExistingFile::Replace
    } else {
        ExistingFile::Refuse
    };
    store.export_to_file(file, existing)?;
    let s = store.stats()?;
    report(
        kb,
        &serde_json::json!({ "exported": file, "entities": s.entities, "sessions": s.sessions, "samples": s.samples }),
        || {
            format!(
                "exported {} entities, {} sessions to {}",
                s.entities,
                s.sessions,
                file.display()
            )
        },
    )
}

/// The text of `kb show`: every node with its centre and every sample's provenance.
fn print_entity_in_full(e: &EntityInfo) {
    println!("{}", EntitySummary::of(e).text());
    if !e.notes.is_empty() {
        println!("  notes: {}", e.notes);
    }
    for s in &e.sessions {
        println!("  {}", NodeSummary::of(s).text());
        println!("    uid {}  features {}", s.uid, s.features);
        let centre: Vec<String> = s.node.centre.0.iter().map(|v| format!("{v:.4}")).collect();
        println!("    centre [{}]", centre.join(", "));
        println!("    cosine spread {:.6}", s.node.cosine_spread);
        for (j, p) in s.samples.iter().enumerate() {
            let crop = p.crop.map_or("whole image".to_string(), |r| r.to_string());
            println!("    sample {j}: {} {crop} sha256 {}", p.source, p.content_hash);
        }
    }
}
