//! Deterministic synthetic stereo scenes with exact ground truth.
