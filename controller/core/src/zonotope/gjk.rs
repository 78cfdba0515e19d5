//! Projection onto a zonotope by the Gilbert–Johnson–Keerthi distance algorithm (module docs of
//! [`crate::zonotope`]), Johnson's sub-simplex step, and the coefficient vector of the closest
//! point.

use super::view::sign;
use super::{
    CONTAINMENT_REL_TOL, DistanceQuery, GJK_ABS_TOL, GJK_MAX_ITERATIONS, GJK_REL_TOL, MAX_DIM,
    Projection, ZonoRef, ZonotopeError,
};
use crate::Vector;

impl<V: Vector> ZonoRef<'_, V> {
    /// GJK distance query from `y` without forming the coefficients: the cheap part of
    /// [`ZonoRef::project_into`]. `scale` is the problem's length scale
    /// (||c - y|| + sum ||g_i||_1; computed if `None`), which sets the containment tolerance
    /// 1e-11 * scale. Finish with [`ZonoRef::coefficients`] when the coefficients are needed.
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn distance_query(
        &self,
        y: V,
        warm: Option<V>,
        scale: Option<f64>,
    ) -> Result<DistanceQuery<V>, ZonotopeError> {
        if !y.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "query point",
            });
        }
        let scale = scale
            .unwrap_or_else(|| self.scale(y))
            .max(f64::MIN_POSITIVE);
        let tol_abs = CONTAINMENT_REL_TOL * scale;
        let (simplex, v, iterations, converged) = self.gjk(y, warm, tol_abs);
        let d = v.length();
        let inside = d <= tol_abs;
        Ok(DistanceQuery {
            simplex,
            distance: if inside { 0.0 } else { d },
            inside,
            iterations,
            converged,
            direction: if inside { V::ZERO } else { -v / d },
        })
    }

    /// The coefficients alpha (written to `alpha[..p]`) and the point c + G alpha of a finished
    /// [`DistanceQuery`] on this zonotope: alpha = sum_k lambda_k sign(d_k . g_i), a convex
    /// combination of the sign patterns of the simplex's vertices.
    ///
    /// # Panics
    /// If `alpha` is shorter than the number of generators (a bug in the caller).
    pub fn coefficients(&self, q: &DistanceQuery<V>, alpha: &mut [f64]) -> V {
        let s = &q.simplex;
        for (i, g) in self.generators.iter().enumerate() {
            let mut a: f64 = 0.0;
            for k in 0..s.len {
                a += s.lambda[k] * sign(s.dirs[k].dot(*g));
            }
            alpha[i] = a.clamp(-1.0, 1.0);
        }
        self.point_at(alpha)
    }

    /// Runs GJK from `y`; returns the final simplex (relative to y), the closest point relative
    /// to y, and the iteration count and convergence flag.
    pub(super) fn gjk(&self, y: V, warm: Option<V>, tol_abs: f64) -> (Simplex<V>, V, usize, bool) {
        const { assert!(V::DIM <= MAX_DIM, "zonotope code supports n <= 4") };
        let mut simplex = Simplex::<V>::new();
        // v: the current closest point of the simplex, relative to y. Before the first support
        // point it is only a search direction.
        let mut v = match warm {
            Some(w) if w.is_finite() && w.dot(w) > 0.0 => w,
            _ => self.center - y,
        };
        // Rounding floor of the termination test: the closest point of a simplex of points of size
        // ~scale carries an absolute error of a few ulps of scale.
        let scale = tol_abs / CONTAINMENT_REL_TOL;
        let gap_floor = GJK_ABS_TOL * scale * scale;
        let mut iterations = 0;
        while iterations < GJK_MAX_ITERATIONS {
            iterations += 1;
            let d = -v;
            let w = self.support_point(d) - y;
            if simplex.len > 0 {
                let vv = v.dot(v);
                if vv - v.dot(w) <= GJK_REL_TOL * vv + gap_floor || simplex.contains_point(w) {
                    return (simplex, v, iterations, true);
                }
            }
            let previous = simplex;
            let vv_before = if simplex.len > 0 {
                v.dot(v)
            } else {
                f64::INFINITY
            };
            simplex.push(w, d);
            v = simplex.reduce_to_closest();
            if v.dot(v) >= vv_before {
                // No progress: rounding has the last word. Keep the better simplex.
                simplex = previous;
                return (simplex, simplex.closest(), iterations, true);
            }
            if simplex.len == V::DIM + 1 || v.dot(v) <= tol_abs * tol_abs {
                // The origin (y) is inside the simplex, hence inside Z.
                return (simplex, v, iterations, true);
            }
        }
        (simplex, v, iterations, false)
    }

    /// Euclidean projection of `y` onto Z; writes the coefficients alpha (one per generator, in
    /// [-1, 1]) into `alpha[..p]`. `warm` is an optional search direction (e.g. the
    /// [`Projection::direction`] of a similar problem) that usually saves iterations.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if `alpha` is shorter than p, [`ZonotopeError::NonFinite`] if
    /// `y` is not finite.
    pub fn project_into(
        &self,
        y: V,
        alpha: &mut [f64],
        warm: Option<V>,
    ) -> Result<Projection<V>, ZonotopeError> {
        let p = self.generators.len();
        if alpha.len() < p {
            return Err(ZonotopeError::Capacity {
                capacity: alpha.len(),
                needed: p,
            });
        }
        let q = self.distance_query(y, warm, None)?;
        let point = self.coefficients(&q, alpha);
        let distance = (point - y).length();
        Ok(Projection {
            point,
            distance,
            inside: q.inside,
            iterations: q.iterations,
            converged: q.converged,
            direction: if q.inside {
                V::ZERO
            } else {
                (y - point) / distance
            },
        })
    }

    /// Euclidean distance from `y` to Z (0 inside), without the coefficients.
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn distance(&self, y: V) -> Result<f64, ZonotopeError> {
        Ok(self.distance_query(y, None, None)?.distance)
    }

    /// Whether `y` lies in Z (to a relative tolerance of 1e-11 of ||c - y|| + sum ||g_i||).
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn contains(&self, y: V) -> Result<bool, ZonotopeError> {
        Ok(self.distance(y)? == 0.0)
    }
}

