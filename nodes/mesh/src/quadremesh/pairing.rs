//! Field-aligned triangle pairing: every interior, non-feature edge whose two triangles form a
//! convex, nearly planar quad whose sides follow the orientation field is a candidate; a
//! greedy matching by score is then grown by short augmenting paths, so few triangles are left.
//! The quad keeps the winding of its triangles, so orientation is preserved.

use glam::DVec3;
use std::collections::{HashSet, VecDeque};

use super::field::{OrientationField, compat};
use super::work::key;

/// Triangles an augmenting-path search from one free triangle may reach. Large: a free
/// triangle's nearest partner is often tens of pairs away (with 64, twice as many triangles
/// were left on the bunny), and the searches that find nothing are few.
const AUGMENT_VISITS: usize = 16_384;

/// A candidate pair of triangles and the quad they make.
struct Candidate {
    f1: u32,
    f2: u32,
    quad: [u32; 4],
    score: f64,
}

/// Result of pairing: quads and the triangles left alone.
pub(crate) struct Paired {
    pub quads: Vec<[u32; 4]>,
    pub tris: Vec<[u32; 3]>,
}

fn quad_score(p: [DVec3; 4], field: &OrientationField, ids: [u32; 4]) -> Option<f64> {
    // Newell normal.
    let mut nrm = DVec3::ZERO;
    for i in 0..4 {
        nrm += p[i].cross(p[(i + 1) % 4]);
    }
    let nrm = nrm.normalize_or_zero();
    if nrm == DVec3::ZERO {
        return None;
    }
    let mut corner = 0.0;
    for i in 0..4 {
        let a = p[(i + 3) % 4] - p[i];
        let b = p[(i + 1) % 4] - p[i];
        let (la, lb) = (a.length(), b.length());
        if la <= 0.0 || lb <= 0.0 {
            return None;
        }
        // Convex: the corner turns the same way as the quad normal.
        if b.cross(a).dot(nrm) <= 0.05 * la * lb {
            return None;
        }
        corner += (a.dot(b) / (la * lb)).abs();
    }
    let corner = corner / 4.0;
    // Field at the quad: compatible average of the corner directions.
    let v0 = ids[0] as usize;
    let mut o = (field.dir[v0] - nrm * nrm.dot(field.dir[v0])).normalize_or_zero();
    let mut sum = o;
    for &v in &ids[1..] {
        let v = v as usize;
        sum += compat(o, nrm, field.dir[v], field.normal[v]);
        o = (sum - nrm * nrm.dot(sum)).normalize_or_zero();
    }
    if o == DVec3::ZERO {
        return Some(1.0 - corner);
    }
    let o2 = nrm.cross(o);
    let mut align = 0.0;
    for i in 0..4 {
        let e = (p[(i + 1) % 4] - p[i]).normalize_or_zero();
        let a = e.dot(o).abs().max(e.dot(o2).abs());
        align += (a - std::f64::consts::FRAC_1_SQRT_2) / (1.0 - std::f64::consts::FRAC_1_SQRT_2);
    }
    let align = align / 4.0;
    Some(0.6 * align + 0.4 * (1.0 - corner))
}

/// Widest corner a quad may have between two feature edges, as its cosine (150°).
const WIDE_FEATURE_CORNER_COS: f64 = -0.866;

/// Whether the quad has a corner between two of its sides that are both feature edges and
/// turn by more than [`WIDE_FEATURE_CORNER_COS`] there. Such a corner stays where it is (a
/// corner vertex, or features sliding along their lines), so relaxation cannot open it, and
/// after the splits one quad would span the whole wide angle of the boundary or crease, where
/// any bend of the line makes it fold (the bunny's holes: two folds, cleared only by two more
/// whole runs). Left unpaired, its triangles give the corner two faces.
fn spans_a_wide_feature_corner(p: &[DVec3; 4], ids: &[u32; 4], feat: &HashSet<(u32, u32)>) -> bool {
    (0..4).any(|i| {
        let (prev, next) = ((i + 3) % 4, (i + 1) % 4);
        feat.contains(&key(ids[prev], ids[i]))
            && feat.contains(&key(ids[i], ids[next]))
            && (p[prev] - p[i])
                .normalize_or_zero()
                .dot((p[next] - p[i]).normalize_or_zero())
                < WIDE_FEATURE_CORNER_COS
    })
}

