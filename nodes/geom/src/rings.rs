//! Planar polygon rings — an outer boundary with holes — as caps and cross-sections need them:
//! orientation (outer counter-clockwise, holes clockwise) and constrained Delaunay triangulation
//! (spade) of the region inside the outer ring and outside the holes.

use glam::DVec2;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Why rings cannot be triangulated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RingError {
    /// A ring has fewer than 3 distinct vertices or zero area.
    #[error("ring {ring} is degenerate")]
    DegenerateRing {
        /// Ring index (0 = outer).
        ring: usize,
    },
    /// Two vertices coincide, or rings cross or touch each other.
    #[error("ring {ring} crosses or touches another ring (vertex {vertex})")]
    Intersecting {
        /// Ring index (0 = outer).
        ring: usize,
        /// Vertex index in the ring.
        vertex: usize,
    },
    /// A coordinate is not finite.
    #[error("non-finite coordinate in ring {ring}")]
    NonFinite {
        /// Ring index.
        ring: usize,
    },
}

/// Signed area of a ring (positive when counter-clockwise).
pub fn signed_area(r: &[DVec2]) -> f64 {
    let n = r.len();
    let mut a = 0.0;
    for i in 0..n {
        a += r[i].perp_dot(r[(i + 1) % n]);
    }
    0.5 * a
}

/// Even-odd point-in-polygon test over several rings.
pub fn inside_even_odd(p: DVec2, rings: &[Vec<DVec2>]) -> bool {
    let mut inside = false;
    for r in rings {
        for i in 0..r.len() {
            let (a, b) = (r[i], r[(i + 1) % r.len()]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
    }
    inside
}

/// `outer` and `holes` with consecutive duplicates and a repeated closing vertex removed, the outer
/// ring counter-clockwise and the holes clockwise (the region is then on the left of every edge).
/// Input orientation does not matter.
pub fn orient_rings(outer: &[DVec2], holes: &[Vec<DVec2>]) -> Result<Vec<Vec<DVec2>>, RingError> {
    let mut rings = Vec::with_capacity(holes.len() + 1);
    for (ri, r) in std::iter::once(outer)
        .chain(holes.iter().map(Vec::as_slice))
        .enumerate()
    {
        if r.iter().any(|p| !p.is_finite()) {
            return Err(RingError::NonFinite { ring: ri });
        }
        let mut r = r.to_vec();
        r.dedup();
        if r.len() > 1 && r.first() == r.last() {
            r.pop();
        }
        let a = signed_area(&r);
        if r.len() < 3 || a.abs() < 1e-12 {
            return Err(RingError::DegenerateRing { ring: ri });
        }
        if (a > 0.0) != (ri == 0) {
            r.reverse();
        }
        rings.push(r);
    }
    Ok(rings)
}

/// Counter-clockwise triangles (indices into the concatenated `rings`) covering the region inside
/// the first ring and outside the others, by constrained Delaunay triangulation.
pub fn triangulate_rings(rings: &[Vec<DVec2>]) -> Result<Vec<[u32; 3]>, RingError> {
    let all: Vec<DVec2> = rings.iter().flatten().copied().collect();
    let n = all.len();
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut handles = Vec::with_capacity(n);
    for (ri, r) in rings.iter().enumerate() {
        for (vi, p) in r.iter().enumerate() {
            let h = cdt
                .insert(Point2::new(p.x, p.y))
                .map_err(|_| RingError::NonFinite { ring: ri })?;
            // A repeated point returns the existing vertex.
            if h.index() != handles.len() {
                return Err(RingError::Intersecting {
                    ring: ri,
                    vertex: vi,
                });
            }
            handles.push(h);
        }
    }
    let mut base = 0;
    for (ri, r) in rings.iter().enumerate() {
        for vi in 0..r.len() {
            let (a, b) = (handles[base + vi], handles[base + (vi + 1) % r.len()]);
            if cdt.try_add_constraint(a, b).len() != 1 {
                return Err(RingError::Intersecting {
                    ring: ri,
                    vertex: vi,
                });
            }
        }
        base += r.len();
    }
    let mut tris = Vec::new();
    for f in cdt.inner_faces() {
        let v = f.vertices().map(|v| v.fix().index());
        if v.iter().any(|&i| i >= n) {
            continue;
        }
        let p = v.map(|i| all[i]);
        if !inside_even_odd((p[0] + p[1] + p[2]) / 3.0, rings) {
            continue;
        }
        let t = v.map(|i| i as u32);
        tris.push(if (p[1] - p[0]).perp_dot(p[2] - p[0]) > 0.0 {
            t
        } else {
            [t[0], t[2], t[1]]
        });
    }
    Ok(tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_with_a_hole_covers_its_area() {
        let sq = |s: f64| {
            vec![
                DVec2::new(-s, -s),
                DVec2::new(s, -s),
                DVec2::new(s, s),
                DVec2::new(-s, s),
            ]
        };
        let rings = orient_rings(&sq(2.0), &[sq(1.0)]).expect("rings");
        assert!(signed_area(&rings[0]) > 0.0 && signed_area(&rings[1]) < 0.0);
        let tris = triangulate_rings(&rings).expect("cdt");
        let all: Vec<DVec2> = rings.iter().flatten().copied().collect();
        let area: f64 = tris
            .iter()
            .map(|t| {
                0.5 * (all[t[1] as usize] - all[t[0] as usize])
                    .perp_dot(all[t[2] as usize] - all[t[0] as usize])
            })
            .sum();
        assert!((area - 12.0).abs() < 1e-12, "{area}");
        let bad = [DVec2::ZERO, DVec2::X, DVec2::new(2.0, 0.0)];
        assert_eq!(
            orient_rings(&bad, &[]),
            Err(RingError::DegenerateRing { ring: 0 })
        );
    }
}
