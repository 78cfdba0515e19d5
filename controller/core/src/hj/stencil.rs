//! The one-sided derivatives p-, p+ of the upwind schemes (first order, ENO2, WENO5 with the
//! Jiang–Shu weights and hj_reachability's epsilon), node by node and along a line.

use super::WENO_EPS;
use super::real::Real;

/// One-sided derivatives (p-, p+) at the centre of a 7-point stencil phi_{-3..3}.
pub(super) trait Stencil {
    fn derivs<T: Real>(v: &[T; 7], inv_dx: T) -> (T, T);

    /// Both one-sided derivatives along an axis of stride `s`, for the `len` entries of a line
    /// (along the contiguous last axis) whose entry j is `src[base + j]`, into `pm[..len]` and
    /// `pp[..len]`; `len` is a multiple of `L`, the loop's chunk (one 64-byte vector of `T`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn line<T: Real, const L: usize>(
        src: &[T],
        base: usize,
        s: usize,
        len: usize,
        inv_dx: T,
        pm: &mut [T],
        pp: &mut [T],
    ) {
        line_per_node::<Self, T, L>(src, base, s, len, inv_dx, pm, pp);
    }
}

/// [`Stencil::line`] node by node, in chunks of `L` entries.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn line_per_node<S: Stencil + ?Sized, T: Real, const L: usize>(
    src: &[T],
    base: usize,
    s: usize,
    len: usize,
    inv_dx: T,
    pm: &mut [T],
    pp: &mut [T],
) {
    for c0 in (0..len).step_by(L) {
        let at = |k: usize| -> [T; L] {
            let off = base + c0 + k * s - 3 * s;
            <[T; L]>::try_from(&src[off..off + L]).unwrap_or([T::ZERO; L])
        };
        let (v0, v1, v2, v3, v4, v5, v6) = (at(0), at(1), at(2), at(3), at(4), at(5), at(6));
        let (pm, pp) = (&mut pm[c0..c0 + L], &mut pp[c0..c0 + L]);
        for j in 0..L {
            let st = [v0[j], v1[j], v2[j], v3[j], v4[j], v5[j], v6[j]];
            let (m, p) = S::derivs(&st, inv_dx);
            pm[j] = m;
            pp[j] = p;
        }
    }
}

pub(super) struct FirstOrderStencil;
pub(super) struct Eno2Stencil;
pub(super) struct Weno5Stencil;

impl Stencil for FirstOrderStencil {
    #[inline(always)]
    fn derivs<T: Real>(v: &[T; 7], inv_dx: T) -> (T, T) {
        ((v[3] - v[2]) * inv_dx, (v[4] - v[3]) * inv_dx)
    }
}

#[inline(always)]
fn min_abs<T: Real>(a: T, b: T) -> T {
    if a.abs() <= b.abs() { a } else { b }
}

impl Stencil for Eno2Stencil {
    #[inline(always)]
    fn derivs<T: Real>(v: &[T; 7], inv_dx: T) -> (T, T) {
        let half = T::from_f64(0.5);
        // Delta_m = (phi_{m+1} - phi_m) / dx for m = -2..1.
        let dm2 = (v[2] - v[1]) * inv_dx;
        let dm1 = (v[3] - v[2]) * inv_dx;
        let d0 = (v[4] - v[3]) * inv_dx;
        let d1 = (v[5] - v[4]) * inv_dx;
        let pm = dm1 + half * min_abs(dm1 - dm2, d0 - dm1);
        let pp = d0 - half * min_abs(d0 - dm1, d1 - d0);
        (pm, pp)
    }
}

/// The Jiang–Shu smoothness indicators of a WENO5 stencil's three candidate sub-stencils, each
/// plus epsilon (Osher & Fedkiw, eqs. 3.32–3.34; the fixed epsilon 1e-6 of hj_reachability,
/// `WENO_EPS`, so the two solvers agree node for node).
#[inline(always)]
fn weno5_indicators<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T) -> (T, T, T) {
    let c = T::from_f64;
    let a = v1 - c(2.0) * v2 + v3;
    let b = v1 - c(4.0) * v2 + c(3.0) * v3;
    let s1 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let a = v2 - c(2.0) * v3 + v4;
    let b = v2 - v4;
    let s2 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let a = v3 - c(2.0) * v4 + v5;
    let b = c(3.0) * v3 - c(4.0) * v4 + v5;
    let s3 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let eps = c(WENO_EPS);
    let (t1, t2, t3) = (s1 + eps, s2 + eps, s3 + eps);
    // The weights below use fourth powers of the indicators: in f32 they overflow once the
    // indicators pass about 4e9 (|grad V| of a few 1e4), so f32 first scales the three by 2^-e,
    // e the exponent of their largest (which lands in [1, 2); exact, integer work on the
    // exponent; the weights are unchanged). f64 overflows only past 1e77 and keeps the plain
    // form (a compile-time branch).
    if T::PRECISION == super::Precision::F32 {
        let big = if t1 > t2 { t1 } else { t2 };
        let big = if big > t3 { big } else { t3 };
        let inv = big.pow2_inverse();
        (t1 * inv, t2 * inv, t3 * inv)
    } else {
        (t1, t2, t3)
    }
}

