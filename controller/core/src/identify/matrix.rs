//! The identification's own small dense matrix helpers: the Givens rotations of the
//! square-root least-squares fits, Gaussian elimination, the inverse and the matrix logarithm.

#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{Matrix, Vector};

/// Folds the row (`a`, `b`) into the triangular system (`r`, `z`) by Givens rotations: the
/// first `p` entries of `a`, the first `n` right-hand sides (the equation-error fit: p
/// unknowns and n state components; the output-error step: n p + n unknowns and one).
pub(super) fn givens_row<const P: usize, const R: usize>(
    r: &mut [[f64; P]; P],
    z: &mut [[f64; R]; P],
    p: usize,
    n: usize,
    a: &mut [f64; P],
    b: &mut [f64; R],
) {
    for k in 0..p {
        if a[k] == 0.0 {
            continue;
        }
        let (x, y) = (r[k][k], a[k]);
        // The data rows are scaled (entries of order 1), the ridge rows' entries are sqrt(W)
        // times a weight and a noise-to-RMS ratio, the output-error rows' a window's
        // sensitivities over sigma (all far below 1e150): no overflow to guard against, so the
        // plain root rather than `hypot` (several times slower).
        let h = (x * x + y * y).sqrt();
        let (c, s) = (x / h, y / h);
        r[k][k] = h;
        a[k] = 0.0;
        for j in k + 1..p {
            let (rj, aj) = (r[k][j], a[j]);
            r[k][j] = c * rj + s * aj;
            a[j] = c * aj - s * rj;
        }
        for j in 0..n {
            let (zj, bj) = (z[k][j], b[j]);
            z[k][j] = c * zj + s * bj;
            b[j] = c * bj - s * zj;
        }
    }
}

/// The solution of m x = b by Gaussian elimination with partial pivoting (`None` if singular).
pub(super) fn solve<V: Vector>(m: V::Matrix, b: V) -> Option<V> {
    let n = V::DIM;
    let mut a = [[0.0_f64; 5]; 4];
    for i in 0..n {
        for j in 0..n {
            a[i][j] = m.get(i, j);
        }
        a[i][4] = b[i];
    }
    let scale = (0..n).fold(0.0_f64, |s, i| {
        s.max((0..n).fold(0.0, |t, j| t + a[i][j].abs()))
    });
    for c in 0..n {
        let piv = (c..n).fold(c, |best, i| {
            if a[i][c].abs() > a[best][c].abs() {
                i
            } else {
                best
            }
        });
        if a[piv][c].abs().partial_cmp(&(scale * 1e-14)) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        a.swap(c, piv);
        for i in c + 1..n {
            let f = a[i][c] / a[c][c];
            for j in c..n {
                a[i][j] -= f * a[c][j];
            }
            a[i][4] -= f * a[c][4];
        }
    }
    let mut x = V::ZERO;
    for i in (0..n).rev() {
        let mut s = a[i][4];
        for j in i + 1..n {
            s -= a[i][j] * x[j];
        }
        x[i] = s / a[i][i];
    }
    x.is_finite().then_some(x)
}

/// The inverse of `m` (`None` if singular).
pub(super) fn inverse<V: Vector>(m: V::Matrix) -> Option<V::Matrix> {
    let mut cols = [V::ZERO; 4];
    for (j, col) in cols.iter_mut().enumerate().take(V::DIM) {
        *col = solve::<V>(m, V::unit(j))?;
    }
    Some(<V::Matrix as Matrix<V>>::from_fn(|i, j| cols[j][i]))
}

/// log(A_d) by inverse scaling and squaring (module docs); `None` when it does not converge.
pub(super) fn log_matrix<V: Vector>(ad: V::Matrix) -> Option<V::Matrix> {
    let id = <V::Matrix as Matrix<V>>::IDENTITY;
    let mut y = ad;
    let mut roots = 0;
    while (y - id).norm_l1() > 0.25 {
        if roots == 16 {
            return None;
        }
        // Denman-Beavers: Y -> (Y + Z^-1) / 2, Z -> (Z + Y^-1) / 2 converge to (A^1/2, A^-1/2).
        let mut z = id;
        let mut converged = false;
        for _ in 0..60 {
            let yi = inverse::<V>(y)?;
            let zi = inverse::<V>(z)?;
            let y_next = (y + zi) * 0.5;
            z = (z + yi) * 0.5;
            let change = (y_next - y).norm_l1();
            y = y_next;
            if change <= 1e-13 * y.norm_l1() {
                converged = true;
                break;
            }
        }
        if !converged {
            return None;
        }
        roots += 1;
    }
    // log(I + X) = X - X^2 / 2 + X^3 / 3 - ..., ||X||_1 <= 1/4: 40 terms leave < 1e-25.
    let x = y - id;
    let mut power = x;
    let mut sum = x;
    for k in 2..=40 {
        power = power * x;
        let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
        sum = sum + power * (sign / f64::from(k));
    }
    let out = sum * f64::powi(2.0, roots);
    out.is_finite().then_some(out)
}
