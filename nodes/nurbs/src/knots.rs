//! Knot vector validation, clamping checks and the homogeneous-coordinate knot algorithms shared by curves and
//! surfaces: knot insertion (A5.1), knot refinement (A5.4) and degree elevation (A5.9).

use crate::{MAX_DEGREE, NurbsError};
use glam::{DVec3, DVec4};

/// Checks a knot vector for `count` control points of degree `degree`: length `count + degree + 1`, finite,
/// non-decreasing, every multiplicity at most `degree + 1`, non-empty domain `[knots[p], knots[count]]`.
pub fn validate_knots(knots: &[f64], degree: usize, count: usize) -> Result<(), NurbsError> {
    if degree == 0 || degree > MAX_DEGREE {
        return Err(NurbsError::InvalidDegree {
            degree,
            max: MAX_DEGREE,
        });
    }
    if count < degree + 1 {
        return Err(NurbsError::TooFewControlPoints { count, degree });
    }
    let expected = count + degree + 1;
    if knots.len() != expected {
        return Err(NurbsError::KnotCount {
            expected,
            found: knots.len(),
        });
    }
    let mut run_start = 0;
    for (i, &k) in knots.iter().enumerate() {
        if !k.is_finite() {
            return Err(NurbsError::NonFiniteKnot { index: i });
        }
        if i > 0 {
            if k < knots[i - 1] {
                return Err(NurbsError::DecreasingKnots { index: i });
            }
            if k != knots[run_start] {
                run_start = i;
            }
        }
        let multiplicity = i + 1 - run_start;
        if multiplicity > degree + 1 {
            return Err(NurbsError::KnotMultiplicity {
                index: run_start,
                multiplicity,
                max: degree + 1,
            });
        }
    }
    let (start, end) = (knots[degree], knots[count]);
    if end <= start {
        return Err(NurbsError::EmptyDomain { start, end });
    }
    Ok(())
}

/// Checks that every point is finite.
pub(crate) fn validate_points(points: &[DVec3]) -> Result<(), NurbsError> {
    match points.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(NurbsError::NonFinitePoint { index }),
        None => Ok(()),
    }
}

/// Checks weights: one per control point, finite and positive.
pub(crate) fn validate_weights(weights: &[f64], count: usize) -> Result<(), NurbsError> {
    if weights.len() != count {
        return Err(NurbsError::WeightCount {
            expected: count,
            found: weights.len(),
        });
    }
    for (index, &value) in weights.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(NurbsError::InvalidWeight { index, value });
        }
    }
    Ok(())
}

/// True when the first and last knot values each repeat `degree + 1` times.
pub fn is_clamped(knots: &[f64], degree: usize) -> bool {
    let m = knots.len();
    m >= 2 * (degree + 1)
        && knots[..=degree].iter().all(|&k| k == knots[0])
        && knots[m - degree - 1..].iter().all(|&k| k == knots[m - 1])
}

/// Multiplicity of the value `u` in `knots` (exact comparison).
pub fn multiplicity(knots: &[f64], u: f64) -> usize {
    knots.iter().filter(|&&k| k == u).count()
}

/// Converts points and optional weights to homogeneous `(w x, w y, w z, w)`.
pub(crate) fn to_homogeneous(points: &[DVec3], weights: Option<&[f64]>) -> Vec<DVec4> {
    match weights {
        Some(w) => points
            .iter()
            .zip(w)
            .map(|(p, &w)| (*p * w).extend(w))
            .collect(),
        None => points.iter().map(|p| p.extend(1.0)).collect(),
    }
}

/// Splits homogeneous points back into points and weights (`None` when `rational` is false).
pub(crate) fn from_homogeneous(pw: &[DVec4], rational: bool) -> (Vec<DVec3>, Option<Vec<f64>>) {
    let pts = pw.iter().map(|q| q.truncate() / q.w).collect();
    let w = rational.then(|| pw.iter().map(|q| q.w).collect());
    (pts, w)
}

