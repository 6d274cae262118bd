//! Field-aligned quad remeshing.
