//! k-d tree queries agree exactly with brute force, duplicates and ties included.

use montedoro_geom::DVec3;
use montedoro_geom::spatial::PointIndex;
use proptest::prelude::*;

fn brute(points: &[DVec3], q: DVec3) -> Vec<(usize, f64)> {
    let mut all: Vec<(usize, f64)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (i, p.distance_squared(q)))
        .collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    all
}

/// Coordinates drawn from a tiny grid so that many points share coordinates and distances tie.
fn grid_point() -> impl Strategy<Value = DVec3> {
    (0i32..4, 0i32..4, 0i32..3).prop_map(|(x, y, z)| DVec3::new(x as f64, y as f64 * 0.5, z as f64))
}

fn any_point() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        grid_point(),
        (-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0).prop_map(|(x, y, z)| DVec3::new(x, y, z)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn knn_and_radius_match_brute_force(
        points in proptest::collection::vec(any_point(), 0..300),
        queries in proptest::collection::vec(any_point(), 1..8),
        k in 1usize..20,
        r in 0.0f64..2.5,
    ) {
        let index = PointIndex::new(&points);
        prop_assert_eq!(index.len(), points.len());
        for q in queries {
            let all = brute(&points, q);
            let want: Vec<_> = all.iter().take(k).copied().collect();
            prop_assert_eq!(index.knn(q, k), want);
            prop_assert_eq!(index.nearest(q), all.first().copied());
            let within: Vec<_> = all.iter().filter(|x| x.1 <= r * r).copied().collect();
            prop_assert_eq!(index.within_radius(q, r), within);
        }
    }
}

#[test]
fn thousands_of_identical_points() {
    // A scan line: more points on one coordinate than any bucket holds.
    let mut points = vec![DVec3::new(1.0, 2.0, 3.0); 5000];
    points.extend((0..5000).map(|i| DVec3::new(1.0, 2.0, i as f64 * 1e-3)));
    let index = PointIndex::new(&points);
    let got = index.knn(DVec3::new(1.0, 2.0, 3.0), 5);
    let idx: Vec<usize> = got.iter().map(|x| x.0).collect();
    assert_eq!(idx, vec![0, 1, 2, 3, 4]);
    assert!(got.iter().all(|x| x.1 == 0.0));
    let r = index.within_radius(DVec3::new(1.0, 2.0, 0.0), 0.0105);
    assert_eq!(
        r.iter().map(|x| x.0).collect::<Vec<_>>(),
        (5000..5011).collect::<Vec<_>>()
    );
}

#[test]
fn non_finite_points_are_never_returned() {
    let points = vec![DVec3::new(f64::NAN, 0.0, 0.0), DVec3::ZERO, DVec3::X];
    let index = PointIndex::new(&points);
    assert_eq!(index.len(), 2);
    assert_eq!(index.knn(DVec3::ZERO, 5), vec![(1, 0.0), (2, 1.0)]);
    assert_eq!(index.nearest(DVec3::splat(f64::NAN)), None);
    assert!(PointIndex::new(&[]).knn(DVec3::ZERO, 3).is_empty());
}

#[test]
fn same_answers_for_one_and_many_threads() {
    let mut rng = montedoro_geom::rng::Rng::new(7);
    let points: Vec<DVec3> = (0..60_000)
        .map(|_| {
            DVec3::new(
                rng.range(0.0, 1.0),
                (rng.below(50) as f64) * 0.02,
                rng.range(0.0, 1.0),
            )
        })
        .collect();
    let qs: Vec<DVec3> = points.iter().step_by(997).copied().collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let index = PointIndex::new(&points);
            qs.iter().map(|&q| index.knn(q, 9)).collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert_eq!(one, run(4));
    assert_eq!(
        one[3],
        brute(&points, qs[3])
            .into_iter()
            .take(9)
            .collect::<Vec<_>>()
    );
}
