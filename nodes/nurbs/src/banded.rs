//! Banded LU factorisation without pivoting, for the totally positive collocation matrices of B-spline
//! interpolation and the symmetric positive definite normal matrices of least squares (The NURBS Book §9.2.1).

use crate::NurbsError;
use glam::DVec3;

/// A square matrix with `kl` sub-diagonals and `ku` super-diagonals, stored row by row.
#[derive(Debug, Clone)]
pub struct BandedMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    data: Vec<f64>,
    factored: bool,
}

impl BandedMatrix {
    /// An `n x n` zero matrix with the given bandwidths.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        Self {
            n,
            kl,
            ku,
            data: vec![0.0; n * (kl + ku + 1)],
            factored: false,
        }
    }

    /// Matrix size.
    pub fn size(&self) -> usize {
        self.n
    }

    fn idx(&self, i: usize, j: usize) -> Option<usize> {
        if i >= self.n || j >= self.n || j + self.kl < i || j > i + self.ku {
            return None;
        }
        Some(i * (self.kl + self.ku + 1) + (j + self.kl - i))
    }

    /// Entry `(i, j)`; zero outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.idx(i, j).map_or(0.0, |k| self.data[k])
    }

    /// Adds `v` to entry `(i, j)`. Returns false (and changes nothing) outside the band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) -> bool {
        match self.idx(i, j) {
            Some(k) => {
                self.data[k] += v;
                true
            }
            None => false,
        }
    }

    /// Factors the matrix in place into `L U` (unit lower `L`). Fails on a pivot below `1e-14` times the
    /// largest entry.
    pub fn factor(&mut self) -> Result<(), NurbsError> {
        let scale = self.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tiny = scale * 1e-14;
        let w = self.kl + self.ku + 1;
        for k in 0..self.n {
            let piv = self.data[k * w + self.kl];
            if piv.abs() <= tiny || !piv.is_finite() {
                return Err(NurbsError::SingularSystem { row: k });
            }
            let last_row = (k + self.kl).min(self.n - 1);
            let last_col = (k + self.ku).min(self.n - 1);
            for i in k + 1..=last_row {
                let ik = i * w + (k + self.kl - i);
                let l = self.data[ik] / piv;
                self.data[ik] = l;
                if l == 0.0 {
                    continue;
                }
                for j in k + 1..=last_col {
                    let kj = k * w + (j + self.kl - k);
                    let ij = i * w + (j + self.kl - i);
                    self.data[ij] -= l * self.data[kj];
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place for a factored matrix (call [`Self::factor`] first).
    pub fn solve_in_place(&self, b: &mut [DVec3]) {
        debug_assert!(self.factored);
        let w = self.kl + self.ku + 1;
        let n = self.n.min(b.len());
        for i in 0..n {
            let mut s = b[i];
            for j in i.saturating_sub(self.kl)..i {
                s -= self.data[i * w + (j + self.kl - i)] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..=(i + self.ku).min(n - 1) {
                s -= self.data[i * w + (j + self.kl - i)] * b[j];
            }
            b[i] = s / self.data[i * w + self.kl];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_tridiagonal() {
        let n = 6;
        let mut m = BandedMatrix::zeros(n, 1, 1);
        for i in 0..n {
            m.add(i, i, 4.0);
            if i > 0 {
                m.add(i, i - 1, 1.0);
            }
            if i + 1 < n {
                m.add(i, i + 1, 2.0);
            }
        }
        let x: Vec<DVec3> = (0..n)
            .map(|i| DVec3::new(i as f64, 1.0, -(i as f64) * 0.5))
            .collect();
        let mut b: Vec<DVec3> = (0..n)
            .map(|i| {
                let mut s = DVec3::ZERO;
                for j in 0..n {
                    s += m.get(i, j) * x[j];
                }
                s
            })
            .collect();
        assert!(!m.add(0, 3, 1.0));
        m.factor().expect("non-singular");
        m.solve_in_place(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).length() < 1e-13);
        }
    }

    #[test]
    fn reports_singular() {
        let mut m = BandedMatrix::zeros(3, 1, 1);
        m.add(0, 0, 1.0);
        m.add(2, 2, 1.0);
        assert_eq!(m.factor(), Err(NurbsError::SingularSystem { row: 1 }));
    }
}
