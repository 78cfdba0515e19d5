//! Fixed-capacity zonotopes (eq. 11): Z = { c + sum_i alpha_i g_i | alpha_i in [-1, 1] }.
//!
//! [`Zonotope`] owns its generators in a `heapless::Vec` whose capacity `P` is a const generic;
//! [`ZonoRef`] is a borrowed view (a centre and a slice of generators), which is how the forward
//! tube exposes its reachable sets without copying their shared generators. Nothing here
//! allocates, and exceeding a capacity is a [`ZonotopeError::Capacity`], never a panic or a
//! truncation.
//!
//! # Projection
//! The Euclidean projection of a point onto a zonotope is computed by the
//! Gilbert–Johnson–Keerthi (GJK) distance algorithm (Gilbert, Johnson and Keerthi, "A fast
//! procedure for computing the distance between complex objects in three-dimensional space",
//! IEEE J. Robotics and Automation 4(2), 1988), which only needs the support point of the
//! zonotope, O(p n). The closest point is a convex combination of at most n + 1 vertices; each
//! vertex is c + sum_i s_i g_i for a sign pattern s, so the convex combination of the sign
//! patterns is a coefficient vector alpha in [-1, 1]^p that reproduces the closest point. For the
//! forward tube these coefficients are the admissible input sequence (NOTES.md). On polytopes GJK
//! terminates finitely; a cap on the iterations is reported in [`Projection::converged`].

#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{InputBox, Vector};
use core::fmt;
use heapless::Vec as HVec;

/// The largest state dimension the zonotope code supports (the GJK simplex holds n + 1 points).
pub const MAX_DIM: usize = 4;

/// Upper bound on GJK iterations; reaching it is reported, not an error.
const GJK_MAX_ITERATIONS: usize = 256;

/// Relative tolerance of GJK's termination test ||v||^2 - v.w <= TOL ||v||^2.
const GJK_REL_TOL: f64 = 1e-13;

/// Absolute floor of GJK's termination test, relative to the squared extent of the problem.
const GJK_ABS_TOL: f64 = 1e-15;

/// Relative size (to the zonotope's extent) below which a distance counts as zero.
const CONTAINMENT_REL_TOL: f64 = 1e-11;

/// Why a zonotope operation failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZonotopeError {
    /// The result would need more generators than the compiled capacity.
    Capacity {
        /// The compiled capacity (the const generic `P`, or the length of a caller's buffer).
        capacity: usize,
        /// How many generators the operation needed.
        needed: usize,
    },
    /// A centre, generator, point or box bound is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A reduction order below 1.
    InvalidOrder {
        /// The order given.
        order: usize,
    },
    /// A state-space box with lo > hi in some component.
    InvertedBox {
        /// The component.
        axis: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
}

impl fmt::Display for ZonotopeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Capacity { capacity, needed } => write!(
                f,
                "zonotope needs {needed} generators but its capacity is {capacity}; \
                 reduce the order first or compile with a larger capacity"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::InvalidOrder { order } => {
                write!(
                    f,
                    "reduction order {order} is invalid; it must be at least 1"
                )
            }
            Self::InvertedBox { axis, lo, hi } => write!(
                f,
                "box component {axis} is inverted (lo = {lo} > hi = {hi}); give lo <= hi"
            ),
        }
    }
}

impl core::error::Error for ZonotopeError {}

/// Order-reduction methods. Both keep the generators that matter most and replace the rest by
/// their interval hull (a box, n axis-aligned generators), so the result always contains the
/// original zonotope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReductionMethod {
    /// A. Girard, "Reachability of uncertain linear systems using zonotopes", HSCC 2005:
    /// generators ranked by ||g||_1 - ||g||_inf (how far they are from axis-aligned; an
    /// axis-aligned generator loses nothing when boxed).
    Girard,
    /// C. Combastel, "A state bounding observer based on zonotopes", ECC 2003: generators ranked
    /// by their Euclidean length ||g||_2.
    Combastel,
}

