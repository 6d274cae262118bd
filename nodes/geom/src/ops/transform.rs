//! Rigid and general affine transforms of point clouds and meshes, preserving f64 precision
//! around the project origin.
//!
//! Transforms act on **absolute** coordinates (`origin + local`). To keep precision for
//! georeferenced data the image of point `p = origin + local` is computed as
//! `M·origin + L·local` (with `L` the linear part of `M`); the new origin is
//! [`suggested_origin`]`(M·origin)` and the new local coordinates are
//! `(M·origin − new_origin) + L·local`. Small local coordinates stay small and no large absolute
//! coordinate is ever added to a small one point by point.

use crate::tolerance::suggested_origin;
use crate::{Faces, Mesh, PointCloud, RigidTransform};
use glam::{DMat3, DMat4, DVec3, DVec4};

/// Why a transform could not be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransformError {
    /// The matrix has a NaN or infinite entry.
    #[error("the transform matrix has a non-finite entry")]
    NonFiniteMatrix,
    /// The bottom row is not `(0, 0, 0, 1)`: a projective matrix is not an affine transform.
    #[error("the transform matrix is not affine (bottom row {row:?})")]
    NotAffine {
        /// The offending bottom row.
        row: [f64; 4],
    },
    /// The linear part is singular (or nearly so): it would collapse the geometry.
    #[error("the transform matrix is singular (determinant {determinant})")]
    Singular {
        /// Determinant of the 3×3 linear part.
        determinant: f64,
    },
    /// An input position is NaN or infinite.
    #[error("input point {index} has a non-finite coordinate")]
    NonFiniteInput {
        /// Index of the first bad point.
        index: usize,
    },
}

/// A checked affine transform: the matrix, its linear part and the normal matrix.
#[derive(Debug, Clone, Copy)]
struct Affine {
    m: DMat4,
    linear: DMat3,
    normal: DMat3,
    mirror: bool,
}

impl Affine {
    fn new(m: &DMat4) -> Result<Self, TransformError> {
        if !m.is_finite() {
            return Err(TransformError::NonFiniteMatrix);
        }
        let row = m.row(3);
        if row != DVec4::new(0.0, 0.0, 0.0, 1.0) {
            return Err(TransformError::NotAffine {
                row: row.to_array(),
            });
        }
        let linear = DMat3::from_mat4(*m);
        let det = linear.determinant();
        let scale = linear.x_axis.length() * linear.y_axis.length() * linear.z_axis.length();
        if det.is_nan() || det.abs() <= 1e-12 * scale || scale == 0.0 {
            return Err(TransformError::Singular { determinant: det });
        }
        Ok(Self {
            m: *m,
            linear,
            normal: linear.inverse().transpose(),
            mirror: det < 0.0,
        })
    }
    /// New origin and the offset added to every transformed local coordinate.
    fn origin_and_offset(&self, origin: DVec3) -> (DVec3, DVec3) {
        let image = self.m.transform_point3(origin);
        let new_origin = suggested_origin(image);
        (new_origin, image - new_origin)
    }
    fn point(&self, offset: DVec3, local: DVec3) -> DVec3 {
        offset + self.linear * local
    }
    fn normal(&self, n: DVec3) -> DVec3 {
        (self.normal * n).normalize_or_zero()
    }
}

fn check_positions(p: &[DVec3]) -> Result<(), TransformError> {
    match p.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(TransformError::NonFiniteInput { index }),
        None => Ok(()),
    }
}

/// Applies the affine matrix `m` (acting on absolute coordinates) to a cloud.
///
/// Normals are mapped by the inverse transpose of the linear part and renormalised; every
/// other attribute is copied. The origin is re-picked as described in the module docs.
pub fn transform_cloud(cloud: &PointCloud, m: &DMat4) -> Result<PointCloud, TransformError> {
    let a = Affine::new(m)?;
    check_positions(&cloud.positions)?;
    let (origin, offset) = a.origin_and_offset(cloud.origin);
    let mut out = cloud.clone();
    out.origin = origin;
    for p in &mut out.positions {
        *p = a.point(offset, *p);
    }
    if let Some(ns) = &mut out.normals {
        for n in ns {
            *n = a.normal(*n);
        }
    }
    Ok(out)
}

/// Applies the affine matrix `m` (acting on absolute coordinates) to a mesh.
///
/// Vertex normals use the inverse transpose and are renormalised. A mirroring matrix
/// (negative determinant) reverses every face's vertex order, so outward faces stay outward.
pub fn transform_mesh(mesh: &Mesh, m: &DMat4) -> Result<Mesh, TransformError> {
    let a = Affine::new(m)?;
    check_positions(&mesh.positions)?;
    let (origin, offset) = a.origin_and_offset(mesh.origin);
    let mut out = mesh.clone();
    out.origin = origin;
    for p in &mut out.positions {
        *p = a.point(offset, *p);
    }
    if let Some(ns) = &mut out.normals {
        for n in ns {
            *n = a.normal(*n);
        }
    }
    if a.mirror {
        out.faces = flip_faces(&mesh.faces);
    }
    Ok(out)
}

/// Reverses the winding of every face, keeping each face's first vertex first.
pub fn flip_faces(faces: &Faces) -> Faces {
    let mut out = Faces::with_capacity(faces.len(), faces.uniform_arity().unwrap_or(3));
    let mut buf = Vec::new();
    for f in faces.iter() {
        buf.clear();
        buf.extend_from_slice(f);
        buf[1..].reverse();
        out.push(&buf);
    }
    out
}

/// Applies a rigid (or similarity) transform to a cloud; see [`transform_cloud`].
pub fn rigid_cloud(cloud: &PointCloud, t: &RigidTransform) -> Result<PointCloud, TransformError> {
    transform_cloud(cloud, &t.matrix())
}

/// Applies a rigid (or similarity) transform to a mesh; see [`transform_mesh`].
pub fn rigid_mesh(mesh: &Mesh, t: &RigidTransform) -> Result<Mesh, TransformError> {
    transform_mesh(mesh, &t.matrix())
}
