//! One file per node type (or per closely related pair).

pub mod assign_material;
pub mod c2m;
pub mod c2m_table;
pub mod church_elements;
pub mod cloud_filters;
pub mod crop;
pub mod decimate;
pub mod export_fem;
pub mod export_ifc;
pub mod export_step;
pub mod export_table;
pub mod load_mesh;
pub mod load_point_cloud;
pub mod merge;
pub mod mesh_stats;
pub mod profile_loft;
pub mod quad_remesh;
pub mod repair;
pub mod save_mesh;
pub mod save_point_cloud;
pub mod slice;
pub mod surface_to_mesh;
pub mod synthetic_church;
pub mod synthetic_statue;
pub mod to_nurbs;
pub mod transform;
