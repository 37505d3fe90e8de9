//! The band algebra of the total-variation problem: the operator L (the
//! second difference over 4) and its transpose, the Toeplitz pentadiagonal
//! Q = L·Lᵀ, and LDLᵀ factors of symmetric positive definite pentadiagonal
//! matrices. Nothing here is n×n: every routine is O(n) in time and memory.

/// Q = L·Lᵀ is Toeplitz: Q\[i\]\[j\] = `Q_BAND[|i − j|]` (0 beyond 2).
///
/// Row i of L is (1/4, −1/2, 1/4) at columns i, i+1, i+2, so
/// (L·Lᵀ)\[i\]\[i\] = 1/16 + 1/4 + 1/16, (L·Lᵀ)\[i\]\[i+1\] = −1/8 − 1/8 and
/// (L·Lᵀ)\[i\]\[i+2\] = 1/16, with no boundary rows to break the pattern.
pub(crate) const Q_BAND: [f64; 3] = [6.0 / 16.0, -4.0 / 16.0, 1.0 / 16.0];

/// Q\[i\]\[j\] for |i − j| = `distance`.
pub(crate) fn q_entry(distance: usize) -> f64 {
    Q_BAND.get(distance).copied().unwrap_or(0.0)
}

/// (L·x)\[i\] = x\[i\]/4 − x\[i+1\]/2 + x\[i+2\]/4 for i < n − 2, into `out`
/// (length n − 2).
pub(crate) fn apply_l(x: &[f64], out: &mut [f64]) {
    for (o, w) in out.iter_mut().zip(x.windows(3)) {
        *o = 0.25 * w[0] - 0.5 * w[1] + 0.25 * w[2];
    }
}

/// (Lᵀ·z)\[j\] = z\[j\]/4 − z\[j−1\]/2 + z\[j−2\]/4 (z outside 0..m is 0),
/// into `out` (length m + 2, at least 3).
pub(crate) fn apply_lt(z: &[f64], out: &mut [f64]) {
    let m = z.len();
    let at = |k: isize| -> f64 {
        if k >= 0 && (k as usize) < m {
            z[k as usize]
        } else {
            0.0
        }
    };
    let n = out.len();
    // The two first and two last entries reach past the ends of z.
    for j in [0, 1, n - 2, n - 1] {
        let j_ = j as isize;
        out[j] = 0.25 * at(j_) - 0.5 * at(j_ - 1) + 0.25 * at(j_ - 2);
    }
    if n > 4 {
        for (o, w) in out[2..n - 2].iter_mut().zip(z.windows(3)) {
            *o = 0.25 * w[2] - 0.5 * w[1] + 0.25 * w[0];
        }
    }
}

/// (Q·z)\[i\], with Q = L·Lᵀ the Toeplitz band `Q_BAND`, into `out`.
pub(crate) fn apply_q(z: &[f64], out: &mut [f64]) {
    let m = z.len();
    let at = |k: usize, off: isize| -> f64 {
        let j = k as isize + off;
        if j >= 0 && (j as usize) < m {
            z[j as usize]
        } else {
            0.0
        }
    };
    let [q0, q1, q2] = Q_BAND;
    let edge = |i: usize| q0 * at(i, 0) + q1 * (at(i, -1) + at(i, 1)) + q2 * (at(i, -2) + at(i, 2));
    if m < 5 {
        for (i, o) in out.iter_mut().enumerate() {
            *o = edge(i);
        }
        return;
    }
    for i in [0, 1, m - 2, m - 1] {
        out[i] = edge(i);
    }
    for (o, w) in out[2..m - 2].iter_mut().zip(z.windows(5)) {
        *o = q0 * w[2] + q1 * (w[1] + w[3]) + q2 * (w[0] + w[4]);
    }
}

/// The LDLᵀ factors of a symmetric pentadiagonal matrix A: L unit lower
/// triangular with sub-diagonals `l1` (L\[i\]\[i−1\]) and `l2`
/// (L\[i\]\[i−2\]), D = diag(`d`). The buffers are kept between
/// factorisations of the same size.
#[derive(Debug, Clone, Default)]
pub(crate) struct Ldlt {
    d: Vec<f64>,
    l1: Vec<f64>,
    l2: Vec<f64>,
}

