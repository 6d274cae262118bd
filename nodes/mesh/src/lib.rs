//! Mesh processing for the statue workflow: decimation, quad remeshing and repair.

pub mod decimate;
mod heap;
pub mod quadremesh;
pub mod repair;
mod topology;
