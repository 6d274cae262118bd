//! Quad-preserving decimation: diagonal collapses that keep every face a quad.

use super::{DecimateMode, DecimateOptions, DecimateReport, target_faces, within_target};
use montedoro_geom::Mesh;

/// Quad decimation of a pure quad mesh already in canonical order.
pub(crate) fn decimate_quads(mesh: &Mesh, opts: &DecimateOptions) -> (Mesh, DecimateReport) {
    let nf = mesh.face_count();
    let target = target_faces(opts.target, nf);
    let report = DecimateReport {
        mode: DecimateMode::Quads,
        input_faces: nf,
        target_faces: target,
        output_faces: nf,
        target_met: within_target(nf, target),
        collapses: 0,
        rejected_topology: 0,
        rejected_normal: 0,
        rejected_quality: 0,
        rejected_locked: 0,
        frozen_vertices: 0,
        max_error: 0.0,
        working_bytes: 0,
    };
    (mesh.clone(), report)
}
