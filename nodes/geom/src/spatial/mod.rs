//! Spatial queries: k-d tree for points, BVH for triangles.

pub mod bvh;
mod implicit;
pub mod kdtree;

pub use bvh::{ClosestPoint, Feature, RayHit, TriangleBvh, closest_point_on_triangle};
pub use kdtree::PointIndex;
