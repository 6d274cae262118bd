//! Tests of the synthetic statue: TIN topology and density, SDF agreement, cloud noise,
//! determinism.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use montedoro_geom::codec::{encode_cloud, encode_mesh};
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::synthetic::statue::{StatueParams, StatueSdf, statue_cloud, statue_mesh};

fn small() -> StatueParams {
    StatueParams {
        target_triangles: 60_000,
        ..Default::default()
    }
}

#[test]
fn tin_is_closed_manifold_outward_with_designed_genus_and_density() {
    let p = small();
    let m = statue_mesh(&p);
    let s = mesh_stats(&m).unwrap();
    eprintln!("{s:?}");
    assert!(
        s.is_closed,
        "boundary {} nm {}",
        s.boundary_edges, s.non_manifold_edges
    );
    assert_eq!(s.non_manifold_vertices, 0);
    assert!(s.is_consistently_oriented);
    assert!(s.volume > 0.0);
    assert_eq!(s.components, 1);
    assert_eq!(s.genus, Some(StatueSdf::GENUS));
    let rel = (s.triangles as f64 - p.target_triangles as f64).abs() / p.target_triangles as f64;
    assert!(
        rel < 0.1,
        "{} triangles for {}",
        s.triangles,
        p.target_triangles
    );
    // Size: figure + plinth tall, plinth wide.
    assert!((s.bbox.max.z - 2.3).abs() < 0.1, "{:?}", s.bbox);
    assert!((s.bbox.min.z).abs() < 0.01);
    // Vertices lie on the SDF zero set (within a small fraction of the grid spacing).
    let sdf = StatueSdf::new(&p);
    let h = (s.area / s.triangles as f64).sqrt();
    let worst = m
        .positions
        .iter()
        .step_by(7)
        .map(|v| sdf.normalized_distance(*v).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3 * h, "worst {worst} h {h}");
    // Projection keeps faces facing outwards: triangle normals agree with the field gradient.
    let flipped = m
        .triangle_positions()
        .filter(|t| {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            n.dot(sdf.gradient((t[0] + t[1] + t[2]) / 3.0)) < 0.0
        })
        .count();
    assert!(flipped * 1000 < s.triangles, "{flipped} flipped");
}

#[test]
fn cloud_noise_matches_sigma_and_is_deterministic() {
    let p = StatueParams {
        target_triangles: 30_000,
        ..Default::default()
    };
    let sigma = 0.003;
    let c = statue_cloud(&p, 40_000, sigma, 7);
    assert_eq!(c.len(), 40_000);
    let sdf = StatueSdf::new(&p);
    let d: Vec<f64> = c
        .positions
        .iter()
        .map(|q| sdf.normalized_distance(*q))
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let std = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.1 * sigma, "mean {mean}");
    assert!((std - sigma).abs() < 0.05 * sigma, "std {std}");
    // Against the dense TIN too (unsigned distance: RMS ≈ sigma).
    let tin = statue_mesh(&StatueParams {
        target_triangles: 120_000,
        ..p.clone()
    });
    let bvh = TriangleBvh::new(&tin);
    let rms = (c
        .positions
        .iter()
        .step_by(4)
        .map(|q| bvh.closest(*q).unwrap().distance_squared)
        .sum::<f64>()
        / (c.len() / 4) as f64)
        .sqrt();
    assert!((rms - sigma).abs() < 0.1 * sigma, "rms {rms}");
    // Determinism.
    let again = statue_cloud(&p, 40_000, sigma, 7);
    assert_eq!(encode_cloud(&c), encode_cloud(&again));
    let other = statue_cloud(&p, 40_000, sigma, 8);
    assert_ne!(encode_cloud(&c), encode_cloud(&other));
    assert_eq!(encode_mesh(&statue_mesh(&p)), encode_mesh(&statue_mesh(&p)));
}