/// The result of projecting a point y onto a zonotope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection<V> {
    /// The closest point of the zonotope, c + G alpha for the returned coefficients.
    pub point: V,
    /// Euclidean distance ||point - y|| (0 when y is inside).
    pub distance: f64,
    /// Whether y lies in the zonotope (distance below the containment tolerance).
    pub inside: bool,
    /// GJK iterations taken.
    pub iterations: usize,
    /// False if GJK stopped at its iteration cap; `point` is then still a point of the zonotope
    /// and `distance` an upper bound.
    pub converged: bool,
    /// The final search direction y - point scaled to unit length, or zero when inside; a good
    /// warm start for the projection of a nearby problem.
    pub direction: V,
}

/// A finished GJK distance query ([`ZonoRef::distance_query`]); the coefficients of the closest
/// point follow from it with [`ZonoRef::coefficients`].
#[derive(Debug, Clone, Copy)]
pub struct DistanceQuery<V> {
    simplex: Simplex<V>,
    /// Distance from the query point to the zonotope (0 inside).
    pub distance: f64,
    /// Whether the query point is inside (distance below 1e-11 of the problem's scale).
    pub inside: bool,
    /// GJK iterations taken.
    pub iterations: usize,
    /// False if GJK stopped at its iteration cap.
    pub converged: bool,
    /// Unit direction from the closest point to the query point (zero inside).
    pub direction: V,
}

/// A borrowed zonotope: centre and a slice of generators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZonoRef<'a, V> {
    /// Centre c.
    pub center: V,
    /// Generators g_1..g_p.
    pub generators: &'a [V],
}

