//! Normal estimation on noisy synthetic sphere and plane: small angle error, consistent
//! orientation; Jacobi eigen-solver; outlier removal keeps inliers and drops planted outliers.

use montedoro_geom::ops::normals::{Orientation, estimate_normals, symmetric_eigen3};
use montedoro_geom::ops::outliers::{radius_outlier_removal, statistical_outlier_removal};
use montedoro_geom::rng::Rng;
use montedoro_geom::{DVec3, PointCloud};

fn sphere(n: usize, r: f64, noise: f64, seed: u64) -> (PointCloud, DVec3) {
    let c = DVec3::new(3.0, -2.0, 1.0);
    let mut rng = Rng::new(seed);
    let pts = (0..n)
        .map(|_| {
            let d = DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize_or(DVec3::Z);
            c + d * (r + noise * rng.normal())
        })
        .collect();
    (PointCloud::from_positions(pts), c)
}

#[test]
fn sphere_normals_are_accurate_and_all_outward() {
    let (cloud, c) = sphere(6000, 1.0, 0.002, 1);
    let out = estimate_normals(&cloud, 16, Orientation::default());
    let normals = out.normals.as_ref().expect("normals");
    let mut worst: f64 = 0.0;
    let mut sum = 0.0;
    for (p, n) in cloud.positions.iter().zip(normals) {
        let truth = (*p - c).normalize();
        assert!((n.length() - 1.0).abs() < 1e-9);
        assert!(n.dot(truth) > 0.0, "inward normal at {p:?}");
        let ang = n.dot(truth).clamp(-1.0, 1.0).acos().to_degrees();
        worst = worst.max(ang);
        sum += ang;
    }
    let mean = sum / cloud.len() as f64;
    assert!(mean < 3.0, "mean angle error {mean}°");
    assert!(worst < 20.0, "worst angle error {worst}°");
}

#[test]
fn plane_normals_point_up_or_to_the_viewpoint() {
    let mut rng = Rng::new(2);
    let pts: Vec<DVec3> = (0..4000)
        .map(|_| {
            DVec3::new(
                rng.range(0.0, 10.0),
                rng.range(0.0, 5.0),
                0.005 * rng.normal(),
            )
        })
        .collect();
    let cloud = PointCloud::from_positions(pts);
    let up = estimate_normals(&cloud, 12, Orientation::Upward);
    let n = up.normals.expect("normals");
    assert!(n.iter().all(|n| n.z > 0.95), "all up");
    let down = estimate_normals(
        &cloud,
        12,
        Orientation::TowardsViewpoint(DVec3::new(5.0, 2.0, -30.0)),
    );
    assert!(down.normals.expect("normals").iter().all(|n| n.z < -0.95));
}

#[test]
fn normals_do_not_depend_on_thread_count() {
    let (cloud, _) = sphere(5000, 2.0, 0.01, 3);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .expect("pool")
            .install(|| estimate_normals(&cloud, 10, Orientation::Outward).normals)
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn jacobi_recovers_known_eigenpairs() {
    // Rotate diag(1, 4, 9) by a known rotation.
    let r = glam::DMat3::from_quat(glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0));
    let m = r * glam::DMat3::from_diagonal(DVec3::new(4.0, 1.0, 9.0)) * r.transpose();
    let (vals, vecs) = symmetric_eigen3(m);
    assert!(
        (vals[0] - 1.0).abs() < 1e-12
            && (vals[1] - 4.0).abs() < 1e-12
            && (vals[2] - 9.0).abs() < 1e-12
    );
    assert!(vecs[0].dot(r.col(1)).abs() > 1.0 - 1e-12);
    assert!(vecs[2].dot(r.col(2)).abs() > 1.0 - 1e-12);
}

#[test]
fn outliers_are_removed_and_inliers_kept() {
    let (mut cloud, c) = sphere(3000, 1.0, 0.001, 4);
    let far = [
        DVec3::new(9.0, 9.0, 9.0),
        DVec3::new(-7.0, 0.0, 0.0),
        c,
        c + DVec3::new(0.0, 0.0, 3.0),
    ];
    cloud.positions.extend(far);
    let (kept, removed) = statistical_outlier_removal(&cloud, 8, 2.0);
    assert_eq!(kept.len() + removed, cloud.len());
    for p in far {
        assert!(!kept.positions.contains(&p), "{p:?} kept");
    }
    assert!(removed < 3000 / 20, "removed {removed}");
    let (kept, removed) = radius_outlier_removal(&cloud, 0.2, 3);
    assert_eq!(removed, 4);
    assert_eq!(kept.len(), 3000);
}
