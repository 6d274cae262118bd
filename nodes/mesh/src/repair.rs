//! Mesh repair: welding, degenerate and duplicate faces, non-manifold splitting, orientation, hole filling, self-intersections, small components.

use montedoro_geom::Mesh;
use montedoro_geom::mesh::MeshError;

/// Parameters of [`repair`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RepairOptions {}

/// What [`repair`] found and fixed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RepairReport {}

/// Why [`repair`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RepairError {
    /// The mesh breaks an invariant.
    #[error("invalid mesh: {0}")]
    Invalid(#[from] MeshError),
}

/// Repairs `mesh`.
pub fn repair(mesh: &Mesh, _opts: &RepairOptions) -> Result<(Mesh, RepairReport), RepairError> {
    mesh.validate()?;
    Ok((mesh.clone(), RepairReport {}))
}