#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl<'a, V: Vector> ZonoRef<'a, V> {
    /// A view of centre `center` with `generators`.
    #[must_use]
    pub fn new(center: V, generators: &'a [V]) -> Self {
        Self { center, generators }
    }

    /// Number of generators p.
    #[must_use]
    pub fn len(&self) -> usize {
        self.generators.len()
    }

    /// Whether there are no generators (the zonotope is the single point c).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.generators.is_empty()
    }

    /// The interval hull [c - sum |g_i|, c + sum |g_i|] as (lo, hi).
    #[must_use]
    pub fn interval_hull(&self) -> (V, V) {
        let mut r = V::ZERO;
        for &g in self.generators {
            r += g.abs();
        }
        (self.center - r, self.center + r)
    }

    /// The support function h(d) = max over z in Z of d.z = d.c + sum |d.g_i|.
    #[inline]
    #[must_use]
    pub fn support(&self, d: V) -> f64 {
        let mut h = d.dot(self.center);
        for &g in self.generators {
            h += d.dot(g).abs();
        }
        h
    }

    /// A support point: a maximiser of d.z over Z, c + sum sign(d.g_i) g_i (generators with
    /// d.g_i = 0 get coefficient 0).
    #[inline]
    #[must_use]
    pub fn support_point(&self, d: V) -> V {
        let mut p = self.center;
        for &g in self.generators {
            let s = d.dot(g);
            if s > 0.0 {
                p += g;
            } else if s < 0.0 {
                p -= g;
            }
        }
        p
    }

    /// c + G alpha.
    ///
    /// # Panics
    /// If `alpha` is shorter than the number of generators.
    #[must_use]
    pub fn point_at(&self, alpha: &[f64]) -> V {
        let mut p = self.center;
        for (g, &a) in self.generators.iter().zip(&alpha[..self.generators.len()]) {
            p += *g * a;
        }
        p
    }

    /// A length scale of the zonotope and a query point: ||c - y|| + sum ||g_i||_1 (the 1-norm
    /// avoids a square root per generator).
    fn scale(&self, y: V) -> f64 {
        let mut s = (self.center - y).length();
        for &g in self.generators {
            s += g.norm_l1();
        }
        s
    }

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
            let mut a = 0.0;
            for k in 0..s.len {
                a += s.lambda[k] * sign(s.dirs[k].dot(*g));
            }
            alpha[i] = a.clamp(-1.0, 1.0);
        }
        self.point_at(alpha)
    }

    /// Runs GJK from `y`; returns the final simplex (relative to y), the closest point relative
    /// to y, and the iteration count and convergence flag.
    fn gjk(&self, y: V, warm: Option<V>, tol_abs: f64) -> (Simplex<V>, V, usize, bool) {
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

    /// Depth of `y` inside Z: the distance from y to the boundary, min over facets of the
    /// distance to the facet's hyperplane (0 if Z has no interior). Facet normals of a
    /// zonotope are orthogonal complements of n - 1 of its generators; all such combinations are
    /// enumerated (p, p(p-1)/2, ... of them for n = 2, 3, ...). Only meaningful for y inside Z.
    #[must_use]
    pub fn depth(&self, y: V) -> f64 {
        self.depth_normal(y).0
    }

    /// [`ZonoRef::depth`] and the unit outward normal of the nearest facet (sign chosen so that
    /// it points from the centre's side to y's side, n.(y - c) >= 0): the gradient with
    /// respect to y of the signed distance -depth inside Z (a one-sided choice where two facets
    /// are equally near; the first in lexicographic order of generator indices wins). The normal
    /// is zero when Z has no interior. Cost: C(p, n-1) facets of O(p) each.
    ///
    /// Every facet normal is evaluated (the minimum over the facets is the exact depth; any
    /// other unit direction would only give an upper bound). The facets are grouped by their
    /// first n - 2 generators T (none for n = 2): the normal of T + {c} is linear in c, M_T c
    /// ([`ZonoRef::facet_map`], built once per T), and is never normalised except for the
    /// winner (the gap h(n) - |n.(y - c)| is compared with best^2 |n|^2). The support sums
    /// h(n) = sum_i |n.g_i| of a batch of 64 facets are formed in blocks of 8 facets across
    /// all generators ([`facet_supports`]), which vectorises without reordering any sum; on the
    /// 4-D chain with 30 generators (4060 facets) this is 46 µs against 299 µs for the plain
    /// loop (`cargo bench -p zonoreach-benches --bench exact -- exact_inside`).
    #[must_use]
    pub fn depth_normal(&self, y: V) -> (f64, V) {
        let n = V::DIM;
        let p = self.generators.len();
        if p + 1 < n {
            return (0.0, V::ZERO);
        }
        let rel = y - self.center;
        let mut best = f64::INFINITY;
        let mut best_normal = V::ZERO;
        let mut batch = FacetBatch::new();
        let mut filled = 0;
        // Support sums for the batch, then the facets in their (lexicographic) order.
        let mut flush = |batch: &mut FacetBatch, filled: usize| {
            facet_supports(self.generators, rel, batch, filled);
            for f in 0..filled {
                // The normals are not normalised: the facet's distance is gap / |n|. Compare
                // squares first (gap >= 0 for y inside) so that only a candidate pays the
                // square root and the division.
                let gap = batch.support[f] - batch.along[f].abs();
                let len2 = batch.length2[f];
                // The squares decide only when they neither overflow nor underflow.
                let bound = best * best * len2;
                if gap >= 0.0 && bound.is_normal() && gap * gap >= bound {
                    continue;
                }
                let len = len2.sqrt();
                let d = gap / len;
                if d < best {
                    best = d;
                    let nh = V::from_fn(|k| batch.normal[k][f]) / len;
                    best_normal = if batch.along[f] < 0.0 { -nh } else { nh };
                }
            }
        };
        // T: the first n - 2 generator indices of a facet, in lexicographic order.
        let t = n - 2;
        let mut idx = [0usize; MAX_DIM];
        for (i, slot) in idx.iter_mut().enumerate().take(t) {
            *slot = i;
        }
        'sets: loop {
            let first_c = if t == 0 { 0 } else { idx[t - 1] + 1 };
            let map = self.facet_map(&idx[..t]);
            for &g in &self.generators[first_c..] {
                let nr = V::from_fn(|r| (0..n).map(|k| map[r][k] * g[k]).sum());
                let len2 = nr.dot(nr);
                if len2.is_nan() || len2 <= 0.0 {
                    continue; // c in span T, or T dependent: no facet
                }
                for k in 0..n {
                    batch.normal[k][filled] = nr[k];
                }
                batch.length2[filled] = len2;
                filled += 1;
                if filled == FACET_BATCH {
                    flush(&mut batch, filled);
                    filled = 0;
                }
            }
            // Next combination of t indices whose facets still have a last index c.
            let mut j = t;
            loop {
                if j == 0 {
                    break 'sets;
                }
                j -= 1;
                // idx[j] may go up to p - 1 - (t - j) so that c = idx[t-1] + 1 <= p - 1.
                if idx[j] + (t - j) < p - 1 {
                    idx[j] += 1;
                    for l in j + 1..t {
                        idx[l] = idx[l - 1] + 1;
                    }
                    break;
                }
            }
        }
        flush(&mut batch, filled);
        if best.is_finite() {
            (best.max(0.0), best_normal)
        } else {
            (0.0, V::ZERO)
        }
    }

    /// The linear map M of the facets that contain the generators `set` (the first n - 2 of a
    /// facet): the normal of the facet set + {c} is M c, the (n-1)-fold cross product of the
    /// set's generators and c (`Vector::orthogonal_complement`, unnormalised; zero when they are
    /// linearly dependent). n = 2: the perpendicular; n = 3: a x c; n = 4: from the six 2 x 2
    /// minors p_ij = a_i b_j - a_j b_i of a and b.
    fn facet_map(&self, set: &[usize]) -> [[f64; MAX_DIM]; MAX_DIM] {
        let mut m = [[0.0; MAX_DIM]; MAX_DIM];
        match V::DIM {
            2 => {
                m[0][1] = -1.0;
                m[1][0] = 1.0;
            }
            3 => {
                let a = self.generators[set[0]];
                m[0] = [0.0, -a[2], a[1], 0.0];
                m[1] = [a[2], 0.0, -a[0], 0.0];
                m[2] = [-a[1], a[0], 0.0, 0.0];
            }
            _ => {
                let (a, b) = (self.generators[set[0]], self.generators[set[1]]);
                let q = |i: usize, j: usize| a[i] * b[j] - a[j] * b[i];
                let (p01, p02, p03) = (q(0, 1), q(0, 2), q(0, 3));
                let (p12, p13, p23) = (q(1, 2), q(1, 3), q(2, 3));
                m[0] = [0.0, -p23, p13, -p12];
                m[1] = [p23, 0.0, -p03, p02];
                m[2] = [-p13, p03, 0.0, -p01];
                m[3] = [p12, -p02, p01, 0.0];
            }
        }
        m
    }

    /// Signed distance of `y` to Z: the Euclidean distance when y is outside, minus the depth
    /// (distance to the nearest facet) when inside.
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn signed_distance(&self, y: V) -> Result<f64, ZonotopeError> {
        let d = self.distance(y)?;
        Ok(if d == 0.0 { -self.depth(y) } else { d })
    }
}

