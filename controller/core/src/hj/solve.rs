//! The solver: its workspace (the caller's buffers), validation of a problem, and the solve from
//! tau = 0 (V = l) to the horizon or the early stop.

use super::grid::Layout;
use super::kernel::{Coeffs, WithStencil, gradients, with_stencil};
use super::real::Real;
use super::stencil::{LINE_WORK_ARRAYS, Stencil};
use super::{
    BrtProblem, GridBuffer, HjError, MAX_NODES, MAX_STEPS, SolveReport, SolverSettings,
    TimeIntegrator,
};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{Matrix, Vector};

/// Line scratch arrays per axis: both one-sided derivatives.
const LINE_ARRAYS_PER_AXIS: usize = 2;
/// Line scratch arrays besides: the Hamiltonian and the node index as a real.
const LINE_ARRAYS_EXTRA: usize = 2;

/// The line scratch's length: the one-sided derivatives along every axis, the extra arrays, and
/// the stencil's work arrays (`len + L` each).
fn line_scratch_len(dim: usize, lay: &Layout) -> usize {
    (LINE_ARRAYS_PER_AXIS * dim + LINE_ARRAYS_EXTRA) * lay.line
        + LINE_WORK_ARRAYS * (lay.line + lay.lanes)
}

/// The solver workspace for a grid of `n0 x n1 (x n2)` nodes (one node on axis 2 in 2-D, at
/// most [`MAX_NODES`] in all), with state type `V` (2-D or 3-D), arrays of type `S` and the real
/// type `T` of the arrays and the kernel (f64 by default, or f32; `hj::real` says where values
/// cross between `T` and f64).
///
/// # Memory
/// Given once to [`HjSolver::with_buffers`], which asks for each array by length (in values of
/// `T`): three padded arrays (the value and two RK stages, each (n0 + 6)(n1 + 6)(n2 + 6) values
/// in 3-D, (n0 + 6)(n1 + 6) in 2-D, plus two 64-byte vectors of slack), two node arrays (dV/dtau
/// and the target function), n node arrays of gradients and a line scratch of (2 n + 2) L +
/// 3 (L + v) values, L the last axis's nodes rounded up to whole 64-byte vectors of v values
/// (8 f64 or 16 f32).
/// [`HjSolver::workspace_bytes`] gives the total (printed as `workspace_bytes` by
/// `zonoreach brt --json`), e.g.:
///
/// | 2-D nodes | f64 bytes | f32 bytes | 3-D nodes | f64 bytes | f32 bytes |
/// |---|---|---|---|---|---|
/// | 21^2 | 33 912 | 17 532 | 11^3 | 173 136 | 86 856 |
/// | 31^2 | 66 488 | 33 532 | 21^3 | 845 520 | 423 400 |
/// | 41^2 | 110 840 | 55 708 | 31^3 | 2 410 704 | 1 205 640 |
/// | 51^2 | 165 816 | 83 484 | 41^3 | 5 253 392 | 2 626 984 |
/// | 61^2 | 231 992 | 116 284 | | | |
/// | 81^2 | 398 520 | 199 836 | | | |
/// | 101^2 | 609 272 | 305 212 | | | |
/// | 201^2 | 2 336 760 | 1 168 668 | | | |
#[derive(Debug)]
pub struct HjSolver<V: Vector, S: GridBuffer<T>, T: Real = f64> {
    pub(super) lay: Layout,
    pub(super) value: S,
    pub(super) stage1: S,
    pub(super) stage2: S,
    pub(super) rate: S,
    pub(super) target: S,
    pub(super) grads: [S; 3],
    /// Per-line scratch: both one-sided derivatives of one line along every axis, the
    /// Hamiltonian, the node index and the stencil's work arrays (`line_scratch_len` values).
    pub(super) line: S,
    pub(super) problem: Option<BrtProblem<V>>,
    pub(super) settings: SolverSettings,
    pub(super) real: core::marker::PhantomData<T>,
}

