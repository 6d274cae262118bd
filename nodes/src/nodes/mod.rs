//! One file per node type (or per closely related pair).

pub mod c2m;
pub mod cloud_filters;
pub mod crop;
pub mod load_mesh;
pub mod load_point_cloud;
pub mod merge;
pub mod mesh_stats;
pub mod save_mesh;
pub mod save_point_cloud;
pub mod synthetic_church;
pub mod synthetic_statue;
pub mod transform;
