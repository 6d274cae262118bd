//! Cloud and mesh operations: transform, merge, crop, downsample, outliers, normals, mesh stats.
pub mod normals;
pub mod outliers;