impl<V: Vector, Buf: GridBuffer<T>, T: Real> HjSolver<V, Buf, T> {
    /// A solver for a grid of `nodes` per axis (`nodes[2] = 1` in 2-D) whose arrays come from
    /// `buffer(len)`, called once per array with the values of `T` it needs (the only memory the
    /// solver ever uses; zeroed or not: the padded arrays are zeroed here, every other entry is
    /// written before it is read).
    ///
    /// # Errors
    /// [`HjError::UnsupportedShape`] unless V is 2-D with `nodes[2] = 1` or 3-D;
    /// [`HjError::GridShape`] for an axis with fewer than 2 nodes or more than [`MAX_NODES`] in
    /// all; [`HjError::BufferTooSmall`] if a buffer is shorter than asked.
    pub fn with_buffers(
        nodes: [usize; 3],
        mut buffer: impl FnMut(usize) -> Buf,
    ) -> Result<Self, HjError> {
        let dim = V::DIM;
        if !(dim == 2 && nodes[2] == 1 || dim == 3) {
            return Err(HjError::UnsupportedShape { dim });
        }
        let total = nodes[0]
            .checked_mul(nodes[1])
            .and_then(|n| n.checked_mul(nodes[2]));
        if nodes[..dim].iter().any(|&n| n < 2) || total.is_none_or(|t| t > MAX_NODES) {
            return Err(HjError::GridShape { nodes });
        }
        let lay = Layout::new(dim, nodes, T::LANES);
        let p = lay.padded_len();
        let n = lay.nodes();
        let mut z = |len: usize| {
            let b = buffer(len);
            if b.len() < len {
                return Err(HjError::BufferTooSmall {
                    needed: len,
                    got: b.len(),
                });
            }
            Ok(b)
        };
        // The padded arrays zeroed once: the kernel's whole-vector lines also read ghost-cell
        // corners and the slack, which no solve writes (their results are discarded; zero
        // keeps them ordinary numbers, never a NaN or a slow subnormal from the caller's memory).
        let mut zeroed = |len: usize| {
            z(len).map(|mut b| {
                b[..len].fill(T::ZERO);
                b
            })
        };
        Ok(Self {
            lay,
            value: zeroed(p)?,
            stage1: zeroed(p)?,
            stage2: zeroed(p)?,
            rate: z(n)?,
            target: z(n)?,
            grads: [z(n)?, z(n)?, if dim == 3 { z(n)? } else { z(0)? }],
            line: z(line_scratch_len(dim, &lay))?,
            problem: None,
            settings: SolverSettings::default(),
            real: core::marker::PhantomData,
        })
    }

    /// The values of `T` [`HjSolver::with_buffers`] asks for, in all, for a grid of `nodes`.
    #[must_use]
    pub fn workspace_len(nodes: [usize; 3]) -> usize {
        let dim = V::DIM;
        let lay = Layout::new(dim, nodes, T::LANES);
        let p = lay.padded_len();
        let n = lay.nodes();
        3 * p + 2 * n + dim * n + line_scratch_len(dim, &lay)
    }

    /// Bytes of the workspace's arrays.
    #[must_use]
    pub fn workspace_bytes(&self) -> usize {
        core::mem::size_of::<T>() * Self::workspace_len(self.lay.n)
    }

    /// The precision of the arrays and the kernel.
    #[must_use]
    pub fn precision(&self) -> super::Precision {
        T::PRECISION
    }

    /// Nodes per axis.
    #[must_use]
    pub fn nodes(&self) -> [usize; 3] {
        self.lay.n
    }

    /// Grid spacing per axis of the last solve.
    #[must_use]
    pub fn spacing(&self) -> [f64; 3] {
        self.lay.dx
    }

    /// Coordinates of node `i` in the current box.
    #[must_use]
    pub fn node_position(&self, i: [usize; 3]) -> V {
        V::from_fn(|a| self.lay.lo[a] + i[a] as f64 * self.lay.dx[a])
    }

    /// The value at node `i` after the last solve.
    ///
    /// # Panics
    /// If `i` is out of range (a bug in the caller).
    #[must_use]
    pub fn node_value(&self, i: [usize; 3]) -> f64 {
        let n = self.lay.n;
        assert!(
            i[0] < n[0] && i[1] < n[1] && i[2] < n[2],
            "node {i:?} out of range"
        );
        self.value[self.lay.pidx(i)].to_f64()
    }

    /// The node gradient (p- + p+)/2 at node `i` after the last solve.
    ///
    /// # Panics
    /// If `i` is out of range (a bug in the caller).
    #[must_use]
    pub fn node_gradient(&self, i: [usize; 3]) -> V {
        let n = self.lay.n;
        assert!(
            i[0] < n[0] && i[1] < n[1] && i[2] < n[2],
            "node {i:?} out of range"
        );
        let u = self.lay.uidx(i);
        V::from_fn(|a| self.grads[a][u].to_f64())
    }