/// Facets per batch of [`ZonoRef::depth_normal`].
const FACET_BATCH: usize = 64; // a multiple of the kernel's 8 lanes

/// A batch of facet normals (unnormalised; structure of arrays, one row per coordinate), their
/// squared lengths, support sums and n.(y - c).
struct FacetBatch {
    normal: [[f64; FACET_BATCH]; MAX_DIM],
    length2: [f64; FACET_BATCH],
    support: [f64; FACET_BATCH],
    along: [f64; FACET_BATCH],
}

impl FacetBatch {
    fn new() -> Self {
        Self {
            normal: [[0.0; FACET_BATCH]; MAX_DIM],
            length2: [0.0; FACET_BATCH],
            support: [0.0; FACET_BATCH],
            along: [0.0; FACET_BATCH],
        }
    }
}

/// support[f] = sum_i |normal_f . g_i| and along[f] = normal_f . rel for the first `m` facets of
/// the batch, summed over i in order for every f: the loops over f vectorise and each sum is the
/// scalar one, bit for bit.
/// Uses an AVX-512 or AVX2 build of the same loop where the CPU has it (Rust never contracts
/// a * b + c into an FMA, so every build performs the same IEEE operations).
fn facet_supports<V: Vector>(generators: &[V], rel: V, batch: &mut FacetBatch, m: usize) {
    match crate::simd::level() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX-512F on this CPU, the only requirement of the callee.
        crate::simd::Level::Avx512 => unsafe { facet_supports_avx512(generators, rel, batch, m) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX2 on this CPU, the only requirement of the callee.
        crate::simd::Level::Avx2 => unsafe { facet_supports_avx2(generators, rel, batch, m) },
        _ => facet_supports_kernel(generators, rel, batch, m),
    }
}

