//! The Lax–Friedrichs Hamiltonian of eq. (20) on the grid (dV/dtau at every node), its SIMD
//! builds, the node gradients for queries, and the dispatch from the run-time (scheme,
//! dimension) to the monomorphised kernels.

use super::grid::Layout;
use super::real::Real;
use super::stencil::{Eno2Stencil, FirstOrderStencil, Stencil, Weno5Stencil};
use super::{GridBuffer, UpwindScheme};

/// Coefficients of the linear Hamiltonian (eq. 20), as plain arrays for the kernel.
#[derive(Debug, Clone, Copy)]
pub(super) struct Coeffs {
    /// A (row-major).
    pub(super) a: [[f64; 3]; 3],
    /// E + B u_c.
    pub(super) drift: [f64; 3],
    pub(super) b: [f64; 3],
    pub(super) u_r: f64,
    /// Whether the disturbance term is on (the robust variant's game).
    pub(super) robust: bool,
    /// The disturbance box's half-widths r_i (its centre is in `drift`).
    pub(super) w_r: [f64; 3],
}

impl Coeffs {
    /// f0(x) = A x + E + B u_c.
    #[inline(always)]
    pub(super) fn f0(&self, x: &[f64; 3], dim: usize) -> [f64; 3] {
        let mut out = [0.0; 3];
        for r in 0..dim {
            let mut s = self.drift[r];
            for c in 0..dim {
                s += self.a[r][c] * x[c];
            }
            out[r] = s;
        }
        out
    }
}

/// dV/dtau at every node into `out` (unpadded): the Lax–Friedrichs Hamiltonian (module docs).
/// Uses the AVX-512 or AVX2 build of the same kernel where the CPU has it (identical results: Rust never
/// contracts a * b + c into an FMA, so both builds perform the same IEEE operations).
pub(super) fn rhs<S: Stencil, const D: usize, T: Real>(
    lay: &Layout,
    co: &Coeffs,
    src: &[T],
    out: &mut [T],
    scratch: &mut [T],
) {
    match crate::simd::level() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX-512F on this CPU, the only requirement of `rhs_avx512`.
        crate::simd::Level::Avx512 => unsafe { rhs_avx512::<S, D, T>(lay, co, src, out, scratch) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX2 on this CPU, the only requirement of `rhs_avx2`.
        crate::simd::Level::Avx2 => unsafe { rhs_avx2::<S, D, T>(lay, co, src, out, scratch) },
        _ => rhs_lanes::<S, D, T>(lay, co, src, out, scratch),
    }
}

/// [`rhs_kernel`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn rhs_avx2<S: Stencil, const D: usize, T: Real>(
    lay: &Layout,
    co: &Coeffs,
    src: &[T],
    out: &mut [T],
    scratch: &mut [T],
) {
    rhs_lanes::<S, D, T>(lay, co, src, out, scratch);
}

/// [`rhs_kernel`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn rhs_avx512<S: Stencil, const D: usize, T: Real>(
    lay: &Layout,
    co: &Coeffs,
    src: &[T],
    out: &mut [T],
    scratch: &mut [T],
) {
    rhs_lanes::<S, D, T>(lay, co, src, out, scratch);
}

/// [`rhs_kernel`] with its chunk `L` = the lanes of `T` (a constant: one branch is compiled).
#[inline(always)]
pub(super) fn rhs_lanes<S: Stencil, const D: usize, T: Real>(
    lay: &Layout,
    co: &Coeffs,
    src: &[T],
    out: &mut [T],
    scratch: &mut [T],
) {
    if T::LANES == 16 {
        rhs_kernel::<S, D, T, 16>(lay, co, src, out, scratch);
    } else {
        rhs_kernel::<S, D, T, 8>(lay, co, src, out, scratch);
    }
}