/// The GJK simplex: up to n + 1 points w_k = (support point - y), the directions d_k that
/// produced them, and the barycentric weights of the current closest point.
#[derive(Debug, Clone, Copy)]
pub(super) struct Simplex<V> {
    pub(super) pts: [V; MAX_DIM + 1],
    pub(super) dirs: [V; MAX_DIM + 1],
    pub(super) lambda: [f64; MAX_DIM + 1],
    pub(super) len: usize,
}

impl<V: Vector> Simplex<V> {
    pub(super) fn new() -> Self {
        Self {
            pts: [V::ZERO; MAX_DIM + 1],
            dirs: [V::ZERO; MAX_DIM + 1],
            lambda: [0.0; MAX_DIM + 1],
            len: 0,
        }
    }

    /// The current closest point sum_k lambda_k w_k.
    pub(super) fn closest(&self) -> V {
        let mut v = V::ZERO;
        for k in 0..self.len {
            v += self.pts[k] * self.lambda[k];
        }
        v
    }

    pub(super) fn contains_point(&self, w: V) -> bool {
        self.pts[..self.len].contains(&w)
    }

    pub(super) fn push(&mut self, w: V, d: V) {
        // The simplex never holds more than n points here: n + 1 means "inside" and stops GJK.
        debug_assert!(self.len <= V::DIM);
        self.pts[self.len] = w;
        self.dirs[self.len] = d;
        self.len += 1;
    }

