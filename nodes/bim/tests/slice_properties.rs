//! Property and robustness tests of slicing: profile points on their planes, ordered (not
//! self-crossing) profiles from noisy samplings of ellipses and rectangles, outliers, uneven
//! density, small gaps bridged and large gaps split.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use montedoro_bim::geom2d::self_intersects;
use montedoro_bim::*;
use montedoro_geom::rng::Rng;
use montedoro_geom::{Plane, PointCloud};
use proptest::prelude::*;

/// Points of the 2D curve `f(t)`, t in [0, 1), mapped into `plane`, with density varying by
/// `uneven` (1 = uniform), in-plane noise `sigma`, out-of-plane spread within the slab and
/// `outliers` random points in the curve's box.
fn sample(
    plane: &Plane,
    f: &dyn Fn(f64) -> DVec2,
    n: usize,
    sigma: f64,
    uneven: f64,
    outliers: usize,
    seed: u64,
) -> PointCloud {
    let mut rng = Rng::new(seed);
    let mut pts = Vec::new();
    let mut lo = DVec2::splat(f64::MAX);
    let mut hi = DVec2::splat(f64::MIN);
    for _ in 0..n {
        // Density proportional to 1 + (uneven - 1) * t: rejection sampling.
        let t = loop {
            let t = rng.uniform();
            if rng.uniform() * uneven <= 1.0 + (uneven - 1.0) * t {
                break t;
            }
        };
        let q = f(t) + DVec2::new(rng.normal(), rng.normal()) * sigma;
        lo = lo.min(q);
        hi = hi.max(q);
        pts.push(plane.to_3d(q) + plane.normal * rng.range(-0.009, 0.009));
    }
    for _ in 0..outliers {
        let q = DVec2::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y));
        pts.push(plane.to_3d(q) + plane.normal * rng.range(-0.009, 0.009));
    }
    PointCloud::from_positions(pts)
}