    /// Calls `f` with every node value in C order (axis 0 slowest), e.g. to write a .npy file.
    pub fn for_each_value(&self, mut f: impl FnMut(f64)) {
        let n = self.lay.n;
        for i0 in 0..n[0] {
            for i1 in 0..n[1] {
                for i2 in 0..n[2] {
                    f(self.value[self.lay.pidx([i0, i1, i2])].to_f64());
                }
            }
        }
    }

    fn validate(&self, p: &BrtProblem<V>, s: &SolverSettings) -> Result<(), HjError> {
        if !p.model.is_finite() {
            return Err(HjError::NonFiniteModel);
        }
        if !p.target_center.is_finite() {
            return Err(HjError::NonFinite {
                what: "target centre",
            });
        }
        if !(p.target_radius.is_finite() && p.target_radius > 0.0) {
            return Err(HjError::InvalidRadius {
                radius: p.target_radius,
            });
        }
        if !(p.horizon.is_finite() && p.horizon > 0.0) {
            return Err(HjError::InvalidHorizon { horizon: p.horizon });
        }
        if !(s.cfl > 0.0 && s.cfl <= 1.0) {
            return Err(HjError::InvalidCfl { cfl: s.cfl });
        }
        if let Some((lo, hi)) = p.disturbance
            && let Some(axis) =
                (0..V::DIM).find(|&a| !(lo[a].is_finite() && hi[a].is_finite() && lo[a] <= hi[a]))
        {
            return Err(HjError::InvalidDisturbance { axis });
        }
        for axis in 0..V::DIM {
            let (lo, hi) = (p.lo[axis], p.hi[axis]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(HjError::InvalidBox { axis, lo, hi });
            }
            let nodes = self.lay.n[axis];
            let min = s.scheme.min_nodes();
            if nodes < min {
                return Err(HjError::TooFewNodes {
                    axis,
                    nodes,
                    scheme: s.scheme,
                    min,
                });
            }
        }
        if let Some(es) = p.early_stop
            && !(es.state.is_finite() && es.threshold.is_finite())
        {
            return Err(HjError::NonFinite {
                what: "early-stop state or threshold",
            });
        }
        Ok(())
    }

    /// Solves the BRT of `problem` from tau = 0 (V = l) to tau = T (or the early stop).
    ///
    /// # Errors
    /// A typed [`HjError`] for invalid input (before any work), or
    /// [`HjError::NonFiniteValue`] if the solve produced a non-finite value.
    pub fn solve(
        &mut self,
        problem: &BrtProblem<V>,
        settings: &SolverSettings,
    ) -> Result<SolveReport, HjError> {
        self.solve_by(problem, settings, |integrate| {
            with_stencil(settings.scheme, V::DIM, integrate)
        })
    }

