//! Oriented planes.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A plane through `origin` with unit `normal`, and an in-plane frame (`u`, `v`) so points
/// can be projected to 2D and back. `u × v = normal`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// A point on the plane.
    pub origin: DVec3,
    /// Unit normal.
    pub normal: DVec3,
    /// First in-plane axis (unit).
    pub u: DVec3,
    /// Second in-plane axis (unit), `normal × u`.
    pub v: DVec3,
}

impl Plane {
    /// Plane through `origin` with normal `normal` (normalised). The in-plane `u` axis is the
    /// horizontal direction for vertical planes (Z stays "up" in 2D) and X-ish otherwise.
    /// Returns `None` for a zero or non-finite normal.
    pub fn new(origin: DVec3, normal: DVec3) -> Option<Self> {
        let n = normal.try_normalize()?;
        if !origin.is_finite() {
            return None;
        }
        // Choose v as close to +Z as possible (sections of walls read with Z up),
        // falling back to +Y for horizontal planes.
        let up = if n.z.abs() < 0.999 {
            DVec3::Z
        } else {
            DVec3::Y
        };
        let u = up.cross(n).normalize();
        let v = n.cross(u);
        Some(Self {
            origin,
            normal: n,
            u,
            v,
        })
    }
    /// Signed distance from `p` to the plane (positive on the normal's side).
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        (p - self.origin).dot(self.normal)
    }
    /// Orthogonal projection of `p` onto the plane.
    pub fn project(&self, p: DVec3) -> DVec3 {
        p - self.normal * self.signed_distance(p)
    }
    /// In-plane coordinates of `p` (after projection).
    pub fn to_2d(&self, p: DVec3) -> DVec2 {
        let d = p - self.origin;
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }
    /// The 3D point with in-plane coordinates `q`.
    pub fn to_3d(&self, q: DVec2) -> DVec3 {
        self.origin + self.u * q.x + self.v * q.y
    }
}

/// Newell normal of a closed polygon: its direction is the polygon's normal (right-hand rule), its
/// length twice the area for a planar polygon; robust for non-planar and non-convex polygons.
pub fn newell_normal(r: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in 0..r.len() {
        let (a, b) = (r[i], r[(i + 1) % r.len()]);
        n += DVec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    n
}
