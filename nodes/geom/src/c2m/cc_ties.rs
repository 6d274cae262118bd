//! CloudCompare-compatible choice among equidistant triangles.
//!
//! When a point's closest feature is an edge or vertex shared by triangles whose planes disagree
//! about the point's side, the C2M sign depends on which of those triangles wins the tie.
//! CloudCompare 2.11 keeps the first triangle it tests (strictly smaller distances replace it),
//! and the test order comes from its octree search:
//!
//! - the octree cube is the union of the cloud's and the mesh's boxes, made cubic around its
//!   centre and enlarged by 1 %, split into `2^level` cells per axis;
//! - each triangle is listed in every cell it overlaps (cells of its box, filtered by a
//!   triangle–box overlap test when it spans more than one), in triangle order;
//! - for a point in cell `c`, rings of cells at Chebyshev distance 0, 1, 2, … from `c` are
//!   scanned in (x, y, z) order; each triangle is gathered once, at its first cell, and each
//!   ring's triangles are tested from the last gathered to the first.
//!
//! So among tied triangles the winner is the one met in the nearest ring; within a ring, the one
//! whose first cell comes last in (x, y, z) order; within a cell, the highest index. This was
//! checked against CloudCompare 2.11.3's output on every ambiguous point of the Sceaux castle SfM
//! cloud at octree levels 6, 8 and 9 (`tests/interop/test_c2m_cloudcompare.py`).

use crate::Aabb;
use glam::{DVec3, IVec3};

/// Octree grid of CloudCompare's C2M at one level.
#[derive(Debug, Clone, Copy)]
pub(super) struct CcGrid {
    min: DVec3,
    cell: f64,
    cells: i32,
}

impl CcGrid {
    /// The grid for the union box of cloud and mesh at `level` (1..=10).
    pub(super) fn new(union: Aabb, level: u8) -> Self {
        let size = union.size();
        let edge = size.x.max(size.y).max(size.z) * 1.01;
        let min = (union.min + union.max - DVec3::splat(edge)) * 0.5;
        let cells = 1i32 << level.clamp(1, 10);
        let cell = (edge / f64::from(cells)).max(f64::MIN_POSITIVE);
        Self { min, cell, cells }
    }

    /// Cell holding `p` (clamped into the grid).
    pub(super) fn cell_of(&self, p: DVec3) -> IVec3 {
        let t = ((p - self.min) / self.cell).floor();
        let c = |v: f64| (v as i64).clamp(0, i64::from(self.cells - 1)) as i32;
        IVec3::new(c(t.x), c(t.y), c(t.z))
    }

    /// Cells the triangle `tri` is listed in.
    fn cells_of(&self, tri: &[DVec3; 3]) -> Vec<IVec3> {
        let c = tri.map(|p| self.cell_of(p));
        let lo = c[0].min(c[1]).min(c[2]);
        let hi = c[0].max(c[1]).max(c[2]);
        let mut out = Vec::new();
        let single = lo == hi;
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    let cell = IVec3::new(x, y, z);
                    let centre = self.min + (cell.as_dvec3() + 0.5) * self.cell;
                    if single || tri_box_overlap(centre, 0.5 * self.cell, tri) {
                        out.push(cell);
                    }
                }
            }
        }
        out
    }

    /// Order key of a tied triangle for a point in cell `pc`: smaller wins.
    pub(super) fn tie_key(&self, pc: IVec3, tri: &[DVec3; 3], index: u32) -> (i32, [i32; 3], i64) {
        let cells = self.cells_of(tri);
        let ring = |c: &IVec3| (*c - pc).abs().max_element();
        let r = cells.iter().map(ring).min().unwrap_or(i32::MAX);
        let first = cells
            .iter()
            .filter(|c| ring(c) == r)
            .map(|c| [c.x, c.y, c.z])
            .min()
            .unwrap_or([i32::MAX; 3]);
        (r, [-first[0], -first[1], -first[2]], -i64::from(index))
    }
}

/// Separating-axis triangle/axis-aligned-box overlap test (Akenine-Möller): the box is centred at
/// `c` with half size `h` on every axis.
fn tri_box_overlap(c: DVec3, h: f64, tri: &[DVec3; 3]) -> bool {
    let v = tri.map(|p| p - c);
    let lo = v[0].min(v[1]).min(v[2]);
    let hi = v[0].max(v[1]).max(v[2]);
    if lo.max_element() > h || hi.min_element() < -h {
        return false;
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    let n = e[0].cross(e[1]);
    if n.dot(v[0]).abs() > h * n.abs().element_sum() {
        return false;
    }
    for ed in e {
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            let a = axis.cross(ed);
            let p = v.map(|x| x.dot(a));
            let r = h * a.abs().element_sum();
            if p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_test_separates_and_touches() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!(tri_box_overlap(DVec3::splat(0.25), 0.25, &tri));
        assert!(!tri_box_overlap(DVec3::new(0.9, 0.9, 0.0), 0.1, &tri));
        assert!(!tri_box_overlap(DVec3::new(0.25, 0.25, 1.0), 0.25, &tri));
    }

    #[test]
    fn nearer_ring_then_later_cell_then_higher_index_wins() {
        let grid = CcGrid::new(
            Aabb {
                min: DVec3::ZERO,
                max: DVec3::splat(8.0),
            },
            3,
        );
        let pc = grid.cell_of(DVec3::splat(0.5));
        let near = [
            DVec3::splat(0.6),
            DVec3::splat(0.7),
            DVec3::new(0.6, 0.7, 0.6),
        ];
        let far = [
            DVec3::splat(5.5),
            DVec3::splat(5.6),
            DVec3::new(5.5, 5.6, 5.5),
        ];
        assert!(grid.tie_key(pc, &near, 1) < grid.tie_key(pc, &far, 0));
        assert!(grid.tie_key(pc, &near, 7) < grid.tie_key(pc, &near, 3));
    }
}
