//! The knowledge base: learnt entities in SQLite.
