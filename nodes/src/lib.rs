//! Montedoro's node types: thin files that declare ports and parameters and call algorithms in
//! `montedoro-geom` (and siblings). [`registry`] is the one ordered list of every node type.

pub mod bim_values;
pub mod nodes;
pub mod section_values;
pub mod values;

use montedoro_engine::{NodeType, Registry};
use std::sync::Arc;

/// Every geometry node type, in menu order (after the engine's generic nodes).
pub fn node_types() -> Vec<Arc<dyn NodeType>> {
    use nodes::*;
    vec![
        // Input
        load_point_cloud::node(),
        load_mesh::node(),
        synthetic_church::node(),
        synthetic_statue::node(),
        // Cloud
        transform::cloud_node(),
        merge::cloud_node(),
        crop::cloud_node(),
        cloud_filters::voxel_node(),
        cloud_filters::sor_node(),
        cloud_filters::normals_node(),
        // Mesh
        transform::mesh_node(),
        merge::mesh_node(),
        crop::mesh_node(),
        quad_remesh::node(),
        decimate::node(),
        repair::node(),
        // Surface and BIM
        slice::node(),
        profile_loft::loft_node(),
        profile_loft::extrude_node(),
        church_elements::walls_node(),
        church_elements::roof_node(),
        church_elements::arch_node(),
        church_elements::box_node(),
        church_elements::slab_node(),
        to_nurbs::node(),
        surface_to_mesh::node(),
        assign_material::node(),
        // Validation
        mesh_stats::node(),
        c2m::node(),
        c2m_table::node(),
        export_table::node(),
        // Output
        save_point_cloud::node(),
        save_mesh::node(),
        export_ifc::node(),
        export_step::node(),
        export_fem::node(),
    ]
}

/// Every node type and value codec, in menu order: the engine's generic nodes first.
pub fn registry() -> Registry {
    let mut r = Registry::with_builtins();
    for c in values::codecs()
        .into_iter()
        .chain(bim_values::codecs())
        .chain(section_values::codecs())
    {
        r.add_codec(c);
    }
    for t in node_types() {
        // Duplicate ids are caught by the registry test; registration itself cannot fail otherwise.
        let _ = r.add(t);
    }
    r
}
