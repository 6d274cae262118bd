//! Rigid and similarity transforms.

use glam::{DMat4, DQuat, DVec3};

/// Rotation, then uniform scale, then translation: `p' = s · R p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTransform {
    /// Rotation (unit quaternion).
    pub rotation: DQuat,
    /// Uniform scale (1 for a rigid motion).
    pub scale: f64,
    /// Translation in metres.
    pub translation: DVec3,
}

impl Default for RigidTransform {
    fn default() -> Self {
        Self {
            rotation: DQuat::IDENTITY,
            scale: 1.0,
            translation: DVec3::ZERO,
        }
    }
}

impl RigidTransform {
    /// Applies the transform to a point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p * self.scale + self.translation
    }
    /// Applies the rotation only (for normals).
    pub fn apply_vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }
    /// The 4×4 matrix of this transform.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(
            DVec3::splat(self.scale),
            self.rotation,
            self.translation,
        )
    }
}