/// Pairs the triangles of a manifold, consistently oriented mesh.
pub(crate) fn pair_triangles(
    pos: &[DVec3],
    tris: &[[u32; 3]],
    feat: &HashSet<(u32, u32)>,
    field: &OrientationField,
) -> Paired {
    // Directed half-edges sorted by (from, to) to find twins.
    let mut half: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(tris.len() * 3);
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            half.push((t[k], t[(k + 1) % 3], f as u32, k as u8));
        }
    }
    half.sort_unstable();
    let mut cands: Vec<Candidate> = Vec::new();
    for &(a, b, f1, k1) in &half {
        if a > b || feat.contains(&key(a, b)) {
            continue;
        }
        let Ok(j) = half.binary_search_by(|h| (h.0, h.1).cmp(&(b, a))) else {
            continue;
        };
        let (_, _, f2, k2) = half[j];
        if f2 == f1 {
            continue;
        }
        let c = tris[f1 as usize][(k1 as usize + 2) % 3];
        let d = tris[f2 as usize][(k2 as usize + 2) % 3];
        if c == d {
            continue;
        }
        let [pa, pb, pc, pd] = [a, b, c, d].map(|v| pos[v as usize]);
        let n1 = (pb - pa).cross(pc - pa).normalize_or_zero();
        let n2 = (pa - pb).cross(pd - pb).normalize_or_zero();
        if n1.dot(n2) < 0.5 {
            continue;
        }
        let quad = [b, c, a, d];
        let qp = [pb, pc, pa, pd];
        if spans_a_wide_feature_corner(&qp, &quad, feat) {
            continue;
        }
        if let Some(score) = quad_score(qp, field, quad) {
            cands.push(Candidate {
                f1: f1.min(f2),
                f2: f1.max(f2),
                quad,
                score,
            });
        }
    }
    let nf = tris.len();
    let mut by_face: Vec<Vec<u32>> = vec![Vec::new(); nf];
    for (i, c) in cands.iter().enumerate() {
        by_face[c.f1 as usize].push(i as u32);
        by_face[c.f2 as usize].push(i as u32);
    }
    let mut order: Vec<u32> = (0..cands.len() as u32).collect();
    order.sort_by(|&x, &y| {
        cands[y as usize]
            .score
            .total_cmp(&cands[x as usize].score)
            .then(x.cmp(&y))
    });
    const FREE: u32 = u32::MAX;
    let mut mate = vec![FREE; nf];
    for &ci in &order {
        let c = &cands[ci as usize];
        if c.score < 0.25 {
            break;
        }
        if mate[c.f1 as usize] == FREE && mate[c.f2 as usize] == FREE {
            mate[c.f1 as usize] = c.f2;
            mate[c.f2 as usize] = c.f1;
        }
    }
    // Augmenting paths of bounded size from every free triangle.
    let other = |ci: u32, f: u32| {
        let c = &cands[ci as usize];
        if c.f1 == f { c.f2 } else { c.f1 }
    };
    let mut stamp = vec![u32::MAX; nf];
    let mut prev_odd = vec![FREE; nf];
    let mut prev_even = vec![FREE; nf];
    let mut queue = VecDeque::new();
    for root in 0..nf as u32 {
        if mate[root as usize] != FREE || by_face[root as usize].is_empty() {
            continue;
        }
        queue.clear();
        queue.push_back(root);
        stamp[root as usize] = root;
        let mut visited = 0;
        let mut found: Option<(u32, u32)> = None;
        'bfs: while let Some(x) = queue.pop_front() {
            for &ci in &by_face[x as usize] {
                let y = other(ci, x);
                if stamp[y as usize] == root || mate[x as usize] == y {
                    continue;
                }
                stamp[y as usize] = root;
                prev_even[y as usize] = x;
                if mate[y as usize] == FREE {
                    found = Some((x, y));
                    break 'bfs;
                }
                let z = mate[y as usize];
                if stamp[z as usize] == root {
                    continue;
                }
                stamp[z as usize] = root;
                prev_odd[z as usize] = y;
                queue.push_back(z);
                visited += 1;
                if visited > AUGMENT_VISITS {
                    break 'bfs;
                }
            }
        }
        if let Some((mut x, mut y)) = found {
            loop {
                let old = prev_odd[x as usize];
                mate[x as usize] = y;
                mate[y as usize] = x;
                if x == root {
                    break;
                }
                y = old;
                x = prev_even[y as usize];
            }
        }
    }
    let mut quads = Vec::new();
    let mut out_tris = Vec::new();
    for f in 0..nf as u32 {
        let m = mate[f as usize];
        if m == FREE {
            out_tris.push(tris[f as usize]);
        } else if f < m {
            let ci = by_face[f as usize]
                .iter()
                .copied()
                .find(|&ci| other(ci, f) == m);
            match ci {
                Some(ci) => quads.push(cands[ci as usize].quad),
                None => {
                    out_tris.push(tris[f as usize]);
                    out_tris.push(tris[m as usize]);
                }
            }
        }
    }
    Paired {
        quads,
        tris: out_tris,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_spanning_a_wide_feature_corner_is_refused() {
        // Corner 0 lies between two feature sides: at 90° it is fine, at 160° it is not.
        let feat: HashSet<(u32, u32)> = [key(3, 0), key(0, 1)].into_iter().collect();
        let ids = [0, 1, 2, 3];
        let at = |deg: f64| {
            let a = deg.to_radians();
            [
                DVec3::ZERO,
                DVec3::X,
                DVec3::new(0.5 + 0.5 * a.cos(), 0.5 + 0.5 * a.sin().max(0.5), 0.0),
                DVec3::new(a.cos(), a.sin(), 0.0),
            ]
        };
        assert!(!spans_a_wide_feature_corner(&at(90.0), &ids, &feat));
        assert!(spans_a_wide_feature_corner(&at(160.0), &ids, &feat));
        // Without both sides on features the corner may be wide.
        let one: HashSet<(u32, u32)> = [key(0, 1)].into_iter().collect();
        assert!(!spans_a_wide_feature_corner(&at(160.0), &ids, &one));
    }
}