/// Inserts `u` `r` times into a degree-`p` B-spline with homogeneous control points `pw` (A5.1).
/// Preconditions (checked by callers): `u` inside the domain, `multiplicity(u) + r <= p`.
pub(crate) fn insert_knot(
    p: usize,
    knots: &[f64],
    pw: &[DVec4],
    u: f64,
    r: usize,
) -> (Vec<f64>, Vec<DVec4>) {
    let np = pw.len() - 1;
    let k = crate::basis::find_span(np, p, u, knots);
    let s = multiplicity(knots, u);
    let mut uq = Vec::with_capacity(knots.len() + r);
    uq.extend_from_slice(&knots[..=k]);
    uq.extend(std::iter::repeat_n(u, r));
    uq.extend_from_slice(&knots[k + 1..]);
    let mut qw = vec![DVec4::ZERO; pw.len() + r];
    qw[..=k - p].copy_from_slice(&pw[..=k - p]);
    qw[(k - s + r)..=(np + r)].copy_from_slice(&pw[(k - s)..=np]);
    let mut rw: Vec<DVec4> = (0..=p - s).map(|i| pw[k - p + i]).collect();
    let mut l = k - p;
    for j in 1..=r {
        l = k - p + j;
        for i in 0..=(p - j - s) {
            let alpha = (u - knots[l + i]) / (knots[i + k + 1] - knots[l + i]);
            rw[i] = alpha * rw[i + 1] + (1.0 - alpha) * rw[i];
        }
        qw[l] = rw[0];
        qw[k + r - j - s] = rw[p - j - s];
    }
    if l + 1 < k - s {
        qw[(l + 1)..(k - s)].copy_from_slice(&rw[1..(k - s - l)]);
    }
    (uq, qw)
}

/// Refines the knot vector by inserting the sorted values `x` (A5.4). Values must lie in the domain.
pub(crate) fn refine_knots(
    p: usize,
    knots: &[f64],
    pw: &[DVec4],
    x: &[f64],
) -> (Vec<f64>, Vec<DVec4>) {
    if x.is_empty() {
        return (knots.to_vec(), pw.to_vec());
    }
    let n = pw.len() - 1;
    let m = n + p + 1;
    let r = x.len() - 1;
    let a = crate::basis::find_span(n, p, x[0], knots);
    let b = crate::basis::find_span(n, p, x[r], knots) + 1;
    let mut qw = vec![DVec4::ZERO; n + r + 2];
    let mut ub = vec![0.0; m + r + 2];
    qw[..=a - p].copy_from_slice(&pw[..=a - p]);
    for j in (b - 1)..=n {
        qw[j + r + 1] = pw[j];
    }
    ub[..=a].copy_from_slice(&knots[..=a]);
    for j in (b + p)..=m {
        ub[j + r + 1] = knots[j];
    }
    let mut i = b + p - 1;
    let mut k = b + p + r;
    for j in (0..=r).rev() {
        while x[j] <= knots[i] && i > a {
            qw[k - p - 1] = pw[i - p - 1];
            ub[k] = knots[i];
            k -= 1;
            i -= 1;
        }
        qw[k - p - 1] = qw[k - p];
        for l in 1..=p {
            let ind = k - p + l;
            let alfa = ub[k + l] - x[j];
            if alfa.abs() == 0.0 {
                qw[ind - 1] = qw[ind];
            } else {
                let alfa = alfa / (ub[k + l] - knots[i - p + l]);
                qw[ind - 1] = alfa * qw[ind - 1] + (1.0 - alfa) * qw[ind];
            }
        }
        ub[k] = x[j];
        k = k.saturating_sub(1);
    }
    (ub, qw)
}