    /// Replaces the simplex by the smallest sub-simplex whose affine hull's closest point to the
    /// origin has positive barycentric weights and is nearest overall (Johnson's distance
    /// sub-algorithm, by enumeration of the at most 2^(n+1) - 1 subsets). Returns that point.
    pub(super) fn reduce_to_closest(&mut self) -> V {
        let m = self.len;
        let newest = m - 1;
        if m == 1 {
            self.lambda[0] = 1.0;
            return self.pts[0];
        }
        if m == 2 {
            // Segment [a, b] with b the newest: closed form.
            let (a, b) = (self.pts[0], self.pts[1]);
            let ab = b - a;
            let t = -a.dot(ab) / ab.dot(ab);
            if t > 0.0 && t < 1.0 {
                self.lambda[0] = 1.0 - t;
                self.lambda[1] = t;
                return a + ab * t;
            }
            if t <= 0.0 {
                // No progress beyond the old point; the caller stops.
                self.lambda[0] = 1.0;
                self.len = 1;
                return a;
            }
            // The newest point alone.
            self.pts[0] = b;
            self.dirs[0] = self.dirs[1];
            self.lambda[0] = 1.0;
            self.len = 1;
            return b;
        }
        // Only subsets that contain the newest point can improve on the previous simplex
        // (the classic GJK argument); a failure to improve is caught by the caller.
        let mut best_mask = 0usize;
        let mut best_vv = f64::INFINITY;
        let mut best_lambda = [0.0; MAX_DIM + 1];
        let mut best_v = V::ZERO;
        for rest in 0usize..(1 << newest) {
            let mask = rest | (1 << newest);
            let mut members = [0usize; MAX_DIM + 1];
            let mut c = 0;
            for i in 0..m {
                if mask & (1 << i) != 0 {
                    members[c] = i;
                    c += 1;
                }
            }
            let Some(lam) = affine_closest(&self.pts, &members[..c]) else {
                continue;
            };
            if c > 1 && lam[..c].iter().any(|&l| l <= 0.0) {
                continue;
            }
            let mut v = V::ZERO;
            for j in 0..c {
                v += self.pts[members[j]] * lam[j];
            }
            let vv = v.dot(v);
            if vv < best_vv {
                best_vv = vv;
                best_mask = mask;
                best_v = v;
                best_lambda = [0.0; MAX_DIM + 1];
                best_lambda[..c].copy_from_slice(&lam[..c]);
            }
        }
        // Compact to the chosen subset.
        let mut c = 0;
        for i in 0..m {
            if best_mask & (1 << i) != 0 {
                self.pts[c] = self.pts[i];
                self.dirs[c] = self.dirs[i];
                self.lambda[c] = best_lambda[c];
                c += 1;
            }
        }
        self.len = c;
        best_v
    }
}

/// Barycentric weights of the point of the affine hull of `pts[members]` closest to the origin,
/// or `None` when those points are affinely dependent (to a relative tolerance).
pub(super) fn affine_closest<V: Vector>(
    pts: &[V; MAX_DIM + 1],
    members: &[usize],
) -> Option<[f64; MAX_DIM + 1]> {
    let c = members.len();
    let mut lam = [0.0; MAX_DIM + 1];
    if c == 1 {
        lam[0] = 1.0;
        return Some(lam);
    }
    // Minimise || w0 + sum_i mu_i (w_i - w0) ||: normal equations M mu = -r.
    let k = c - 1;
    let w0 = pts[members[0]];
    let mut u = [V::ZERO; MAX_DIM];
    for i in 0..k {
        u[i] = pts[members[i + 1]] - w0;
    }
    let mut m = [[0.0; MAX_DIM + 1]; MAX_DIM];
    let mut diag_max: f64 = 0.0;
    for i in 0..k {
        for j in 0..k {
            m[i][j] = u[i].dot(u[j]);
        }
        m[i][k] = -u[i].dot(w0);
        diag_max = diag_max.max(m[i][i]);
    }
    if diag_max <= 0.0 {
        return None;
    }
    // Gaussian elimination with partial pivoting on the k x (k + 1) augmented matrix.
    for col in 0..k {
        let mut piv = col;
        for r in col + 1..k {
            if m[r][col].abs() > m[piv][col].abs() {
                piv = r;
            }
        }
        if m[piv][col].abs() <= 1e-13 * diag_max {
            return None;
        }
        m.swap(col, piv);
        for r in col + 1..k {
            let f = m[r][col] / m[col][col];
            for cc in col..=k {
                m[r][cc] -= f * m[col][cc];
            }
        }
    }
    let mut mu = [0.0; MAX_DIM];
    for i in (0..k).rev() {
        let mut s = m[i][k];
        for j in i + 1..k {
            s -= m[i][j] * mu[j];
        }
        mu[i] = s / m[i][i];
    }
    let mut sum = 0.0;
    for i in 0..k {
        lam[i + 1] = mu[i];
        sum += mu[i];
    }
    lam[0] = 1.0 - sum;
    Some(lam)
}
