//! Synthetic survey scenes with exact ground truth: simple closed shapes, a small single-hall
//! church with a simulated terrestrial laser scan, and a statue-like watertight TIN.
//! Everything is deterministic from its parameters (seeded with [`crate::rng::Rng`]).

pub mod church;
pub mod extrude;
pub mod mt;
pub mod scan;
pub mod shapes;
pub mod statue;
