//! Spatial queries: k-d tree for points, BVH for triangles.
