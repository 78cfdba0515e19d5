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
    /// `work` is scratch of [`LINE_WORK_ARRAYS`] (`len` + `L`) entries; `src` must hold `2 L`
    /// entries past the last line's ghost cells. Gives exactly the values of [`Stencil::derivs`]
    /// node by node, which a scheme may compute in another order (WENO5 along the contiguous
    /// axis shares its weights between neighbouring nodes).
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
        work: &mut [T],
    ) {
        let _ = work;
        line_per_node::<Self, T, L>(src, base, s, len, inv_dx, pm, pp);
    }
}

/// Arrays of `len + L` entries [`Stencil::line`] needs as `work`.
pub(super) const LINE_WORK_ARRAYS: usize = 3;

/// [`Stencil::line`] node by node, in chunks of `L` entries.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn line_per_node<S: Stencil + ?Sized, T: Real, const L: usize>(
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
///
/// Written mirror-symmetrically: the indicators of (v5, ..., v1) are those of (v1, ..., v5) in
/// reverse order, bit for bit (IEEE addition and multiplication commute, and v4 - v2 is exactly
/// -(v2 - v4)). Then the right-biased reconstruction at node i and the left-biased one at node
/// i + 1, whose five differences are each other's mirror image, have the same indicators, and
/// [`weno5_line_shared`] computes them once per interface.
#[inline(always)]
fn weno5_indicators<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T) -> (T, T, T) {
    let c = T::from_f64;
    let a = (v1 + v3) - c(2.0) * v2;
    let b = (v1 + c(3.0) * v3) - c(4.0) * v2;
    let s1 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let a = (v2 + v4) - c(2.0) * v3;
    let b = v2 - v4;
    let s2 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let a = (v5 + v3) - c(2.0) * v4;
    let b = (v5 + c(3.0) * v3) - c(4.0) * v4;
    let s3 = c(13.0 / 12.0) * a * a + c(0.25) * b * b;
    let eps = c(WENO_EPS);
    let (t1, t2, t3) = (s1 + eps, s2 + eps, s3 + eps);
    // The weights below use fourth powers of the indicators: in f32 they overflow once the
    // indicators pass about 4e9 (|grad V| of a few 1e4), so f32 first scales the three by 2^-e,
    // e the exponent of their largest (which lands in [1, 2); exact, integer work on the
    // exponent; the weights are unchanged; the largest of three is the same in either order).
    // f64 overflows only past 1e77 and keeps the plain form (a compile-time branch).
    if T::PRECISION == super::Precision::F32 {
        let big = if t1 > t2 { t1 } else { t2 };
        let big = if big > t3 { big } else { t3 };
        let inv = big.pow2_inverse();
        (t1 * inv, t2 * inv, t3 * inv)
    } else {
        (t1, t2, t3)
    }
}

/// The products of squared indicators the weights are made of, for indicators (t1, t2, t3):
/// (q2 q3, q1 q3, q1 q2) with q_k = t_k^2. Mirrored indicators (t3, t2, t1) give
/// (q1 q2, q1 q3, q2 q3) with the same bits (multiplication commutes).
#[inline(always)]
fn weno5_products<T: Real>((t1, t2, t3): (T, T, T)) -> (T, T, T) {
    let q1 = t1 * t1;
    let q2 = t2 * t2;
    let q3 = t3 * t3;
    (q2 * q3, q1 * q3, q1 * q2)
}

/// The reconstruction from the differences and the weights' products ([`weno5_products`]).
#[inline(always)]
fn weno5_combine<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T, (p23, p13, p12): (T, T, T)) -> T {
    let c = T::from_f64;
    let a1 = p23;
    let a2 = c(6.0) * p13;
    let a3 = c(3.0) * p12;
    let n1 = c(2.0) * v1 - c(7.0) * v2 + c(11.0) * v3;
    let n2 = c(5.0) * v3 - v2 + c(2.0) * v4;
    let n3 = c(2.0) * v3 + c(5.0) * v4 - v5;
    (a1 * n1 + a2 * n2 + a3 * n3) / (c(6.0) * (a1 + a2 + a3))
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
    let w = weno5_products(weno5_indicators(v1, v2, v3, v4, v5));
    weno5_combine(v1, v2, v3, v4, v5, w)
}

/// The textbook WENO5 (six divisions): the reference [`weno5`] is tested against.
#[cfg(test)]
pub(super) fn weno5_plain<T: Real>(v1: T, v2: T, v3: T, v4: T, v5: T) -> T {
    let c = T::from_f64;
    let p1 = v1 / c(3.0) - c(7.0 / 6.0) * v2 + c(11.0 / 6.0) * v3;
    let p2 = -v2 / c(6.0) + c(5.0 / 6.0) * v3 + v4 / c(3.0);
    let p3 = v3 / c(3.0) + c(5.0 / 6.0) * v4 - v5 / c(6.0);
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
    let (t1, t2, t3) = if T::PRECISION == super::Precision::F32 {
        let big = if t1 > t2 { t1 } else { t2 };
        let big = if big > t3 { big } else { t3 };
        let inv = big.pow2_inverse();
        (t1 * inv, t2 * inv, t3 * inv)
    } else {
        (t1, t2, t3)
    };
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

    #[inline(always)]
    fn line<T: Real, const L: usize>(
        src: &[T],
        base: usize,
        s: usize,
        len: usize,
        inv_dx: T,
        pm: &mut [T],
        pp: &mut [T],
        work: &mut [T],
    ) {
        if s == 1 {
            weno5_line_shared::<T, L>(src, base, len, inv_dx, pm, pp, work);
        } else {
            line_per_node::<Self, T, L>(src, base, s, len, inv_dx, pm, pp);
        }
    }
}

