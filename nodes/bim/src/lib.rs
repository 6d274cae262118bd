//! Scan-to-BIM geometry: slicing a cloud into ordered section profiles, fitting them, and lofting, extruding and capping them into surfaces and solids.

pub mod geom2d;
pub mod slice;

pub use slice::{
    Profile, ProfileFit, ProfileSelector, Section, SectionAxis, SectionPlanes, SectionRange, Side,
    SliceError, SliceOptions, select_from_sections, select_profiles, slice_cloud,
    slice_with_planes,
};
pub mod loft;

pub use loft::{
    ExtrudeSpan, Loft, LoftError, LoftOptions, PlanarFace, Surface, box_solid, cap_planar,
    extrude_curve, extrude_polyline, loft_curves, loft_point_sections, loft_profiles,
    solid_from_profile,
};
pub mod church_model;

pub use church_model::{
    ArchOptions, BimElementGeometry, BoxOptions, ElementKind, ModelError, RoofOptions, SlabOptions,
    WallLine, WallOptions, arch_from_section, box_from_region, roof_from_sections,
    slab_from_region, wall_lines, walls_from_sections,
};
