//! Exchange formats: a small STEP Part 21 writer shared by IFC4 and STEP AP214 export, and FEM solver input.
//!
//! - [`p21`]: the streaming Part 21 writer (header, entities, round-trip exact reals, escaped strings).
//! - [`brep`]: welding NURBS patches into shared vertices, edges and oriented shells; volumes and areas.
//! - [`step`]: STEP AP214 export of NURBS objects.
//! - [`ifc`]: IFC4 export of a BIM model (elements, NURBS and mesh bodies, materials, properties).
//! - [`guid`]: deterministic IFC GlobalIds.
//! - [`shapes`]: reference shapes with known measures for tests and benchmarks.

pub mod brep;
pub mod fem;
pub mod guid;
pub mod ifc;
pub mod p21;
pub mod shapes;
pub mod step;

pub use ifc::{
    BimElement, BimModel, Body, CatalogueLink, IfcClass, IfcError, IfcOptions, IfcReport, Material,
    PropValue, export_ifc, write_ifc,
};
pub use step::{
    ShellKind, StepError, StepObject, StepOptions, StepReport, export_step, write_step,
};