/// The per-line kernel: for each axis, one loop over the line computes both one-sided
/// derivatives of every node into a line-sized scratch (six loops' worth of data in L1, never a
/// grid-sized derivative array); a last loop forms the Hamiltonian (eq. 20) with the
/// Lax–Friedrichs dissipation.
///
/// Every loop runs over `lay.line` entries, the line's nodes rounded up to whole 64-byte
/// vectors, in chunks of exactly one vector: the compiler vectorises each chunk completely and
/// there is no scalar remainder (with 21 or 41 nodes a line, the remainder's scalar iterations
/// once cost as much as the vector ones). The entries past the last node read ghost cells, the
/// next line's values and the arrays' slack; they are computed and discarded, and the result at
/// every node is the same as a node-by-node loop's, bit for bit.
#[inline(always)]
pub(super) fn rhs_kernel<S: Stencil, const D: usize, T: Real, const L: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[T],
    out: &mut [T],
    scratch: &mut [T],
) {
    let last = D - 1;
    let n = lay.n[last];
    let line = lay.line;
    let c = T::from_f64;
    // The coefficients enter T here, each computed in f64 first (so the f64 build's arithmetic
    // is unchanged).
    let inv_dx = [c(1.0 / lay.dx[0]), c(1.0 / lay.dx[1]), c(1.0 / lay.dx[2])];
    let col_last = [
        c(co.a[0][last] * lay.dx[last]),
        c(co.a[1][last] * lay.dx[last]),
        c(co.a[2][last] * lay.dx[last]),
    ];
    let b_abs_ur = [
        c(co.b[0].abs() * co.u_r),
        c(co.b[1].abs() * co.u_r),
        c(co.b[2].abs() * co.u_r),
    ];
    let b = [c(co.b[0]), c(co.b[1]), c(co.b[2])];
    let w_r = [c(co.w_r[0]), c(co.w_r[1]), c(co.w_r[2])];
    let u_r = c(co.u_r);
    let (pm_all, rest) = scratch.split_at_mut(D * line);
    let (pp_all, rest) = rest.split_at_mut(D * line);
    let (h, rest) = rest.split_at_mut(line);
    // The node index along the line as a T, once per call (an integer-to-float conversion in
    // the loop would not vectorise everywhere).
    let (jf, work) = rest.split_at_mut(line);
    for (j, v) in jf.iter_mut().enumerate() {
        *v = c(j as f64);
    }
    lay.for_each_line(
        #[inline(always)]
        |start| {
            let base = lay.pidx(start);
            let ubase = lay.uidx(start);
            let mut x0 = [0.0; 3];
            for a in 0..D {
                x0[a] = lay.lo[a] + start[a] as f64 * lay.dx[a];
            }
            let f_line = co.f0(&x0, D).map(c);
            for a in 0..D {
                let (pm, pp) = (
                    &mut pm_all[a * line..(a + 1) * line],
                    &mut pp_all[a * line..(a + 1) * line],
                );
                S::line::<T, L>(src, base, lay.stride[a], line, inv_dx[a], pm, pp, work);
            }
            // The nominal Hamiltonian, or the game's (the robust variant: + sum_a r_a |p_a| and
            // r_a in the dissipation); two copies of one loop so that the nominal one keeps its
            // arithmetic, and its bits, unchanged.
            if co.robust {
                hamiltonian_chunks::<D, T, L, true>(
                    line, &f_line, &col_last, &b, &b_abs_ur, &w_r, u_r, jf, pm_all, pp_all, h,
                );
            } else {
                hamiltonian_chunks::<D, T, L, false>(
                    line, &f_line, &col_last, &b, &b_abs_ur, &w_r, u_r, jf, pm_all, pp_all, h,
                );
            }
            out[ubase..ubase + n].copy_from_slice(&h[..n]);
        },
    );
}