/// [`facet_supports_kernel`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn facet_supports_avx2<V: Vector>(
    generators: &[V],
    rel: V,
    batch: &mut FacetBatch,
    m: usize,
) {
    facet_supports_kernel(generators, rel, batch, m);
}

/// [`facet_supports_kernel`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn facet_supports_avx512<V: Vector>(
    generators: &[V],
    rel: V,
    batch: &mut FacetBatch,
    m: usize,
) {
    facet_supports_kernel(generators, rel, batch, m);
}

#[inline(always)]
fn facet_supports_kernel<V: Vector>(generators: &[V], rel: V, batch: &mut FacetBatch, m: usize) {
    let m = m.min(FACET_BATCH);
    let normal = &batch.normal;
    let along = &mut batch.along[..m];
    along.fill(0.0);
    for (k, row) in normal.iter().enumerate().take(V::DIM) {
        let r = rel[k];
        for (a, &x) in along.iter_mut().zip(&row[..m]) {
            *a += x * r;
        }
    }
    // Blocks of LANES facets with their sums in registers across all generators; the block
    // past `m` reads stale normals of the batch, whose sums are never looked at.
    const LANES: usize = 8;
    for base in (0..m).step_by(LANES) {
        let row = |k: usize| -> [f64; LANES] {
            let mut r = [0.0; LANES];
            r.copy_from_slice(&normal[k][base..base + LANES]);
            r
        };
        let mut acc = [0.0_f64; LANES];
        match V::DIM {
            2 => {
                let (nx, ny) = (row(0), row(1));
                for g in generators {
                    let (gx, gy) = (g[0], g[1]);
                    for l in 0..LANES {
                        acc[l] += (nx[l] * gx + ny[l] * gy).abs();
                    }
                }
            }
            3 => {
                let (nx, ny, nz) = (row(0), row(1), row(2));
                for g in generators {
                    let (gx, gy, gz) = (g[0], g[1], g[2]);
                    for l in 0..LANES {
                        acc[l] += (nx[l] * gx + ny[l] * gy + nz[l] * gz).abs();
                    }
                }
            }
            _ => {
                let (nx, ny, nz, nw) = (row(0), row(1), row(2), row(3));
                for g in generators {
                    let (gx, gy, gz, gw) = (g[0], g[1], g[2], g[3]);
                    for l in 0..LANES {
                        acc[l] += (nx[l] * gx + ny[l] * gy + nz[l] * gz + nw[l] * gw).abs();
                    }
                }
            }
        }
        batch.support[base..base + LANES].copy_from_slice(&acc);
    }
}

/// The GJK simplex: up to n + 1 points w_k = (support point - y), the directions d_k that
/// produced them, and the barycentric weights of the current closest point.
#[derive(Debug, Clone, Copy)]
struct Simplex<V> {
    pts: [V; MAX_DIM + 1],
    dirs: [V; MAX_DIM + 1],
    lambda: [f64; MAX_DIM + 1],
    len: usize,
}

impl<V: Vector> Simplex<V> {
    fn new() -> Self {
        Self {
            pts: [V::ZERO; MAX_DIM + 1],
            dirs: [V::ZERO; MAX_DIM + 1],
            lambda: [0.0; MAX_DIM + 1],
            len: 0,
        }
    }

    /// The current closest point sum_k lambda_k w_k.
    fn closest(&self) -> V {
        let mut v = V::ZERO;
        for k in 0..self.len {
            v += self.pts[k] * self.lambda[k];
        }
        v
    }

    fn contains_point(&self, w: V) -> bool {
        self.pts[..self.len].contains(&w)
    }

    fn push(&mut self, w: V, d: V) {
        // The simplex never holds more than n points here: n + 1 means "inside" and stops GJK.
        debug_assert!(self.len <= V::DIM);
        self.pts[self.len] = w;
        self.dirs[self.len] = d;
        self.len += 1;
    }

