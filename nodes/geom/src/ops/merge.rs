//! Merging point clouds and meshes into one, in the first input's origin.
//!
//! Attribute policy: an optional attribute (normals, colours, intensity, classification) is kept
//! only when **every** input has it; otherwise it is dropped from the result. Scalar fields are
//! matched by name and kept when every input has a field of that name (in the first input's
//! order). Scan ids follow [`ScanIdPolicy`].

use crate::mesh::MeshError;
use crate::{Faces, Mesh, PointCloud, ScalarField};
use glam::DVec3;

/// How the merged cloud's `scan_id` is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ScanIdPolicy {
    /// Keep the inputs' scan ids when every input has them; drop them otherwise. (Default.)
    #[default]
    Keep,
    /// Assign scan id `i` to every point of input `i`, replacing existing ids.
    PerInput,
}

/// Why a merge failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    /// The merged mesh would have more vertices than a `u32` index can address.
    #[error("merged mesh would have {vertices} vertices, more than u32 indices address")]
    TooManyVertices {
        /// Total vertex count.
        vertices: usize,
    },
    /// An input mesh is invalid.
    #[error("input mesh {input} is invalid: {source}")]
    InvalidMesh {
        /// Index of the input.
        input: usize,
        /// What is wrong with it.
        source: MeshError,
    },
}

fn all_have<T, F: Fn(&T) -> bool>(items: &[&T], f: F) -> bool {
    !items.is_empty() && items.iter().all(|c| f(c))
}

/// Local positions of `positions` (relative to `from`) re-expressed relative to `to`.
fn shifted(positions: &[DVec3], from: DVec3, to: DVec3) -> impl Iterator<Item = DVec3> + '_ {
    let shift = from - to;
    positions.iter().map(move |p| *p + shift)
}

/// Merges clouds into one, in the first input's origin. An empty list gives an empty cloud.
pub fn merge_clouds(clouds: &[&PointCloud], scan_ids: ScanIdPolicy) -> PointCloud {
    let Some(first) = clouds.first() else {
        return PointCloud::default();
    };
    let origin = first.origin;
    let total: usize = clouds.iter().map(|c| c.len()).sum();
    let mut positions = Vec::with_capacity(total);
    for c in clouds {
        positions.extend(shifted(&c.positions, c.origin, origin));
    }
    let normals = all_have(clouds, |c| c.normals.is_some())
        .then(|| concat_opt(clouds, |c| c.normals.as_ref()));
    let colors =
        all_have(clouds, |c| c.colors.is_some()).then(|| concat_opt(clouds, |c| c.colors.as_ref()));
    let intensity = all_have(clouds, |c| c.intensity.is_some())
        .then(|| concat_opt(clouds, |c| c.intensity.as_ref()));
    let classification = all_have(clouds, |c| c.classification.is_some())
        .then(|| concat_opt(clouds, |c| c.classification.as_ref()));
    let scan_id = match scan_ids {
        ScanIdPolicy::Keep => all_have(clouds, |c| c.scan_id.is_some())
            .then(|| concat_opt(clouds, |c| c.scan_id.as_ref())),
        ScanIdPolicy::PerInput => {
            let mut ids = Vec::with_capacity(total);
            for (i, c) in clouds.iter().enumerate() {
                ids.extend(std::iter::repeat_n(i as u32, c.len()));
            }
            Some(ids)
        }
    };
    let scalars = first
        .scalars
        .iter()
        .filter_map(|s| {
            let parts: Vec<&ScalarField> = clouds
                .iter()
                .map(|c| c.scalar(&s.name))
                .collect::<Option<_>>()?;
            let mut values = Vec::with_capacity(total);
            for p in parts {
                values.extend_from_slice(&p.values);
            }
            Some(ScalarField {
                name: s.name.clone(),
                values,
            })
        })
        .collect();
    PointCloud {
        origin,
        positions,
        normals,
        colors,
        intensity,
        classification,
        scan_id,
        scalars,
    }
}

fn concat_opt<T: Clone, I>(items: &[&I], get: impl Fn(&I) -> Option<&Vec<T>>) -> Vec<T> {
    let mut out = Vec::new();
    for c in items {
        if let Some(v) = get(c) {
            out.extend_from_slice(v);
        }
    }
    out
}

/// Merges meshes into one, in the first input's origin: indices are offset, vertex normals and
/// colours kept when every input has them, face groups merged by name. When some inputs have
/// face groups and others do not, the faces of an input without groups go into a group named
/// `input_<i>`. An empty list gives an empty mesh.
pub fn merge_meshes(meshes: &[&Mesh]) -> Result<Mesh, MergeError> {
    let Some(first) = meshes.first() else {
        return Ok(Mesh::default());
    };
    for (input, m) in meshes.iter().enumerate() {
        m.validate()
            .map_err(|source| MergeError::InvalidMesh { input, source })?;
    }
    let vertices: usize = meshes.iter().map(|m| m.vertex_count()).sum();
    if vertices > u32::MAX as usize {
        return Err(MergeError::TooManyVertices { vertices });
    }
    let origin = first.origin;
    let nfaces: usize = meshes.iter().map(|m| m.face_count()).sum();
    let mut positions = Vec::with_capacity(vertices);
    let mut faces = Faces::with_capacity(nfaces, 3);
    let mut buf = Vec::new();
    for m in meshes {
        let base = positions.len() as u32;
        positions.extend(shifted(&m.positions, m.origin, origin));
        for f in m.faces.iter() {
            buf.clear();
            buf.extend(f.iter().map(|&v| v + base));
            faces.push(&buf);
        }
    }
    let normals = all_have(meshes, |m| m.normals.is_some())
        .then(|| concat_opt(meshes, |m| m.normals.as_ref()));
    let colors =
        all_have(meshes, |m| m.colors.is_some()).then(|| concat_opt(meshes, |m| m.colors.as_ref()));
    let any_groups = meshes.iter().any(|m| m.face_groups.is_some());
    let (face_groups, group_names) = if any_groups {
        let mut names: Vec<String> = Vec::new();
        let index_of = |name: &str, names: &mut Vec<String>| -> u32 {
            match names.iter().position(|n| n == name) {
                Some(i) => i as u32,
                None => {
                    names.push(name.to_string());
                    (names.len() - 1) as u32
                }
            }
        };
        let mut groups = Vec::with_capacity(nfaces);
        for (i, m) in meshes.iter().enumerate() {
            match &m.face_groups {
                Some(g) => {
                    let map: Vec<u32> = (0..m.group_names.len())
                        .map(|k| index_of(&m.group_names[k], &mut names))
                        .collect();
                    for &gi in g {
                        let mapped = match map.get(gi as usize) {
                            Some(&x) => x,
                            // A group index without a name keeps a stable synthetic name.
                            None => index_of(&format!("input_{i}_group_{gi}"), &mut names),
                        };
                        groups.push(mapped);
                    }
                }
                None => {
                    let gi = index_of(&format!("input_{i}"), &mut names);
                    groups.extend(std::iter::repeat_n(gi, m.face_count()));
                }
            }
        }
        (Some(groups), names)
    } else {
        (None, Vec::new())
    };
    Ok(Mesh {
        origin,
        positions,
        faces,
        normals,
        colors,
        face_groups,
        group_names,
    })
}
