//! Cloud and mesh operations: transform, merge, crop, downsample, outliers, normals, mesh stats.
pub mod crop;
pub mod merge;
pub mod mesh_stats;
pub mod normals;
pub mod outliers;
pub mod transform;
pub mod voxel;
