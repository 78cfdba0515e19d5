//! Depth and signed distance inside a zonotope: the exhaustive facet enumeration (normals as
//! generalised cross products of n - 1 generators, grouped so they are linear in the last one)
//! and its SIMD support-sum kernel.

use super::{MAX_DIM, ZonoRef, ZonotopeError};
use crate::Vector;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;

impl<V: Vector> ZonoRef<'_, V> {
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
    pub(super) fn facet_map(&self, set: &[usize]) -> [[f64; MAX_DIM]; MAX_DIM] {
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
pub(super) const FACET_BATCH: usize = 64; // a multiple of the kernel's 8 lanes

/// A batch of facet normals (unnormalised; structure of arrays, one row per coordinate), their
/// squared lengths, support sums and n.(y - c).
pub(super) struct FacetBatch {
    normal: [[f64; FACET_BATCH]; MAX_DIM],
    length2: [f64; FACET_BATCH],
    support: [f64; FACET_BATCH],
    along: [f64; FACET_BATCH],
}

impl FacetBatch {
    pub(super) fn new() -> Self {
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
pub(super) fn facet_supports<V: Vector>(
    generators: &[V],
    rel: V,
    batch: &mut FacetBatch,
    m: usize,
) {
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
pub(super) unsafe fn facet_supports_avx2<V: Vector>(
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
pub(super) unsafe fn facet_supports_avx512<V: Vector>(
    generators: &[V],
    rel: V,
    batch: &mut FacetBatch,
    m: usize,
) {
    facet_supports_kernel(generators, rel, batch, m);
}

#[inline(always)]
pub(super) fn facet_supports_kernel<V: Vector>(
    generators: &[V],
    rel: V,
    batch: &mut FacetBatch,
    m: usize,
) {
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