    /// [`HjSolver::solve`] with the time loop run by `run` (which chooses the stencil type: the
    /// tests run a reference stencil through it).
    pub(super) fn solve_by(
        &mut self,
        problem: &BrtProblem<V>,
        settings: &SolverSettings,
        run: impl FnOnce(Integrate<'_, V, Buf, T>) -> Result<(), HjError>,
    ) -> Result<SolveReport, HjError> {
        self.problem = None;
        self.validate(problem, settings)?;
        let dim = V::DIM;
        let mut lay = self.lay;
        for a in 0..dim {
            lay.lo[a] = problem.lo[a];
            lay.dx[a] = (problem.hi[a] - problem.lo[a]) / (lay.n[a] - 1) as f64;
            lay.periodic[a] = problem.periodic[a];
        }
        self.lay = lay;
        let co = self.coeffs(problem);

        // Target function l(x) = ||x - c|| - r at the nodes, and V(0) = l.
        let c = problem.target_center;
        let period = |a: usize| problem.hi[a] - problem.lo[a];
        lay.for_each_line(|start| {
            for j in 0..lay.n[lay.last()] {
                let mut i = start;
                i[lay.last()] = j;
                let mut d2 = 0.0;
                for a in 0..dim {
                    let mut d = lay.lo[a] + i[a] as f64 * lay.dx[a] - c[a];
                    if lay.periodic[a] {
                        let t = period(a);
                        d -= t * (d / t).round();
                    }
                    d2 += d * d;
                }
                let l = T::from_f64(d2.sqrt() - problem.target_radius);
                self.target[lay.uidx(i)] = l;
                self.value[lay.pidx(i)] = l;
            }
        });
        lay.fill_ghosts(&mut self.value);

        // CFL time step from the corners (alpha is convex in x).
        let mut rate_max: f64 = 0.0;
        for corner in 0..(1usize << dim) {
            let mut x = [0.0; 3];
            for a in 0..dim {
                x[a] = if corner & (1 << a) != 0 {
                    problem.hi[a]
                } else {
                    problem.lo[a]
                };
            }
            let f0 = co.f0(&x, dim);
            let mut r = 0.0;
            for a in 0..dim {
                let w = if co.robust { co.w_r[a] } else { 0.0 };
                r += (f0[a].abs() + co.b[a].abs() * co.u_r + w) / lay.dx[a];
            }
            rate_max = rate_max.max(r);
        }
        let dt_cfl = if rate_max > 0.0 {
            settings.cfl / rate_max
        } else {
            problem.horizon
        };
        let needed = ((problem.horizon / dt_cfl) * (1.0 - 1e-12)).ceil().max(1.0);
        if needed.is_nan() || needed > MAX_STEPS as f64 {
            return Err(HjError::TooManySteps {
                needed,
                limit: MAX_STEPS,
            });
        }
        let steps = needed as usize;
        let dt = problem.horizon / steps as f64;

        let mut report = SolveReport {
            steps: 0,
            dt,
            time: 0.0,
            stopped_early: false,
        };
        run(Integrate {
            solver: self,
            problem,
            co: &co,
            integrator: settings.integrator,
            steps,
            dt,
            report: &mut report,
        })?;
        self.problem = Some(*problem);
        self.settings = *settings;
        Ok(report)
    }

    pub(super) fn coeffs(&self, p: &BrtProblem<V>) -> Coeffs {
        let mut a = [[0.0; 3]; 3];
        let mut drift = [0.0; 3];
        let mut b = [0.0; 3];
        let mut w_r = [0.0; 3];
        let mut d = p.model.e + p.model.b * p.input.center();
        // The game's disturbance: its centre joins the drift, its half-widths the Hamiltonian
        // (only when robust, so the nominal coefficients keep their bits).
        if let Some((lo, hi)) = p.disturbance {
            d += (lo + hi) * 0.5;
            for r in 0..V::DIM {
                w_r[r] = 0.5 * (hi[r] - lo[r]);
            }
        }
        for r in 0..V::DIM {
            for c in 0..V::DIM {
                a[r][c] = p.model.a.get(r, c);
            }
            drift[r] = d[r];
            b[r] = p.model.b[r];
        }
        Coeffs {
            a,
            drift,
            b,
            u_r: p.input.radius(),
            robust: p.disturbance.is_some(),
            w_r,
        }
    }

    fn first_non_finite(&self) -> Option<[usize; 3]> {
        let lay = self.lay;
        let mut found = None;
        lay.for_each_line(|start| {
            if found.is_some() {
                return;
            }
            let base = lay.pidx(start);
            let n = lay.n[lay.last()];
            if let Some(j) = self.value[base..base + n]
                .iter()
                .position(|v| !v.is_finite())
            {
                let mut i = start;
                i[lay.last()] = j;
                found = Some(i);
            }
        });
        found
    }
}

/// The time loop of one solve and the final node gradients, for one (scheme, dimension).
pub(super) struct Integrate<'a, V: Vector, Buf: GridBuffer<T>, T: Real> {
    solver: &'a mut HjSolver<V, Buf, T>,
    problem: &'a BrtProblem<V>,
    co: &'a Coeffs,
    integrator: TimeIntegrator,
    steps: usize,
    dt: f64,
    report: &'a mut SolveReport,
}

impl<V: Vector, Buf: GridBuffer<T>, T: Real> WithStencil for Integrate<'_, V, Buf, T> {
    type Output = Result<(), HjError>;

    fn run<S: Stencil, const D: usize>(self) -> Result<(), HjError> {
        let Self {
            solver,
            problem,
            co,
            integrator,
            steps,
            dt,
            report,
        } = self;
        let dt_t = T::from_f64(dt);
        for step in 0..steps {
            solver.step::<S, D>(co, dt_t, integrator);
            report.steps = step + 1;
            report.time = if step + 1 == steps {
                problem.horizon
            } else {
                (step + 1) as f64 * dt
            };
            if let Some(node) = solver.first_non_finite() {
                return Err(HjError::NonFiniteValue {
                    node,
                    time: report.time,
                });
            }
            if let Some(es) = problem.early_stop
                && let Ok(v) = solver.interpolate_current(es.state)
                && v <= es.threshold
            {
                report.stopped_early = step + 1 < steps;
                break;
            }
        }
        let lay = solver.lay;
        gradients::<S, D, T>(&lay, &solver.value, &mut solver.grads, &mut solver.line);
        Ok(())
    }
}