    /// Replaces the simplex by the smallest sub-simplex whose affine hull's closest point to the
    /// origin has positive barycentric weights and is nearest overall (Johnson's distance
    /// sub-algorithm, by enumeration of the at most 2^(n+1) - 1 subsets). Returns that point.
    fn reduce_to_closest(&mut self) -> V {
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
fn affine_closest<V: Vector>(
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

/// A zonotope with at most `P` generators, stored inline.
#[derive(Debug, Clone, PartialEq)]
pub struct Zonotope<V: Vector, const P: usize> {
    center: V,
    generators: HVec<V, P>,
}

impl<V: Vector, const P: usize> Zonotope<V, P> {
    /// The single point `center` (no generators).
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if the centre is not finite.
    pub fn point(center: V) -> Result<Self, ZonotopeError> {
        if !center.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope centre",
            });
        }
        Ok(Self {
            center,
            generators: HVec::new(),
        })
    }

    /// The zonotope with `center` and `generators`.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if there are more than `P` generators,
    /// [`ZonotopeError::NonFinite`] for a non-finite centre or generator.
    pub fn new(center: V, generators: &[V]) -> Result<Self, ZonotopeError> {
        let mut z = Self::point(center)?;
        z.push_generators(generators)?;
        Ok(z)
    }

    /// The axis-aligned box [lo, hi] (one generator per axis of non-zero width).
    ///
    /// # Errors
    /// [`ZonotopeError::InvertedBox`] or [`ZonotopeError::NonFinite`]; capacity if `P < n`.
    pub fn from_box(lo: V, hi: V) -> Result<Self, ZonotopeError> {
        let mut z = Self::point(V::ZERO)?;
        z.add_box(lo, hi)?;
        Ok(z)
    }

    /// Centre c.
    #[must_use]
    pub fn center(&self) -> V {
        self.center
    }

    /// The generators.
    #[must_use]
    pub fn generators(&self) -> &[V] {
        &self.generators
    }