impl Ldlt {
    /// Factors the m×m matrix whose row i is `entry(i) = (A[i][i],
    /// A[i][i−1], A[i][i−2])` (the entries left of column 0 are ignored).
    ///
    /// # Errors
    /// The first row whose pivot is not a positive finite number (A is not
    /// numerically positive definite).
    pub(crate) fn factor(
        &mut self,
        m: usize,
        entry: impl Fn(usize) -> (f64, f64, f64),
    ) -> Result<(), usize> {
        self.d.resize(m, 0.0);
        self.l1.resize(m, 0.0);
        self.l2.resize(m, 0.0);
        let good = |p: f64| p > 0.0 && p.is_finite();
        for i in 0..m {
            let (a0, a1, a2) = entry(i);
            let (l1, l2, d) = match i {
                0 => (0.0, 0.0, a0),
                1 => {
                    let l1 = a1 / self.d[0];
                    (l1, 0.0, a0 - l1 * a1)
                }
                _ => {
                    // A[i][i−2] = l2·d[i−2]; A[i][i−1] = l1·d[i−1] + l2·d[i−2]·l1[i−1].
                    let l2 = a2 / self.d[i - 2];
                    let c = a1 - a2 * self.l1[i - 1];
                    let l1 = c / self.d[i - 1];
                    (l1, l2, a0 - l1 * c - l2 * a2)
                }
            };
            if !good(d) {
                return Err(i);
            }
            self.d[i] = d;
            self.l1[i] = l1;
            self.l2[i] = l2;
        }
        Ok(())
    }

    /// Solves A·y = r in place (`r` of the factored size).
    pub(crate) fn solve(&self, r: &mut [f64]) {
        let m = r.len();
        let (d, l1, l2) = (&self.d, &self.l1, &self.l2);
        for i in 1..m {
            let two_back = if i >= 2 { l2[i] * r[i - 2] } else { 0.0 };
            r[i] -= l1[i] * r[i - 1] + two_back;
        }
        for (ri, di) in r.iter_mut().zip(d) {
            *ri /= di;
        }
        for i in (0..m.saturating_sub(1)).rev() {
            let two_on = if i + 2 < m { l2[i + 2] * r[i + 2] } else { 0.0 };
            r[i] -= l1[i + 1] * r[i + 1] + two_on;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L as a dense matrix, the oracle of the band routines.
    fn dense_l(n: usize) -> Vec<Vec<f64>> {
        (0..n - 2)
            .map(|i| {
                let mut row = vec![0.0; n];
                row[i] = 0.25;
                row[i + 1] = -0.5;
                row[i + 2] = 0.25;
                row
            })
            .collect()
    }

    fn signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| ((i * 7919) % 31) as f64 / 7.0 - 2.0)
            .collect()
    }

    #[test]
    fn l_lt_and_q_agree_with_dense_products() {
        for n in [3, 4, 5, 6, 7, 12] {
            let l = dense_l(n);
            let x = signal(n);
            let z = signal(n - 2);
            let mut lx = vec![0.0; n - 2];
            apply_l(&x, &mut lx);
            let mut ltz = vec![0.0; n];
            apply_lt(&z, &mut ltz);
            let mut qz = vec![0.0; n - 2];
            apply_q(&z, &mut qz);
            for i in 0..n - 2 {
                let want: f64 = (0..n).map(|j| l[i][j] * x[j]).sum();
                assert!((lx[i] - want).abs() < 1e-14, "n {n} Lx[{i}]");
                // (L·Lᵀ)[i][k] from the dense rows, and Q_BAND.
                let qz_want: f64 = (0..n - 2)
                    .map(|k| (0..n).map(|j| l[i][j] * l[k][j]).sum::<f64>() * z[k])
                    .sum();
                assert!((qz[i] - qz_want).abs() < 1e-14, "n {n} Qz[{i}]");
            }
            for j in 0..n {
                let want: f64 = (0..n - 2).map(|i| l[i][j] * z[i]).sum();
                assert!((ltz[j] - want).abs() < 1e-14, "n {n} Ltz[{j}]");
            }
        }
    }

    #[test]
    fn ldlt_solves_a_pentadiagonal_system() {
        // A = Q + diag(w) with w spread over 12 decades, as the interior
        // point's systems are near the end; y known, r = A·y.
        for m in [1, 2, 3, 4, 9, 40] {
            let w: Vec<f64> = (0..m).map(|i| 10f64.powi((i % 13) as i32 - 6)).collect();
            let y: Vec<f64> = signal(m + 2)[..m].to_vec();
            let mut r = vec![0.0; m];
            apply_q(&y, &mut r);
            for i in 0..m {
                r[i] += w[i] * y[i];
            }
            let mut f = Ldlt::default();
            f.factor(m, |i| (Q_BAND[0] + w[i], Q_BAND[1], Q_BAND[2]))
                .expect("positive definite");
            f.solve(&mut r);
            for i in 0..m {
                // Relative to the solution's scale: the condition number
                // is at most ~1e6·16 here, so 1e-9 leaves a margin of 100.
                assert!(
                    (r[i] - y[i]).abs() < 1e-9,
                    "m {m} y[{i}]: {} vs {}",
                    r[i],
                    y[i]
                );
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_is_refused() {
        let mut f = Ldlt::default();
        assert_eq!(f.factor(3, |_| (1.0, 2.0, 0.0)), Err(1));
    }
}
