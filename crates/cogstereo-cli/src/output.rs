//! Printing helpers shared by the subcommands.

use serde::Serialize;

/// Prints one JSON value on one line.
pub fn json_line<T: Serialize>(value: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string(value)?);
    Ok(())
}

/// Writes one JSON value on one line to `out`.
pub fn json_line_to<T: Serialize>(out: &mut dyn std::io::Write, value: &T) -> anyhow::Result<()> {
    writeln!(out, "{}", serde_json::to_string(value)?)?;
    Ok(())
}
