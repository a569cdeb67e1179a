//! The pipeline: the stages put together, with named presets.
