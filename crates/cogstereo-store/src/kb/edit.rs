//! Editing: forgetting entities and sessions, renaming, notes.

use super::KnowledgeBase;
use crate::error::{sql_err, StoreError};
use crate::model::{validate_label, SessionId};
use rusqlite::OptionalExtension;

/// What [`KnowledgeBase::forget_session`] removed.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ForgottenSession {
    pub id: SessionId,
    pub label: String,
    /// The entity had no other session and went with it.
    pub entity_removed: bool,
}

impl KnowledgeBase {
    /// Forgets an entity and all its sessions; returns how many sessions went.
    pub fn forget(&mut self, label: &str) -> Result<usize, StoreError> {
        let (tx, path) = self.write_transaction("forget an entity")?;
        let sessions: i64 = tx
            .query_row(
                "SELECT count(s.id) FROM entities e LEFT JOIN sessions s ON s.entity_id = e.id WHERE e.label = ?1",
                [label],
                |r| r.get(0),
            )
            .map_err(sql_err(path, "count the sessions"))?;
        let removed = tx
            .execute("DELETE FROM entities WHERE label = ?1", [label])
            .map_err(sql_err(path, "forget an entity"))?;
        if removed == 0 {
            return Err(StoreError::UnknownLabel {
                path: path.to_path_buf(),
                label: label.to_string(),
            });
        }
        tx.commit().map_err(sql_err(path, "commit the forget"))?;
        Ok(usize::try_from(sessions).unwrap_or(0))
    }

    /// Forgets one session (the undo of a bad learn). An entity left without sessions goes too,
    /// so that undoing an entity's first learn leaves the knowledge base as it was before.
    pub fn forget_session(&mut self, id: SessionId) -> Result<ForgottenSession, StoreError> {
        let (tx, path) = self.write_transaction("forget a session")?;
        let Some((entity_id, label)) = tx
            .query_row(
                "SELECT e.id, e.label FROM sessions s JOIN entities e ON e.id = s.entity_id WHERE s.id = ?1",
                [id.0],
                |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)),
            )
            .optional()
            .map_err(sql_err(path, "find the session"))?
        else {
            return Err(StoreError::UnknownSession {
                path: path.to_path_buf(),
                id,
            });
        };
        tx.execute("DELETE FROM sessions WHERE id = ?1", [id.0])
            .map_err(sql_err(path, "forget a session"))?;
        let entity_removed = tx
            .execute(
                "DELETE FROM entities WHERE id = ?1 AND NOT EXISTS (SELECT 1 FROM sessions WHERE entity_id = ?1)",
                [entity_id],
            )
            .map_err(sql_err(path, "forget an empty entity"))?
            > 0;
        tx.commit().map_err(sql_err(path, "commit the forget"))?;
        Ok(ForgottenSession {
            id,
            label,
            entity_removed,
        })
    }

    /// Renames an entity; the new label must be free.
    pub fn rename(&mut self, old: &str, new: &str) -> Result<(), StoreError> {
        validate_label(new)?;
        let (tx, path) = self.write_transaction("rename an entity")?;
        let taken = tx
            .query_row("SELECT 1 FROM entities WHERE label = ?1", [new], |_| Ok(()))
            .optional()
            .map_err(sql_err(path, "look up the new label"))?
            .is_some();
        if taken {
            return Err(StoreError::LabelExists {
                path: path.to_path_buf(),
                label: new.to_string(),
            });
        }
        let n = tx
            .execute("UPDATE entities SET label = ?1 WHERE label = ?2", [new, old])
            .map_err(sql_err(path, "rename an entity"))?;
        if n == 0 {
            return Err(StoreError::UnknownLabel {
                path: path.to_path_buf(),
                label: old.to_string(),
            });
        }
        tx.commit().map_err(sql_err(path, "commit the rename"))
    }

    /// Replaces an entity's notes.
    pub fn set_notes(&mut self, label: &str, notes: &str) -> Result<(), StoreError> {
        self.require_writable("edit notes")?;
        let n = self
            .conn
            .execute("UPDATE entities SET notes = ?1 WHERE label = ?2", [notes, label])
            .map_err(self.err("edit notes"))?;
        if n == 0 {
            return Err(self.unknown_label(label));
        }
        Ok(())
    }
}