fn dist_to_curve(q: DVec2, f: &dyn Fn(f64) -> DVec2) -> f64 {
    let n = 4000;
    (0..=n)
        .map(|i| {
            let (a, b) = (f(i as f64 / n as f64), f((i + 1) as f64 / n as f64));
            let ab = b - a;
            let t = ((q - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            q.distance(a + ab * t)
        })
        .fold(f64::INFINITY, f64::min)
}

fn one_section(cloud: &PointCloud, plane: Plane, o: &SliceOptions) -> Section {
    let mut s = slice_cloud(cloud, &SectionPlanes::Explicit(vec![plane]), o).unwrap();
    assert_eq!(s.len(), 1);
    s.remove(0)
}

fn rect_curve(w: f64, h: f64) -> impl Fn(f64) -> DVec2 {
    move |t: f64| {
        let s = t * 2.0 * (w + h);
        if s < w {
            DVec2::new(s, 0.0)
        } else if s < w + h {
            DVec2::new(w, s - w)
        } else if s < 2.0 * w + h {
            DVec2::new(w - (s - w - h), h)
        } else {
            DVec2::new(0.0, h - (s - 2.0 * w - h))
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    /// A noisy ellipse in an arbitrary plane gives one closed, non-self-crossing profile whose
    /// points lie on the plane and near the ellipse, whatever the density variation and
    /// outliers. (Shapes narrower than a few `gap`s are out of scope: outliers can bridge them.)
    #[test]
    fn ellipse_gives_one_closed_simple_profile(
        a in 0.8f64..4.0, ratio in 0.45f64..1.0,
        nx in -1.0f64..1.0, ny in -1.0f64..1.0, nz in 0.2f64..1.0,
        ox in -50.0f64..50.0, uneven in 1.0f64..6.0, outliers in 0usize..30, seed in 0u64..1000,
    ) {
        let b = a * ratio;
        let plane = Plane::new(DVec3::new(ox, 2.0 * ox, 7.0), DVec3::new(nx, ny, nz)).unwrap();
        let f = move |t: f64| {
            let th = t * std::f64::consts::TAU;
            DVec2::new(a * th.cos(), b * th.sin())
        };
        // Ramanujan's perimeter.
        let per = std::f64::consts::PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).sqrt());
        let n = (per / 0.004) as usize;
        let cloud = sample(&plane, &f, n, 0.003, uneven, outliers, seed);
        let s = one_section(&cloud, plane, &SliceOptions::default());
        prop_assert_eq!(s.profiles.len(), 1, "{:?}", s.profiles.iter().map(|p| (p.closed, p.source_points)).collect::<Vec<_>>());
        let p = &s.profiles[0];
        prop_assert!(p.closed);
        prop_assert!(!self_intersects(&p.points_2d, true));
        for (q3, q2) in p.polyline.points.iter().zip(&p.points_2d) {
            prop_assert!(plane.signed_distance(*q3).abs() <= 1e-9);
            prop_assert!(plane.to_2d(*q3).distance(*q2) <= 1e-9);
            // 8σ of the 3 mm noise: an outlier next to the curve can pull one smoothed vertex.
            prop_assert!(dist_to_curve(*q2, &f) < 0.025, "vertex {} off by {}", q2, dist_to_curve(*q2, &f));
        }
        // The profile goes all the way round: its length is close to the perimeter.
        prop_assert!((p.length() - per).abs() < 0.03 * per, "length {} vs {}", p.length(), per);
    }

    /// A noisy rectangle (sharp corners) gives one closed simple profile with a vertex near each
    /// corner.
    #[test]
    fn rectangle_gives_one_closed_profile_with_its_corners(
        w in 0.6f64..6.0, h in 0.6f64..6.0, seed in 0u64..1000, outliers in 0usize..20,
    ) {
        let plane = Plane::new(DVec3::new(1.0, 2.0, 1.5), DVec3::Z).unwrap();
        let f = rect_curve(w, h);
        let n = (2.0 * (w + h) / 0.005) as usize;
        let cloud = sample(&plane, &f, n, 0.003, 1.0, outliers, seed);
        let s = one_section(&cloud, plane, &SliceOptions::default());
        prop_assert_eq!(s.profiles.len(), 1);
        let p = &s.profiles[0];
        prop_assert!(p.closed);
        prop_assert!(!self_intersects(&p.points_2d, true));
        for c in [DVec2::ZERO, DVec2::new(w, 0.0), DVec2::new(w, h), DVec2::new(0.0, h)] {
            let d = p.points_2d.iter().map(|q| q.distance(c)).fold(f64::INFINITY, f64::min);
            // Thinning (2 cm cells) and smoothing round a corner by up to about two cells.
            prop_assert!(d < 0.045, "corner {} nearest vertex {}", c, d);
        }
        for q in &p.points_2d {
            prop_assert!(dist_to_curve(*q, &f) < 0.02, "vertex {} off by {}", q, dist_to_curve(*q, &f));
        }
    }
}

fn line_cloud(pieces: &[(f64, f64)], seed: u64, outliers_off: f64, outliers: usize) -> PointCloud {
    let plane = Plane::new(DVec3::ZERO, DVec3::Z).unwrap();
    let mut rng = Rng::new(seed);
    let mut pts = Vec::new();
    for &(a, b) in pieces {
        let n = ((b - a) / 0.005) as usize;
        for _ in 0..n {
            let x = rng.range(a, b);
            pts.push(plane.to_3d(DVec2::new(x, 0.003 * rng.normal())));
        }
    }
    for i in 0..outliers {
        let x = 0.2 + 3.6 * i as f64 / outliers as f64;
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        pts.push(DVec3::new(x, side * outliers_off, 0.0));
    }
    PointCloud::from_positions(pts)
}

fn horizontal() -> Plane {
    Plane::new(DVec3::ZERO, DVec3::Z).unwrap()
}

#[test]
fn small_gaps_are_bridged_and_large_gaps_split() {
    let o = SliceOptions::default();
    // Gaps of 0.08 m (< gap 0.15) are bridged: one open profile.
    let c = line_cloud(&[(0.0, 1.0), (1.08, 2.0), (2.08, 3.0)], 3, 0.0, 0);
    let s = one_section(&c, horizontal(), &o);
    assert_eq!(s.profiles.len(), 1);
    assert!(!s.profiles[0].closed);
    assert!((s.profiles[0].length() - 3.0).abs() < 0.05);
    // Gaps of 0.3 m split it: three profiles ordered left to right.
    let c = line_cloud(&[(0.0, 1.0), (1.3, 2.0), (2.3, 3.0)], 3, 0.0, 0);
    let s = one_section(&c, horizontal(), &o);
    assert_eq!(s.profiles.len(), 3);
    let xs: Vec<f64> = s.profiles.iter().map(|p| p.bbox_2d.min.x).collect();
    assert!(
        xs[0] < 0.05 && (xs[1] - 1.3).abs() < 0.05 && (xs[2] - 2.3).abs() < 0.05,
        "{xs:?}"
    );
    // A wider `gap` option bridges them again.
    let wide = SliceOptions {
        gap: 0.4,
        ..Default::default()
    };
    assert_eq!(one_section(&c, horizontal(), &wide).profiles.len(), 1);
}

#[test]
fn outliers_near_a_surface_are_rejected_and_isolated_ones_dropped() {
    // Outliers 8 cm off a dense line: within the gap, so only the density test keeps them out.
    let c = line_cloud(&[(0.0, 4.0)], 5, 0.08, 40);
    let s = one_section(&c, horizontal(), &SliceOptions::default());
    assert_eq!(s.profiles.len(), 1);
    assert!(s.rejected_points >= 35, "rejected {}", s.rejected_points);
    for q in &s.profiles[0].points_2d {
        assert!(q.y.abs() < 0.01, "vertex {q} pulled off the line");
    }
    // An outlier just beyond the end of the line: the density test keeps the profile's end on
    // the line; without it the path runs out to the outlier.
    let mut c2 = c.clone();
    c2.positions.push(DVec3::new(4.1, 0.08, 0.0));
    let s = one_section(&c2, horizontal(), &SliceOptions::default());
    let end = |s: &Section| {
        s.profiles
            .iter()
            .flat_map(|p| &p.points_2d)
            .map(|q| q.x)
            .fold(0.0, f64::max)
    };
    assert!(end(&s) < 4.01, "end {}", end(&s));
    let off = SliceOptions {
        outlier_k: 0,
        ..Default::default()
    };
    let s = one_section(&c2, horizontal(), &off);
    assert!(end(&s) > 4.05, "end {}", end(&s));
    // Isolated outliers far from everything form no profile.
    let c = line_cloud(&[(0.0, 4.0)], 5, 1.0, 40);
    let s = one_section(&c, horizontal(), &SliceOptions::default());
    assert_eq!(s.profiles.len(), 1);
}

#[test]
fn a_t_junction_gives_a_main_profile_and_a_branch() {
    let plane = horizontal();
    let mut rng = Rng::new(9);
    let mut pts = Vec::new();
    for _ in 0..1200 {
        pts.push(plane.to_3d(DVec2::new(rng.range(0.0, 6.0), 0.002 * rng.normal())));
    }
    for _ in 0..400 {
        pts.push(plane.to_3d(DVec2::new(3.0 + 0.002 * rng.normal(), rng.range(0.0, 2.0))));
    }
    let s = one_section(
        &PointCloud::from_positions(pts),
        plane,
        &SliceOptions::default(),
    );
    assert_eq!(s.profiles.len(), 2);
    let lens: Vec<f64> = s.profiles.iter().map(Profile::length).collect();
    let (long, short) = (lens[0].max(lens[1]), lens[0].min(lens[1]));
    assert!(long > 5.9 && long < 6.1, "{lens:?}"); // the 6 m bar
    assert!(short > 1.85 && short < 2.1, "{lens:?}"); // the 2 m stem, from the junction
}

#[test]
fn families_bucket_points_once_and_sections_are_deterministic() {
    // A cylinder of radius 2 sampled in rings: horizontal sections each give one closed circle.
    let mut rng = Rng::new(1);
    let mut pts = Vec::new();
    for _ in 0..60_000 {
        let th = rng.range(0.0, std::f64::consts::TAU);
        let r = 2.0 + 0.003 * rng.normal();
        pts.push(DVec3::new(r * th.cos(), r * th.sin(), rng.range(0.0, 3.0)));
    }
    let cloud = PointCloud::from_positions(pts);
    let planes = SectionPlanes::Family {
        axis: SectionAxis::Z,
        origin: DVec3::new(0.0, 0.0, 0.25),
        spacing: 0.5,
        range: SectionRange::Count(6),
    };
    let o = SliceOptions {
        slab_thickness: 0.04,
        fit: ProfileFit::Approximate { tolerance: 0.01 },
        ..Default::default()
    };
    let a = slice_cloud(&cloud, &planes, &o).unwrap();
    assert_eq!(a.len(), 6);
    for (i, s) in a.iter().enumerate() {
        assert_eq!(s.index, i);
        assert!((s.plane.origin.z - (0.25 + 0.5 * i as f64)).abs() < 1e-12);
        assert_eq!(s.profiles.len(), 1);
        let p = &s.profiles[0];
        assert!(p.closed);
        let c = p.curve.as_ref().unwrap();
        assert!(p.fit_max_deviation <= 0.01);
        // The fitted circle is closed and round.
        assert!(c.point(0.0).distance(c.point(1.0)) < 1e-9);
        for k in 0..20 {
            let q = c.point(k as f64 / 20.0);
            assert!((q.truncate().length() - 2.0).abs() < 0.015);
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = pool.install(|| slice_cloud(&cloud, &planes, &o).unwrap());
    assert_eq!(a, b);
    // Range form: offsets 0.25..=2.75 step 0.5 is the same family.
    let r = SectionPlanes::Family {
        axis: SectionAxis::Z,
        origin: DVec3::ZERO,
        spacing: 0.5,
        range: SectionRange::Between {
            from: 0.25,
            to: 2.75,
        },
    };
    assert_eq!(r.planes().unwrap().len(), 6);
}

#[test]
fn bad_inputs_give_errors() {
    let mut c = line_cloud(&[(0.0, 1.0)], 1, 0.0, 0);
    let p = SectionPlanes::Explicit(vec![horizontal()]);
    let bad = SliceOptions {
        slab_thickness: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        slice_cloud(&c, &p, &bad),
        Err(SliceError::Option {
            name: "slab_thickness",
            ..
        })
    ));
    let bad = SliceOptions {
        resolution: 1.0,
        ..Default::default()
    };
    assert!(matches!(
        slice_cloud(&c, &p, &bad),
        Err(SliceError::Option {
            name: "resolution",
            ..
        })
    ));
    assert!(matches!(
        slice_cloud(
            &c,
            &SectionPlanes::Explicit(vec![]),
            &SliceOptions::default()
        ),
        Err(SliceError::NoPlanes)
    ));
    let huge = SectionPlanes::Family {
        axis: SectionAxis::X,
        origin: DVec3::ZERO,
        spacing: 1e-9,
        range: SectionRange::Between { from: 0.0, to: 1e6 },
    };
    assert!(matches!(
        slice_cloud(&c, &huge, &SliceOptions::default()),
        Err(SliceError::TooManyPlanes { .. })
    ));
    let zero = SectionPlanes::Family {
        axis: SectionAxis::Normal(DVec3::ZERO),
        origin: DVec3::ZERO,
        spacing: 1.0,
        range: SectionRange::Count(3),
    };
    assert!(matches!(
        slice_cloud(&c, &zero, &SliceOptions::default()),
        Err(SliceError::DegeneratePlane { .. })
    ));
    c.positions[3].y = f64::NAN;
    assert_eq!(
        slice_cloud(&c, &p, &SliceOptions::default()),
        Err(SliceError::NonFinitePoint { index: 3 })
    );
    // An empty cloud slices into empty sections.
    let s = slice_cloud(&PointCloud::default(), &p, &SliceOptions::default()).unwrap();
    assert!(s[0].profiles.is_empty());
}

#[test]
fn selectors_pick_by_index_side_region_and_size() {
    let c = line_cloud(&[(0.0, 1.0), (1.5, 4.0)], 2, 0.0, 0);
    let s = one_section(&c, horizontal(), &SliceOptions::default());
    assert_eq!(s.profiles.len(), 2);
    assert_eq!(select_profiles(&s, &ProfileSelector::Index(1)), vec![1]);
    assert!(select_profiles(&s, &ProfileSelector::Index(7)).is_empty());
    assert_eq!(
        select_profiles(&s, &ProfileSelector::Side(Side::PlusX)),
        vec![1]
    );
    assert_eq!(
        select_profiles(&s, &ProfileSelector::Side(Side::MinusU)),
        vec![0]
    );
    assert_eq!(select_profiles(&s, &ProfileSelector::Longest), vec![1]);
    let region = montedoro_geom::Aabb::new(DVec3::new(-0.1, -0.1, -0.1), DVec3::new(1.2, 0.1, 0.1));
    assert_eq!(
        select_profiles(
            &s,
            &ProfileSelector::Region {
                region,
                whole: true
            }
        ),
        vec![0]
    );
    assert_eq!(select_profiles(&s, &ProfileSelector::All), vec![0, 1]);
}