/// WENO5 reconstruction from five consecutive one-sided differences (Osher & Fedkiw, eqs.
/// 3.28–3.39; Jiang & Shu 1996 smoothness indicators and linear weights 0.1, 0.6, 0.3), with one
/// division.
///
/// The textbook form (`weno5_plain`, kept in the tests as the reference) divides six times: its
/// candidates p1 = v1/3 - 7 v2/6 + 11 v3/6, p2 = -v2/6 + 5 v3/6 + v4/3, p3 = v3/3 + 5 v4/6 - v5/6
/// have five thirds and sixths (a division by 3 or 6 is not a multiplication by a rounded 1/3),
/// and the weights one more. Division is the slowest vector instruction (an AVX-512 f64 division
/// occupies its unit about as long as 30 multiplications), so the textbook form was bound by its
/// divisions. Here every candidate is scaled by 6 (integer coefficients: 6 p1 = 2 v1 - 7 v2 +
/// 11 v3, ...) and every alpha_k = c_k / q_k (q_k the squared indicator) by 10 q1 q2 q3 (integer
/// linear weights 1 : 6 : 3 over products of the other two q), so that
///
/// sum_k w_k p_k = (a1 6p1 + a2 6p2 + a3 6p3) / (6 (a1 + a2 + a3)),
/// a1 = q2 q3, a2 = 6 q1 q3, a3 = 3 q1 q2,
///
/// the same value in exact arithmetic, one rounding order apart: the result differs from the
/// textbook form by a few units in the last place of the differences' magnitude (test
/// `weno5_one_division_matches_the_textbook_form`).
#[inline(always)]
pub(super) fn weno5<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T) -> T {
    let c = T::from_f64;
    let (t1, t2, t3) = weno5_indicators(v1, v2, v3, v4, v5);
    let q1 = t1 * t1;
    let q2 = t2 * t2;
    let q3 = t3 * t3;
    let a1 = q2 * q3;
    let a2 = c(6.0) * (q1 * q3);
    let a3 = c(3.0) * (q1 * q2);
    let n1 = c(2.0) * v1 - c(7.0) * v2 + c(11.0) * v3;
    let n2 = c(5.0) * v3 - v2 + c(2.0) * v4;
    let n3 = c(2.0) * v3 + c(5.0) * v4 - v5;
    (a1 * n1 + a2 * n2 + a3 * n3) / (c(6.0) * (a1 + a2 + a3))
}

/// The textbook WENO5 (five divisions): the reference [`weno5`] is tested against.
#[cfg(test)]
pub(super) fn weno5_plain<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T) -> T {
    let c = T::from_f64;
    let p1 = v1 / c(3.0) - c(7.0 / 6.0) * v2 + c(11.0 / 6.0) * v3;
    let p2 = -v2 / c(6.0) + c(5.0 / 6.0) * v3 + v4 / c(3.0);
    let p3 = v3 / c(3.0) + c(5.0 / 6.0) * v4 - v5 / c(6.0);
    let (t1, t2, t3) = weno5_indicators(v1, v2, v3, v4, v5);
    let q1 = t1 * t1;
    let q2 = t2 * t2;
    let q3 = t3 * t3;
    let a1 = c(0.1) * (q2 * q3);
    let a2 = c(0.6) * (q1 * q3);
    let a3 = c(0.3) * (q1 * q2);
    (a1 * p1 + a2 * p2 + a3 * p3) / (a1 + a2 + a3)
}

/// Both one-sided WENO5 derivatives at the centre of `v` with the reconstruction `weno`.
#[inline(always)]
fn weno5_pair<T: Real>(v: &[T; 7], inv_dx: T, weno: impl Fn(T, T, T, T, T) -> T) -> (T, T) {
    let d = [
        (v[1] - v[0]) * inv_dx,
        (v[2] - v[1]) * inv_dx,
        (v[3] - v[2]) * inv_dx,
        (v[4] - v[3]) * inv_dx,
        (v[5] - v[4]) * inv_dx,
        (v[6] - v[5]) * inv_dx,
    ];
    (
        weno(d[0], d[1], d[2], d[3], d[4]),
        weno(d[5], d[4], d[3], d[2], d[1]),
    )
}

impl Stencil for Weno5Stencil {
    #[inline(always)]
    fn derivs<T: Real>(v: &[T; 7], inv_dx: T) -> (T, T) {
        weno5_pair(v, inv_dx, weno5)
    }
}

/// WENO5 with the textbook reconstruction [`weno5_plain`]: the reference of the tests.
#[cfg(test)]
pub(super) struct Weno5PlainStencil;

#[cfg(test)]
impl Stencil for Weno5PlainStencil {
    #[inline(always)]
    fn derivs<T: Real>(v: &[T; 7], inv_dx: T) -> (T, T) {
        weno5_pair(v, inv_dx, weno5_plain)
    }
}
