//! Shared proptest strategies: random clamped (rational) curves and surfaces.

#![allow(dead_code)] // Each test file uses a different subset.

use glam::DVec3;
use montedoro_nurbs::{NurbsCurve, NurbsSurface};
use proptest::prelude::*;

/// A clamped knot vector for `count` control points of degree `p` on [0, 1], with random interior knots
/// (some repeated, multiplicity at most `p`).
pub fn knot_vector(p: usize, count: usize, raw: &[f64], repeat: &[bool]) -> Vec<f64> {
    let inner = count - p - 1;
    // Gaps between interior knots; a repeat flag makes a zero gap (multiplicity at most p).
    let mut gaps = Vec::with_capacity(inner);
    let mut run = 1;
    for i in 0..inner {
        if i > 0 && repeat.get(i).copied().unwrap_or(false) && run < p {
            gaps.push(0.0);
            run += 1;
        } else {
            gaps.push(0.05 + raw.get(i).copied().unwrap_or(0.5));
            run = 1;
        }
    }
    let total: f64 = gaps.iter().sum::<f64>() + 0.3;
    let mut k = vec![0.0; p + 1];
    let mut acc = 0.0;
    for g in gaps {
        acc += g;
        k.push(acc / total);
    }
    k.extend(std::iter::repeat_n(1.0, p + 1));
    k
}

prop_compose! {
    /// A random clamped curve of degree 1..=5, rational or not, with coordinates in [-10, 10].
    pub fn arb_curve()(p in 1usize..=5, extra in 0usize..8, rational in any::<bool>())
        (p in Just(p), count in Just(p + 1 + extra), rational in Just(rational),
         raw in prop::collection::vec(0.0f64..1.0, extra),
         rep in prop::collection::vec(any::<bool>(), extra),
         pts in prop::collection::vec((-10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0), p + 1 + extra),
         ws in prop::collection::vec(0.3f64..3.0, p + 1 + extra)) -> NurbsCurve {
        let knots = knot_vector(p, count, &raw, &rep);
        let pts = pts.into_iter().map(|(x, y, z)| DVec3::new(x, y, z)).collect();
        NurbsCurve::new(p, knots, pts, rational.then_some(ws)).expect("valid random curve")
    }
}

prop_compose! {
    /// A random clamped surface of degrees 1..=4 in each direction, rational or not.
    pub fn arb_surface()(pu in 1usize..=4, pv in 1usize..=4, eu in 0usize..4, ev in 0usize..4, rational in any::<bool>())
        (pu in Just(pu), pv in Just(pv), cu in Just(pu + 1 + eu), cv in Just(pv + 1 + ev), rational in Just(rational),
         ru in prop::collection::vec(0.0f64..1.0, eu), rv in prop::collection::vec(0.0f64..1.0, ev),
         pts in prop::collection::vec((-10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0), (pu + 1 + eu) * (pv + 1 + ev)),
         ws in prop::collection::vec(0.3f64..3.0, (pu + 1 + eu) * (pv + 1 + ev))) -> NurbsSurface {
        let ku = knot_vector(pu, cu, &ru, &[]);
        let kv = knot_vector(pv, cv, &rv, &[]);
        let pts = pts.into_iter().map(|(x, y, z)| DVec3::new(x, y, z)).collect();
        NurbsSurface::new(pu, pv, ku, kv, pts, cu, cv, rational.then_some(ws)).expect("valid random surface")
    }
}

/// Largest distance between two curves sampled at `n + 1` parameters of the domain of `a` (mapped onto `b`'s).
pub fn curve_distance(a: &NurbsCurve, b: &NurbsCurve, n: usize) -> f64 {
    let (a0, a1) = a.domain();
    let (b0, b1) = b.domain();
    (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            a.point(a0 + t * (a1 - a0))
                .distance(b.point(b0 + t * (b1 - b0)))
        })
        .fold(0.0, f64::max)
}
