//! Synthetic survey scenes with exact ground truth.
