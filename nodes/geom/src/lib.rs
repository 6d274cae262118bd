//! Montedoro's geometry layer: f64 clouds and meshes, survey file formats, spatial queries,
//! cloud-to-mesh validation and synthetic survey scenes. Knows nothing of the engine, RON or egui.

pub mod bbox;
pub mod cloud;
pub mod codec;
pub mod mesh;
pub mod plane;
pub mod polyline;
pub mod tolerance;
pub mod transform;

pub use bbox::Aabb;
pub use cloud::{PointCloud, ScalarField};
pub use glam::{DMat4, DQuat, DVec2, DVec3};
pub use mesh::{Faces, Mesh};
pub use plane::Plane;
pub use polyline::Polyline;
pub use transform::RigidTransform;

pub mod c2m;
pub mod io;
pub mod ops;
pub mod render;
pub mod rings;
pub mod rng;
pub mod spatial;
pub mod synthetic;
pub mod union_find;
