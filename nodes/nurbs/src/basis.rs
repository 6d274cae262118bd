//! B-spline basis functions: knot span search (A2.1), basis values (A2.2) and derivatives (A2.3) from The NURBS Book.

use crate::MAX_DEGREE;

/// Scratch size for stack arrays of basis values.
pub(crate) const MAXP1: usize = MAX_DEGREE + 1;

/// Finds the knot span index `s` with `knots[s] <= u < knots[s+1]` for `u` in the domain `[knots[p], knots[n+1]]`,
/// where `n + 1` is the number of control points. The end `u = knots[n+1]` maps to the last non-empty span.
/// Values outside the domain are clamped to it; a NaN `u` returns some valid span (the result is NaN anyway).
pub fn find_span(n: usize, p: usize, u: f64, knots: &[f64]) -> usize {
    if u >= knots[n + 1] {
        // Last non-empty span ending at knots[n+1].
        let mut s = n;
        while s > p && knots[s] >= knots[n + 1] {
            s -= 1;
        }
        return s;
    }
    if u <= knots[p] {
        let mut s = p;
        while s < n && knots[s + 1] <= knots[p] {
            s += 1;
        }
        return s;
    }
    let (mut low, mut high) = (p, n + 1);
    let mut mid = (low + high) / 2;
    // Invariant: knots[low] <= u < knots[high]. NaN fails every comparison and exits at once.
    while high - low > 1 {
        if u < knots[mid] {
            high = mid;
        } else if u >= knots[mid] {
            low = mid;
        } else {
            break;
        }
        mid = (low + high) / 2;
    }
    low
}

/// Evaluates the `p + 1` non-zero basis functions `N[span-p..=span]` at `u` into `out[0..=p]` (A2.2).
pub fn basis_funs(span: usize, u: f64, p: usize, knots: &[f64], out: &mut [f64]) {
    let mut left = [0.0; MAXP1];
    let mut right = [0.0; MAXP1];
    out[0] = 1.0;
    for j in 1..=p {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            let denom = right[r + 1] + left[j - r];
            let temp = if denom == 0.0 { 0.0 } else { out[r] / denom };
            out[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        out[j] = saved;
    }
}

/// Basis function derivatives (A2.3): `ders[k][j]` is the `k`-th derivative of `N[span-p+j]` at `u`, for
/// `k = 0..=n`. Derivatives above order `p` are zero.
pub fn ders_basis_funs(
    span: usize,
    u: f64,
    p: usize,
    n: usize,
    knots: &[f64],
) -> Vec<[f64; MAXP1]> {
    let mut ders = vec![[0.0; MAXP1]; n + 1];
    let mut ndu = [[0.0; MAXP1]; MAXP1];
    let mut left = [0.0; MAXP1];
    let mut right = [0.0; MAXP1];
    ndu[0][0] = 1.0;
    for j in 1..=p {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            // Lower triangle: knot differences.
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = if ndu[j][r] == 0.0 {
                0.0
            } else {
                ndu[r][j - 1] / ndu[j][r]
            };
            // Upper triangle: basis functions.
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for j in 0..=p {
        ders[0][j] = ndu[j][p];
    }
    let top = n.min(p);
    let mut a = [[0.0; MAXP1]; 2];
    for r in 0..=p {
        let (mut s1, mut s2) = (0usize, 1usize);
        a[0][0] = 1.0;
        for k in 1..=top {
            let mut d = 0.0;
            let rk = r as isize - k as isize;
            let pk = p - k;
            if r >= k {
                let den = ndu[pk + 1][rk as usize];
                a[s2][0] = if den == 0.0 { 0.0 } else { a[s1][0] / den };
                d = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if r as isize - 1 <= pk as isize {
                k - 1
            } else {
                p - r
            };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                let den = ndu[pk + 1][idx];
                a[s2][j] = if den == 0.0 {
                    0.0
                } else {
                    (a[s1][j] - a[s1][j - 1]) / den
                };
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                let den = ndu[pk + 1][r];
                a[s2][k] = if den == 0.0 { 0.0 } else { -a[s1][k - 1] / den };
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    let mut factor = p as f64;
    for k in 1..=top {
        for v in ders[k].iter_mut().take(p + 1) {
            *v *= factor;
        }
        factor *= (p - k) as f64;
    }
    ders
}

/// Binomial coefficient `C(n, k)` as f64.
pub(crate) fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    let mut r = 1.0;
    for i in 0..k {
        r = r * (n - i) as f64 / (i + 1) as f64;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_known_values() {
        // The NURBS Book example 2.3: U = {0,0,0,1,2,3,4,4,5,5,5}, p = 2, u = 5/2.
        let knots = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 4.0, 5.0, 5.0, 5.0];
        let n = knots.len() - 2 - 2;
        let span = find_span(n, 2, 2.5, &knots);
        assert_eq!(span, 4);
        let mut nb = [0.0; MAXP1];
        basis_funs(span, 2.5, 2, &knots, &mut nb);
        assert!((nb[0] - 1.0 / 8.0).abs() < 1e-15);
        assert!((nb[1] - 6.0 / 8.0).abs() < 1e-15);
        assert!((nb[2] - 1.0 / 8.0).abs() < 1e-15);
        let d = ders_basis_funs(span, 2.5, 2, 2, &knots);
        assert!((d[1][0] + 0.5).abs() < 1e-14);
        assert!((d[1][1] - 0.0).abs() < 1e-14);
        assert!((d[1][2] - 0.5).abs() < 1e-14);
        assert!((d[2][0] - 1.0).abs() < 1e-14);
        assert!((d[2][1] + 2.0).abs() < 1e-14);
        assert_eq!(find_span(n, 2, 5.0, &knots), 7);
        assert_eq!(find_span(n, 2, 0.0, &knots), 2);
        assert_eq!(find_span(n, 2, 4.0, &knots), 7);
    }

    #[test]
    fn binomials() {
        assert_eq!(binomial(5, 2), 10.0);
        assert_eq!(binomial(6, 0), 1.0);
        assert_eq!(binomial(3, 4), 0.0);
    }
}