/// The Hamiltonian (eq. 20) with the Lax–Friedrichs dissipation over one line's chunks, from
/// the one-sided derivatives in `pm_all` / `pp_all`; with `W`, the robust game's disturbance term.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn hamiltonian_chunks<const D: usize, T: Real, const L: usize, const W: bool>(
    line: usize,
    f_line: &[T; 3],
    col_last: &[T; 3],
    b: &[T; 3],
    b_abs_ur: &[T; 3],
    w_r: &[T; 3],
    u_r: T,
    jf: &[T],
    pm_all: &[T],
    pp_all: &[T],
    h: &mut [T],
) {
    let half = T::from_f64(0.5);
    for c0 in (0..line).step_by(L) {
        let chunk = |v: &[T], a: usize| -> [T; L] {
            let o = a * line + c0;
            <[T; L]>::try_from(&v[o..o + L]).unwrap_or([T::ZERO; L])
        };
        let jf = chunk(jf, 0);
        let h = &mut h[c0..c0 + L];
        let mut pf = [T::ZERO; L];
        let mut pb = [T::ZERO; L];
        let mut pw = [T::ZERO; L];
        let mut diss = [T::ZERO; L];
        for a in 0..D {
            let (pm, pp) = (chunk(pm_all, a), chunk(pp_all, a));
            for l in 0..L {
                let (m, p) = (pm[l], pp[l]);
                let f0 = f_line[a] + col_last[a] * jf[l];
                let avg = half * (m + p);
                pf[l] += avg * f0;
                pb[l] += avg * b[a];
                if W {
                    pw[l] += w_r[a] * avg.abs();
                    diss[l] += (f0.abs() + b_abs_ur[a] + w_r[a]) * (p - m);
                } else {
                    diss[l] += (f0.abs() + b_abs_ur[a]) * (p - m);
                }
            }
        }
        for l in 0..L {
            h[l] = if W {
                pf[l] - u_r * pb[l].abs() + pw[l] + half * diss[l]
            } else {
                pf[l] - u_r * pb[l].abs() + half * diss[l]
            };
        }
    }
}

/// Node gradients (p- + p+)/2 into `grads[a]`: the same line traversal and the same one-sided
/// derivatives as [`rhs_kernel`] (`scratch` as there).
pub(super) fn gradients<S: Stencil, const D: usize, T: Real>(
    lay: &Layout,
    src: &[T],
    grads: &mut [impl GridBuffer<T>; 3],
    scratch: &mut [T],
) {
    if T::LANES == 16 {
        gradients_lanes::<S, D, T, 16>(lay, src, grads, scratch);
    } else {
        gradients_lanes::<S, D, T, 8>(lay, src, grads, scratch);
    }
}

fn gradients_lanes<S: Stencil, const D: usize, T: Real, const L: usize>(
    lay: &Layout,
    src: &[T],
    grads: &mut [impl GridBuffer<T>; 3],
    scratch: &mut [T],
) {
    let last = D - 1;
    let n = lay.n[last];
    let line = lay.line;
    let c = T::from_f64;
    let inv_dx = [c(1.0 / lay.dx[0]), c(1.0 / lay.dx[1]), c(1.0 / lay.dx[2])];
    let half = c(0.5);
    let (pm_all, rest) = scratch.split_at_mut(D * line);
    let (pp_all, work) = rest.split_at_mut(D * line);
    lay.for_each_line(|start| {
        let base = lay.pidx(start);
        let ubase = lay.uidx(start);
        for a in 0..D {
            let (pm, pp) = (
                &mut pm_all[a * line..(a + 1) * line],
                &mut pp_all[a * line..(a + 1) * line],
            );
            S::line::<T, L>(src, base, lay.stride[a], line, inv_dx[a], pm, pp, work);
            let g = &mut grads[a][ubase..ubase + n];
            for j in 0..n {
                g[j] = half * (pm[j] + pp[j]);
            }
        }
    });
}

/// Code generic over the scheme and the dimension, run with the (scheme, dimension) of a solve:
/// the one place they become types.
pub(super) trait WithStencil {
    /// The result.
    type Output;
    /// Runs with stencil `S` in dimension `D`.
    fn run<S: Stencil, const D: usize>(self) -> Self::Output;
}

/// Runs `w` for `scheme` in dimension `dim` (2 or 3).
pub(super) fn with_stencil<W: WithStencil>(scheme: UpwindScheme, dim: usize, w: W) -> W::Output {
    match (scheme, dim) {
        (UpwindScheme::FirstOrder, 2) => w.run::<FirstOrderStencil, 2>(),
        (UpwindScheme::FirstOrder, _) => w.run::<FirstOrderStencil, 3>(),
        (UpwindScheme::Eno2, 2) => w.run::<Eno2Stencil, 2>(),
        (UpwindScheme::Eno2, _) => w.run::<Eno2Stencil, 3>(),
        (UpwindScheme::Weno5, 2) => w.run::<Weno5Stencil, 2>(),
        (UpwindScheme::Weno5, _) => w.run::<Weno5Stencil, 3>(),
    }
}