/// Elevates the degree of a clamped degree-`p` B-spline by `t` (A5.9). Returns the new knots and control points.
#[allow(clippy::explicit_counter_loop)] // Kept in the book's form (A5.9) to stay checkable.
pub(crate) fn elevate_degree(
    p: usize,
    knots: &[f64],
    pw: &[DVec4],
    t: usize,
) -> (Vec<f64>, Vec<DVec4>) {
    if t == 0 {
        return (knots.to_vec(), pw.to_vec());
    }
    let n = pw.len() - 1;
    let m = n + p + 1;
    let ph = p + t;
    let ph2 = ph / 2;
    let binom = crate::basis::binomial;
    // Bezier degree elevation coefficients.
    let mut bezalfs = vec![vec![0.0; p + 1]; ph + 1];
    bezalfs[0][0] = 1.0;
    bezalfs[ph][p] = 1.0;
    for i in 1..=ph2 {
        let inv = 1.0 / binom(ph, i);
        let mpi = p.min(i);
        for j in i.saturating_sub(t)..=mpi {
            bezalfs[i][j] = inv * binom(p, j) * binom(t, i - j);
        }
    }
    for i in (ph2 + 1)..ph {
        let mpi = p.min(i);
        for j in i.saturating_sub(t)..=mpi {
            bezalfs[i][j] = bezalfs[ph - i][p - j];
        }
    }
    let distinct = 1 + knots.windows(2).filter(|w| w[1] > w[0]).count();
    let cap_q = pw.len() + t * distinct + 1;
    let mut qw = vec![DVec4::ZERO; cap_q];
    let mut uh = vec![0.0; cap_q + ph + 2];
    let mut bpts = vec![DVec4::ZERO; p + 1];
    let mut ebpts = vec![DVec4::ZERO; ph + 1];
    let mut next_bpts = vec![DVec4::ZERO; p.max(1)];
    let mut alfs = vec![0.0; p.max(1)];
    let mut mh = ph;
    let mut kind = ph + 1;
    let mut r: isize = -1;
    let mut a = p;
    let mut b = p + 1;
    let mut cind = 1;
    let mut ua = knots[0];
    qw[0] = pw[0];
    for v in uh.iter_mut().take(ph + 1) {
        *v = ua;
    }
    bpts.copy_from_slice(&pw[..=p]);
    while b < m {
        let i0 = b;
        while b < m && knots[b] == knots[b + 1] {
            b += 1;
        }
        let mul = b - i0 + 1;
        mh += mul + t;
        let ub = knots[b];
        let oldr = r;
        r = p as isize - mul as isize;
        let lbz = if oldr > 0 {
            ((oldr + 2) / 2) as usize
        } else {
            1
        };
        let rbz = if r > 0 {
            ph - ((r + 1) / 2) as usize
        } else {
            ph
        };
        if r > 0 {
            let numer = ub - ua;
            for k in ((mul + 1)..=p).rev() {
                alfs[k - mul - 1] = numer / (knots[a + k] - ua);
            }
            for j in 1..=(r as usize) {
                let save = r as usize - j;
                let s = mul + j;
                for k in (s..=p).rev() {
                    bpts[k] = alfs[k - s] * bpts[k] + (1.0 - alfs[k - s]) * bpts[k - 1];
                }
                next_bpts[save] = bpts[p];
            }
        }
        for i in lbz..=ph {
            ebpts[i] = DVec4::ZERO;
            let mpi = p.min(i);
            for j in i.saturating_sub(t)..=mpi {
                ebpts[i] += bezalfs[i][j] * bpts[j];
            }
        }
        if oldr > 1 {
            let oldr = oldr as usize;
            let mut first = kind - 2;
            let mut last = kind;
            let den = ub - ua;
            let bet = (ub - uh[kind - 1]) / den;
            for tr in 1..oldr {
                let mut i = first;
                let mut j = last;
                let mut kj = j as isize - kind as isize + 1;
                while j as isize - i as isize > tr as isize {
                    if i < cind {
                        let alf = (ub - uh[i]) / (ua - uh[i]);
                        qw[i] = alf * qw[i] + (1.0 - alf) * qw[i - 1];
                    }
                    if j >= lbz {
                        let kju = kj as usize;
                        if j as isize - tr as isize <= kind as isize - ph as isize + oldr as isize {
                            let gam = (ub - uh[j - tr]) / den;
                            ebpts[kju] = gam * ebpts[kju] + (1.0 - gam) * ebpts[kju + 1];
                        } else {
                            ebpts[kju] = bet * ebpts[kju] + (1.0 - bet) * ebpts[kju + 1];
                        }
                    }
                    i += 1;
                    j -= 1;
                    kj -= 1;
                }
                first -= 1;
                last += 1;
            }
        }
        if a != p {
            for _ in 0..(ph as isize - oldr) {
                uh[kind] = ua;
                kind += 1;
            }
        }
        for j in lbz..=rbz {
            qw[cind] = ebpts[j];
            cind += 1;
        }
        if b < m {
            let ru = r.max(0) as usize;
            bpts[..ru].copy_from_slice(&next_bpts[..ru]);
            for j in ru..=p {
                bpts[j] = pw[b - p + j];
            }
            a = b;
            b += 1;
            ua = ub;
        } else {
            for i in 0..=ph {
                uh[kind + i] = ub;
            }
        }
    }
    let nh = mh - ph - 1;
    qw.truncate(nh + 1);
    uh.truncate(nh + ph + 2);
    (uh, qw)
}
