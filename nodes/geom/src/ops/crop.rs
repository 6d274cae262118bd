//! Cropping clouds and meshes by an axis-aligned box or a plane.
//!
//! Regions are given in the input's **local** coordinates (the frame of its `positions`,
//! like [`PointCloud::bbox`]). The two sides of every crop partition the finite points:
//! `Inside` keeps points in or on the box, `Outside` the rest; `Positive` keeps signed
//! distance `>= 0`, `Negative` the rest. Inputs are validated first: a non-finite coordinate
//! or an attribute of the wrong length is an error, never a panic. Meshes keep the faces whose vertices all pass, then drop
//! vertices no kept face uses (attributes and face groups follow).

use crate::cloud::CloudError;
use crate::mesh::MeshError;
use crate::{Aabb, Faces, Mesh, Plane, PointCloud};
use glam::DVec3;

/// Which part of a box a crop keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoxSide {
    /// Points inside the box or on its boundary. (Default.)
    #[default]
    Inside,
    /// Points strictly outside the box.
    Outside,
}

/// Which side of a plane a crop keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlaneSide {
    /// Signed distance `>= 0` (the normal's side, plane included). (Default.)
    #[default]
    Positive,
    /// Signed distance `< 0`.
    Negative,
}

fn box_test(bbox: &Aabb, side: BoxSide) -> impl Fn(DVec3) -> bool + '_ {
    move |p: DVec3| p.is_finite() && (bbox.contains(p) == (side == BoxSide::Inside))
}

fn plane_test(plane: &Plane, side: PlaneSide) -> impl Fn(DVec3) -> bool + '_ {
    move |p: DVec3| {
        p.is_finite() && ((plane.signed_distance(p) >= 0.0) == (side == PlaneSide::Positive))
    }
}

/// Keeps the points on `side` of `bbox`.
pub fn crop_cloud_box(
    cloud: &PointCloud,
    bbox: &Aabb,
    side: BoxSide,
) -> Result<PointCloud, CloudError> {
    cloud.validate()?;
    let t = box_test(bbox, side);
    Ok(cloud.filter_by_index(|i| t(cloud.positions[i])))
}

/// Keeps the points on `side` of `plane`.
pub fn crop_cloud_plane(
    cloud: &PointCloud,
    plane: &Plane,
    side: PlaneSide,
) -> Result<PointCloud, CloudError> {
    cloud.validate()?;
    let t = plane_test(plane, side);
    Ok(cloud.filter_by_index(|i| t(cloud.positions[i])))
}

/// Keeps the faces whose vertices are all on `side` of `bbox`.
pub fn crop_mesh_box(mesh: &Mesh, bbox: &Aabb, side: BoxSide) -> Result<Mesh, MeshError> {
    crop_mesh_by(mesh, box_test(bbox, side))
}

/// Keeps the faces whose vertices are all on `side` of `plane`.
pub fn crop_mesh_plane(mesh: &Mesh, plane: &Plane, side: PlaneSide) -> Result<Mesh, MeshError> {
    crop_mesh_by(mesh, plane_test(plane, side))
}

/// Keeps the faces whose vertices all pass `keep`, and only the vertices those faces use
/// (in their original order).
pub fn crop_mesh_by(mesh: &Mesh, keep: impl Fn(DVec3) -> bool) -> Result<Mesh, MeshError> {
    mesh.validate()?;
    let n = mesh.positions.len();
    let pass: Vec<bool> = mesh.positions.iter().map(|&p| keep(p)).collect();
    let kept_faces: Vec<usize> = mesh
        .faces
        .iter()
        .enumerate()
        .filter(|(_, f)| f.iter().all(|&v| (v as usize) < n && pass[v as usize]))
        .map(|(i, _)| i)
        .collect();
    let mut used = vec![false; n];
    for &fi in &kept_faces {
        for &v in mesh.faces.face(fi) {
            used[v as usize] = true;
        }
    }
    Ok(compact(mesh, &kept_faces, &used))
}

/// The mesh made of faces `kept_faces` and vertices flagged in `used` (renumbered in order).
pub(crate) fn compact(mesh: &Mesh, kept_faces: &[usize], used: &[bool]) -> Mesh {
    let mut remap = vec![u32::MAX; used.len()];
    let mut old = Vec::new();
    for (i, &u) in used.iter().enumerate() {
        if u {
            remap[i] = old.len() as u32;
            old.push(i);
        }
    }
    let mut faces = Faces::with_capacity(kept_faces.len(), 3);
    let mut buf = Vec::new();
    for &fi in kept_faces {
        buf.clear();
        buf.extend(mesh.faces.face(fi).iter().map(|&v| remap[v as usize]));
        faces.push(&buf);
    }
    let pick = |v: &Option<Vec<_>>| -> Option<Vec<_>> {
        v.as_ref()
            .map(|v: &Vec<_>| old.iter().map(|&i| v[i]).collect())
    };
    Mesh {
        origin: mesh.origin,
        positions: old.iter().map(|&i| mesh.positions[i]).collect(),
        faces,
        normals: pick(&mesh.normals),
        colors: mesh
            .colors
            .as_ref()
            .map(|c| old.iter().map(|&i| c[i]).collect()),
        face_groups: mesh
            .face_groups
            .as_ref()
            .map(|g| kept_faces.iter().map(|&f| g[f]).collect()),
        group_names: mesh.group_names.clone(),
    }
}