/// WENO5 along the contiguous axis with the weights computed once per interface.
///
/// With D_g = (phi_{g+1} - phi_g) / dx the difference across the interface g + 1/2, node j's
/// left-biased reconstruction uses D_{j-3}, ..., D_{j+1} and its right-biased one D_{j+2}, ...,
/// D_{j-2}; their smoothness indicators depend only on the five differences centred on one
/// interface: D_{j-1}'s for p-(j), D_j's for p+(j). So p+(j) and p-(j + 1) share them (mirrored,
/// the same bits: [`weno5_indicators`]), and one pass computes the weights' products of every
/// interface of the line into `work` (interface g + 1/2 at entry g + 1, g = -1, ..., len - 1);
/// a second forms both reconstructions of each node from the products of its two interfaces.
/// About a fifth less arithmetic per node on this axis (one vector of interfaces a line is
/// computed and not used), the same values as [`weno5`] node by node (test `shared_weno5_lines_match_the_per_node_stencil_bit_for_bit`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn weno5_line_shared<T: Real, const L: usize>(
    src: &[T],
    base: usize,
    len: usize,
    inv_dx: T,
    pm: &mut [T],
    pp: &mut [T],
    work: &mut [T],
) {
    let cap = len + L;
    let (w23, rest) = work.split_at_mut(cap);
    let (w13, rest) = rest.split_at_mut(cap);
    let w12 = &mut rest[..cap];
    // L consecutive values from phi_{m0} on (phi_m is src[base + m], m from -3).
    let at = |w: &[T], off: usize| -> [T; L] {
        <[T; L]>::try_from(&w[off..off + L]).unwrap_or([T::ZERO; L])
    };
    // Interfaces: entry e holds interface g = e - 1 (its difference D_{e-1}), from
    // D_{e-3}, ..., D_{e+1}, i.e. phi_{e-3}, ..., phi_{e+2}.
    for e0 in (0..cap).step_by(L) {
        let o = base + e0 - 3;
        let (v0, v1, v2) = (at(src, o), at(src, o + 1), at(src, o + 2));
        let (v3, v4, v5) = (at(src, o + 3), at(src, o + 4), at(src, o + 5));
        let mut o23 = [T::ZERO; L];
        let mut o13 = [T::ZERO; L];
        let mut o12 = [T::ZERO; L];
        for l in 0..L {
            let d0 = (v1[l] - v0[l]) * inv_dx;
            let d1 = (v2[l] - v1[l]) * inv_dx;
            let d2 = (v3[l] - v2[l]) * inv_dx;
            let d3 = (v4[l] - v3[l]) * inv_dx;
            let d4 = (v5[l] - v4[l]) * inv_dx;
            let (p23, p13, p12) = weno5_products(weno5_indicators(d0, d1, d2, d3, d4));
            o23[l] = p23;
            o13[l] = p13;
            o12[l] = p12;
        }
        w23[e0..e0 + L].copy_from_slice(&o23);
        w13[e0..e0 + L].copy_from_slice(&o13);
        w12[e0..e0 + L].copy_from_slice(&o12);
    }
    // Nodes: p-(j) from interface j - 1/2 (entry j), p+(j) from j + 1/2 (entry j + 1),
    // mirrored: (q2 q3, q1 q3, q1 q2) of (t3, t2, t1) is (p12, p13, p23). Node j's
    // differences D_{j-3}, ..., D_{j+2} come from phi_{j-3}, ..., phi_{j+3}.
    for c0 in (0..len).step_by(L) {
        let o = base + c0 - 3;
        let (v0, v1, v2, v3) = (at(src, o), at(src, o + 1), at(src, o + 2), at(src, o + 3));
        let (v4, v5, v6) = (at(src, o + 4), at(src, o + 5), at(src, o + 6));
        let (m23, m13, m12) = (at(w23, c0), at(w13, c0), at(w12, c0));
        let (p23, p13, p12) = (at(w23, c0 + 1), at(w13, c0 + 1), at(w12, c0 + 1));
        let mut om = [T::ZERO; L];
        let mut op = [T::ZERO; L];
        for l in 0..L {
            let dm3 = (v1[l] - v0[l]) * inv_dx;
            let dm2 = (v2[l] - v1[l]) * inv_dx;
            let dm1 = (v3[l] - v2[l]) * inv_dx;
            let d0 = (v4[l] - v3[l]) * inv_dx;
            let d1 = (v5[l] - v4[l]) * inv_dx;
            let d2 = (v6[l] - v5[l]) * inv_dx;
            om[l] = weno5_combine(dm3, dm2, dm1, d0, d1, (m23[l], m13[l], m12[l]));
            op[l] = weno5_combine(d2, d1, d0, dm1, dm2, (p12[l], p13[l], p23[l]));
        }
        pm[c0..c0 + L].copy_from_slice(&om);
        pp[c0..c0 + L].copy_from_slice(&op);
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
