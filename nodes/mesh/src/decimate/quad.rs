//! Quad-preserving decimation of pure quad meshes.
//!
//! A pure quad mesh is reduced by re-meshing it into pure quads at the target face count with
//! [`crate::quadremesh::quad_remesh`] (field-aligned, closed stays closed, boundaries and creases
//! kept), so every face stays a quad and the mesh stays manifold. This replaces the
//! collapse-and-rotate scheme of Tarini et al. 2010, which is not implemented; the result is a
//! new layout at the requested density rather than a subset of the input's vertices.

use super::{DecimateMode, DecimateOptions, DecimateReport, target_faces, within_target};
use crate::quadremesh::{QuadRemeshOptions, quad_remesh};
use montedoro_geom::Mesh;
use montedoro_geom::spatial::TriangleBvh;
use rayon::prelude::*;

/// Quad decimation of a pure quad mesh already in canonical order.
pub(crate) fn decimate_quads(mesh: &Mesh, opts: &DecimateOptions) -> (Mesh, DecimateReport) {
    let nf = mesh.face_count();
    let target = target_faces(opts.target, nf);
    let mut report = DecimateReport {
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
        folded_faces: 0,
    };
    if report.target_met || target >= nf {
        return (mesh.clone(), report);
    }
    let qopts = QuadRemeshOptions {
        target_faces: target.max(6),
        pure_quad: true,
        subdivisions: opts.quad_subdivisions,
        ..Default::default()
    };
    let Ok((out, qrep)) = quad_remesh(mesh, &qopts) else {
        // Input the remesher refuses (non-manifold, inconsistent): leave it unchanged and say so.
        return (mesh.clone(), report);
    };
    let bvh = TriangleBvh::new(mesh);
    report.max_error = out
        .positions
        .par_iter()
        .map(|p| bvh.closest(*p).map_or(0.0, |c| c.distance_squared.sqrt()))
        .reduce(|| 0.0, f64::max);
    report.output_faces = out.face_count();
    report.folded_faces = qrep.folded_faces;
    report.target_met = (report.output_faces as f64 - target as f64).abs() <= 0.05 * target as f64;
    report.collapses = nf.saturating_sub(report.output_faces);
    (out, report)
}