    /// A borrowed view for the read-only operations.
    #[must_use]
    pub fn as_ref(&self) -> ZonoRef<'_, V> {
        ZonoRef {
            center: self.center,
            generators: &self.generators,
        }
    }

    /// The compiled generator capacity `P`.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        P
    }

    /// Appends generators; all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] or [`ZonotopeError::NonFinite`], leaving `self` unchanged.
    pub fn push_generators(&mut self, gens: &[V]) -> Result<(), ZonotopeError> {
        let needed = self.generators.len() + gens.len();
        if needed > P {
            return Err(ZonotopeError::Capacity {
                capacity: P,
                needed,
            });
        }
        if gens.iter().any(|g| !g.is_finite()) {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope generator",
            });
        }
        for &g in gens {
            // Cannot fail: capacity checked above.
            let _ = self.generators.push(g);
        }
        Ok(())
    }

    /// The affine map M Z + b, in place.
    pub fn affine_map(&mut self, m: V::Matrix, b: V) {
        self.center = m * self.center + b;
        for g in self.generators.iter_mut() {
            *g = m * *g;
        }
    }

    /// The Minkowski sum Z + other, in place; all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if the generators do not fit.
    pub fn minkowski_sum(&mut self, other: ZonoRef<'_, V>) -> Result<(), ZonotopeError> {
        if !other.center.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope centre",
            });
        }
        self.push_generators(other.generators)?;
        self.center += other.center;
        Ok(())
    }

    /// The Minkowski sum Z + b U with the input box U (the B_d U term of eq. 17): the centre
    /// moves by b * centre(U) and b * radius(U) becomes a generator.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if full, [`ZonotopeError::NonFinite`] if b is not finite.
    pub fn add_input_box(&mut self, b: V, u: InputBox) -> Result<(), ZonotopeError> {
        if !b.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "input matrix B",
            });
        }
        self.push_generators(&[b * u.radius()])?;
        self.center += b * u.center();
        Ok(())
    }

    /// The Minkowski sum Z + [lo, hi] with an axis-aligned box in state space (one generator per
    /// axis of non-zero width); all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::InvertedBox`], [`ZonotopeError::NonFinite`] or [`ZonotopeError::Capacity`].
    pub fn add_box(&mut self, lo: V, hi: V) -> Result<(), ZonotopeError> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(ZonotopeError::NonFinite { what: "box bound" });
        }
        let mut gens = [V::ZERO; MAX_DIM];
        let mut k = 0;
        for axis in 0..V::DIM {
            if lo[axis] > hi[axis] {
                return Err(ZonotopeError::InvertedBox {
                    axis,
                    lo: lo[axis],
                    hi: hi[axis],
                });
            }
            let r = 0.5 * (hi[axis] - lo[axis]);
            if r > 0.0 {
                gens[k] = V::unit(axis) * r;
                k += 1;
            }
        }
        self.push_generators(&gens[..k])?;
        self.center += (lo + hi) * 0.5;
        Ok(())
    }

    /// Removes zero generators and merges parallel ones (g and t g become (1 + |t|) g, which
    /// describes the same set), in place. Two generators count as parallel when the sine of
    /// their angle is below `tol`.
    pub fn compact(&mut self, tol: f64) {
        let mut out: HVec<V, P> = HVec::new();
        for &g in self.generators.iter() {
            let gl = g.length();
            if gl == 0.0 {
                continue;
            }
            let mut merged = false;
            for h in out.iter_mut() {
                let t = h.dot(g) / h.dot(*h);
                // Residual of g orthogonal to h: |g| sin(angle).
                if (g - *h * t).length() <= tol * gl {
                    *h += g * sign(t);
                    merged = true;
                    break;
                }
            }
            if !merged {
                // Cannot fail: `out` never holds more than `self.generators`.
                let _ = out.push(g);
            }
        }
        self.generators = out;
    }

    /// Order reduction to at most `order * n` generators with `method` (see [`ReductionMethod`]):
    /// keeps the n (order - 1) highest-ranked generators and replaces the rest by their interval
    /// hull. Does nothing if the zonotope already has at most `order * n` generators. The result
    /// contains the original.
    ///
    /// # Errors
    /// [`ZonotopeError::InvalidOrder`] if `order` is 0.
    pub fn reduce(&mut self, method: ReductionMethod, order: usize) -> Result<(), ZonotopeError> {
        if order == 0 {
            return Err(ZonotopeError::InvalidOrder { order });
        }
        let n = V::DIM;
        if self.generators.len() <= order * n {
            return Ok(());
        }
        let key = |g: &V| match method {
            ReductionMethod::Girard => g.norm_l1() - g.norm_linf(),
            ReductionMethod::Combastel => g.length(),
        };
        // Descending by rank; in-place, no allocation, deterministic.
        self.generators
            .sort_unstable_by(|a, b| key(b).total_cmp(&key(a)));
        let keep = n * (order - 1);
        let mut radius = V::ZERO;
        for &g in &self.generators[keep..] {
            radius += g.abs();
        }
        self.generators.truncate(keep);
        for axis in 0..n {
            if radius[axis] > 0.0 {
                // Cannot fail: keep + n <= order * n < previous length <= P.
                let _ = self.generators.push(V::unit(axis) * radius[axis]);
            }
        }
        Ok(())
    }

    /// As [`ZonoRef::interval_hull`].
    #[must_use]
    pub fn interval_hull(&self) -> (V, V) {
        self.as_ref().interval_hull()
    }

    /// As [`ZonoRef::support`].
    #[must_use]
    pub fn support(&self, d: V) -> f64 {
        self.as_ref().support(d)
    }

    /// As [`ZonoRef::support_point`].
    #[must_use]
    pub fn support_point(&self, d: V) -> V {
        self.as_ref().support_point(d)
    }

    /// Projection of `y` onto Z with its coefficients alpha (one per generator).
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn project(&self, y: V) -> Result<(Projection<V>, HVec<f64, P>), ZonotopeError> {
        let mut alpha: HVec<f64, P> = HVec::new();
        for _ in 0..self.generators.len() {
            let _ = alpha.push(0.0);
        }
        let pr = self.as_ref().project_into(y, &mut alpha, None)?;
        Ok((pr, alpha))
    }

    /// Whether `y` lies in Z; see [`ZonoRef::contains`].
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn contains(&self, y: V) -> Result<bool, ZonotopeError> {
        self.as_ref().contains(y)
    }

    /// Signed distance; see [`ZonoRef::signed_distance`].
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn signed_distance(&self, y: V) -> Result<f64, ZonotopeError> {
        self.as_ref().signed_distance(y)
    }
}

#[cfg(test)]
mod tests;
