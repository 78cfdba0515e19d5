//! Zonotope tests against brute force: vertex enumeration (2-D convex hull of all 2^p sign
//! patterns), dense sampling of coefficients, and dual (support-function) certificates.

use super::*;
use crate::Matrix;
use crate::testutil::Rng;
use crate::{InputBox, Vector};
use glam::{DMat2, DMat3, DVec2, DVec3};
use std::prelude::rust_2024::*;

/// All 2^p vertices c + sum s_i g_i (p <= 10).
fn vertices<V: Vector>(z: ZonoRef<'_, V>) -> std::vec::Vec<V> {
    let p = z.len();
    (0..1usize << p)
        .map(|mask| {
            let mut v = z.center;
            for (i, &g) in z.generators.iter().enumerate() {
                v += if mask & (1 << i) != 0 { g } else { -g };
            }
            v
        })
        .collect()
}

fn cross2(o: DVec2, a: DVec2, b: DVec2) -> f64 {
    (a - o).perp_dot(b - o)
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped.
fn hull(mut pts: std::vec::Vec<DVec2>) -> std::vec::Vec<DVec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut h: std::vec::Vec<DVec2> = std::vec::Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: std::vec::Vec<DVec2> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in iter {
            while h.len() >= start + 2 && cross2(h[h.len() - 2], h[h.len() - 1], p) <= 1e-15 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

fn seg_dist(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

/// Signed distance to the convex polygon `h` (counter-clockwise) by brute force.
fn polygon_signed_distance(h: &[DVec2], p: DVec2) -> f64 {
    let n = h.len();
    if n == 1 {
        return (p - h[0]).length();
    }
    let d = (0..n)
        .map(|i| seg_dist(p, h[i], h[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min);
    if n == 2 {
        return d;
    }
    let inside = (0..n).all(|i| cross2(h[i], h[(i + 1) % n], p) >= 0.0);
    if inside { -d } else { d }
}

fn random_zono<V: Vector>(rng: &mut Rng, p: usize, with_degenerate: bool) -> (V, std::vec::Vec<V>) {
    let c: V = rng.vector(1.0);
    let mut gens: std::vec::Vec<V> = (0..p).map(|_| rng.vector(0.6)).collect();
    if with_degenerate && p >= 3 {
        gens[1] = V::ZERO; // a zero generator
        gens[2] = gens[0] * -0.7; // a parallel one
    }
    (c, gens)
}

/// Checks a projection's own consistency: alpha in [-1, 1], reproduces the point, and the dual
/// certificate d.(y - c) - sum |d.g| with d = (y - z)/|y - z| equals the distance (optimality).
fn check_certificate<V: Vector>(z: ZonoRef<'_, V>, y: V, pr: &Projection<V>, alpha: &[f64]) {
    assert!(pr.converged);
    assert!(alpha.iter().all(|a| (-1.0..=1.0).contains(a)));
    assert!((z.point_at(alpha) - pr.point).length() <= 1e-14);
    assert!(((pr.point - y).length() - pr.distance).abs() <= 1e-14);
    if !pr.inside {
        let d = (y - pr.point) / pr.distance;
        let lower = d.dot(y) - z.support(d);
        assert!(
            pr.distance - lower <= 1e-9,
            "duality gap {} at distance {}",
            pr.distance - lower,
            pr.distance
        );
    }
}

#[test]
fn projection_and_signed_distance_match_2d_vertex_enumeration() {
    let mut rng = Rng::new(11);
    let mut alpha = [0.0; 16];
    let mut inside_seen = 0;
    let mut outside_seen = 0;
    for trial in 0..400 {
        let p = 1 + trial % 7;
        let (c, gens) = random_zono::<DVec2>(&mut rng, p, trial % 3 == 0);
        let z = ZonoRef::new(c, &gens);
        let h = hull(vertices(z));
        for _ in 0..10 {
            let y = c + rng.vector::<DVec2>(2.5);
            let reference = polygon_signed_distance(&h, y);
            let pr = z.project_into(y, &mut alpha, None).unwrap();
            check_certificate(z, y, &pr, &alpha[..p]);
            assert!(
                (pr.distance - reference.max(0.0)).abs() <= 1e-9,
                "trial {trial}: distance {} vs brute force {reference}",
                pr.distance
            );
            let sd = z.signed_distance(y).unwrap();
            assert!(
                (sd - reference).abs() <= 1e-9,
                "signed distance {sd} vs {reference}"
            );
            if reference.abs() > 1e-7 {
                assert_eq!(z.contains(y).unwrap(), reference < 0.0);
                if reference < 0.0 {
                    inside_seen += 1
                } else {
                    outside_seen += 1
                }
            }
        }
    }
    assert!(
        inside_seen > 300 && outside_seen > 1000,
        "{inside_seen} {outside_seen}"
    );
}

#[test]
fn projection_3d_is_certified_and_beats_dense_sampling() {
    let mut rng = Rng::new(12);
    let mut alpha = [0.0; 16];
    let mut coef = [0.0; 16];
    for trial in 0..150 {
        let p = 1 + trial % 8;
        let (c, gens) = random_zono::<DVec3>(&mut rng, p, trial % 4 == 0);
        let z = ZonoRef::new(c, &gens);
        let verts = vertices(z);
        for _ in 0..6 {
            let y = c + rng.vector::<DVec3>(2.5);
            let pr = z.project_into(y, &mut alpha, None).unwrap();
            check_certificate(z, y, &pr, &alpha[..p]);
            // Brute force: no vertex and no sampled point of Z is closer than the projection.
            let mut best = verts
                .iter()
                .map(|&v| (v - y).length())
                .fold(f64::INFINITY, f64::min);
            for _ in 0..2000 {
                for a in coef[..p].iter_mut() {
                    *a = rng.uniform();
                }
                best = best.min((z.point_at(&coef) - y).length());
            }
            assert!(
                pr.distance <= best + 1e-12,
                "GJK {} > sampled {best}",
                pr.distance
            );
            if pr.inside {
                // Constructive certificate: alpha in the box reproduces y.
                assert!((z.point_at(&alpha) - y).length() <= 1e-10);
            }
        }
    }
}

#[test]
fn depth_inside_3d_matches_direction_sampling_and_ball_test() {
    let mut rng = Rng::new(13);
    let mut checked = 0;
    for trial in 0..60 {
        let (c, gens) = random_zono::<DVec3>(&mut rng, 4 + trial % 4, false);
        let z = ZonoRef::new(c, &gens);
        let y = c + rng.vector::<DVec3>(0.3);
        let sd = z.signed_distance(y).unwrap();
        if sd >= 0.0 {
            continue;
        }
        checked += 1;
        let depth = -sd;
        // Upper bound: depth <= h(d) - d.y for every unit d.
        let mut ub = f64::INFINITY;
        for _ in 0..4000 {
            let d = rng.vector::<DVec3>(1.0).normalize();
            ub = ub.min(z.support(d) - d.dot(y));
        }
        assert!(
            depth <= ub + 1e-12,
            "depth {depth} above sampled bound {ub}"
        );
        // Lower bound: the ball of radius depth (shrunk by 1e-9) around y lies in Z.
        for _ in 0..200 {
            let u = rng.vector::<DVec3>(1.0).normalize();
            assert!(z.contains(y + u * (depth - 1e-9)).unwrap());
        }
    }
    assert!(checked > 20, "{checked}");
}

/// The facet enumeration written the plain way: every (n-1)-subset of generators, its normal
/// by `Vector::orthogonal_complement`, h(n) summed in full.
fn depth_by_facets<V: Vector>(z: ZonoRef<'_, V>, y: V) -> (f64, V) {
    let n = V::DIM;
    let p = z.len();
    let mut best = (f64::INFINITY, V::ZERO);
    let mut subset = std::vec::Vec::new();
    for mask in 0usize..1 << p {
        if mask.count_ones() as usize != n - 1 {
            continue;
        }
        subset.clear();
        subset.extend(
            (0..p)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| z.generators[i]),
        );
        let normal = V::orthogonal_complement(&subset);
        let len = normal.length();
        if len < 1e-12 {
            continue;
        }
        let nh = normal / len;
        let along = nh.dot(y - z.center);
        let d = z.support(nh) - nh.dot(z.center) - along.abs();
        if d < best.0 {
            best = (d, if along < 0.0 { -nh } else { nh });
        }
    }
    best
}

fn check_depth_against_facets<V: Vector>(seed: u64, trials: usize) -> usize {
    let mut rng = Rng::new(seed);
    let mut inside = 0;
    for trial in 0..trials {
        // Up to 12 generators: 2^12 subsets for the reference; batches of 64 facets overflow
        // for n = 4 (C(12, 3) = 220), so several batches and a partial last one are exercised.
        let (c, gens) = random_zono::<V>(&mut rng, V::DIM + trial % (13 - V::DIM), trial % 5 == 0);
        let z = ZonoRef::new(c, &gens);
        let y = c + rng.vector::<V>(0.4);
        if !z.contains(y).unwrap() {
            continue;
        }
        inside += 1;
        let (d, nh) = z.depth_normal(y);
        let (d_ref, n_ref) = depth_by_facets(z, y);
        assert!(
            (d - d_ref).abs() <= 1e-12 * (1.0 + d_ref),
            "n = {}, p = {}: depth {d} vs {d_ref}",
            V::DIM,
            gens.len()
        );
        // The same facet, unless two are equally near.
        if (nh - n_ref).length() > 1e-9 {
            let other = z.support(nh) - nh.dot(c) - nh.dot(y - c).abs();
            assert!(
                (other - d_ref).abs() <= 1e-12 * (1.0 + d_ref),
                "{nh:?} vs {n_ref:?}"
            );
        }
    }
    inside
}

#[test]
fn depth_normal_matches_plain_facet_enumeration_in_2d_3d_4d() {
    let a = check_depth_against_facets::<DVec2>(31, 80);
    let b = check_depth_against_facets::<DVec3>(32, 80);
    let c = check_depth_against_facets::<glam::DVec4>(33, 80);
    assert!(a > 20 && b > 20 && c > 20, "{a} {b} {c} inside");
}

#[test]
fn flat_zonotope_in_3d_has_zero_depth_and_correct_distance() {
    // All generators in the plane z = 0: no interior.
    let gens = [
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.3, 0.8, 0.0),
        DVec3::new(-0.2, 0.5, 0.0),
    ];
    let z = ZonoRef::new(DVec3::ZERO, &gens);
    assert_eq!(z.signed_distance(DVec3::new(0.1, 0.1, 0.0)).unwrap(), 0.0);
    let d = z.signed_distance(DVec3::new(0.1, 0.1, 0.25)).unwrap();
    assert!((d - 0.25).abs() < 1e-12, "{d}");
    // A single generator: a segment.
    let seg = [DVec3::new(0.0, 0.0, 2.0)];
    let z = ZonoRef::new(DVec3::ZERO, &seg);
    assert!((z.distance(DVec3::new(3.0, 4.0, 1.0)).unwrap() - 5.0).abs() < 1e-12);
    assert!((z.distance(DVec3::new(0.0, 0.0, 5.0)).unwrap() - 3.0).abs() < 1e-12);
    // No generators: a point.
    let z = ZonoRef::<DVec3>::new(DVec3::ONE, &[]);
    assert!((z.distance(DVec3::ZERO).unwrap() - 3f64.sqrt()).abs() < 1e-15);
    assert!(z.contains(DVec3::ONE).unwrap());
}

#[test]
fn support_function_of_affine_map_and_minkowski_sum() {
    let mut rng = Rng::new(14);
    for _ in 0..50 {
        let (c1, g1) = random_zono::<DVec3>(&mut rng, 5, false);
        let (c2, g2) = random_zono::<DVec3>(&mut rng, 3, false);
        let m = DMat3::from_fn(|_, _| rng.uniform());
        let b: DVec3 = rng.vector(1.0);
        let z1 = Zonotope::<DVec3, 16>::new(c1, &g1).unwrap();
        let mut mapped = z1.clone();
        mapped.affine_map(m, b);
        let mut sum = z1.clone();
        sum.minkowski_sum(ZonoRef::new(c2, &g2)).unwrap();
        for _ in 0..20 {
            let d: DVec3 = rng.vector(1.0);
            let want = z1.support(m.transpose() * d) + d.dot(b);
            assert!((mapped.support(d) - want).abs() < 1e-12);
            let want = z1.support(d) + ZonoRef::new(c2, &g2).support(d);
            assert!((sum.support(d) - want).abs() < 1e-12);
            // The support point attains the support function.
            assert!((d.dot(z1.support_point(d)) - z1.support(d)).abs() < 1e-12);
        }
        let (lo, hi) = z1.interval_hull();
        for axis in 0..3 {
            let e = DVec3::unit(axis);
            assert!((hi[axis] - z1.support(e)).abs() < 1e-12);
            assert!((lo[axis] + z1.support(-e)).abs() < 1e-12);
        }
    }
}

#[test]
fn input_box_and_state_box_sums() {
    let mut z = Zonotope::<DVec2, 8>::point(DVec2::new(1.0, 2.0)).unwrap();
    let u = InputBox::new(-0.5, 1.5).unwrap(); // centre 0.5, radius 1
    z.add_input_box(DVec2::new(0.0, 2.0), u).unwrap();
    assert_eq!(z.center(), DVec2::new(1.0, 3.0));
    assert_eq!(z.generators(), &[DVec2::new(0.0, 2.0)]);
    z.add_box(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0))
        .unwrap();
    assert_eq!(z.generators().len(), 2, "zero-width axis adds no generator");
    let (lo, hi) = z.interval_hull();
    assert_eq!((lo, hi), (DVec2::new(0.0, 1.0), DVec2::new(2.0, 5.0)));
    assert_eq!(
        z.add_box(DVec2::new(1.0, 0.0), DVec2::new(0.0, 1.0)),
        Err(ZonotopeError::InvertedBox {
            axis: 0,
            lo: 1.0,
            hi: 0.0
        })
    );
}

#[test]
fn reduction_contains_the_original() {
    let mut rng = Rng::new(15);
    for method in [ReductionMethod::Girard, ReductionMethod::Combastel] {
        for trial in 0..40 {
            let (c, gens) = random_zono::<DVec3>(&mut rng, 20, trial % 2 == 0);
            let original = Zonotope::<DVec3, 32>::new(c, &gens).unwrap();
            for order in 1..=4 {
                let mut r = original.clone();
                r.reduce(method, order).unwrap();
                assert!(r.generators().len() <= order * 3);
                assert_eq!(r.center(), original.center());
                for _ in 0..300 {
                    let d = rng.vector::<DVec3>(1.0).normalize();
                    assert!(
                        r.support(d) >= original.support(d) - 1e-12,
                        "{method:?} order {order} does not contain the original"
                    );
                }
            }
        }
    }
    // 2-D, and an already-small zonotope is left alone.
    let (c, gens) = random_zono::<DVec2>(&mut rng, 3, false);
    let mut z = Zonotope::<DVec2, 8>::new(c, &gens).unwrap();
    z.reduce(ReductionMethod::Girard, 2).unwrap();
    assert_eq!(z.generators(), &gens[..]);
    assert_eq!(
        z.reduce(ReductionMethod::Girard, 0),
        Err(ZonotopeError::InvalidOrder { order: 0 })
    );
}

#[test]
fn girard_keeps_the_least_axis_aligned_generators() {
    // Axis-aligned generators cost nothing to box; Girard keeps the diagonal one.
    let gens = [
        DVec2::new(1.0, 0.0),
        DVec2::new(0.0, 1.0),
        DVec2::new(0.5, 0.5),
    ];
    let mut z = Zonotope::<DVec2, 8>::new(DVec2::ZERO, &gens).unwrap();
    z.reduce(ReductionMethod::Girard, 1).unwrap(); // order 1: a box (2 generators)
    assert_eq!(
        z.generators(),
        &[DVec2::new(1.5, 0.0), DVec2::new(0.0, 1.5)]
    );
    let gens = [
        DVec2::new(1.0, 0.0),
        DVec2::new(0.0, 1.0),
        DVec2::new(0.5, 0.5),
        DVec2::new(0.1, 0.0),
        DVec2::new(0.0, 0.1),
    ];
    let mut z = Zonotope::<DVec2, 8>::new(DVec2::ZERO, &gens).unwrap();
    z.reduce(ReductionMethod::Girard, 2).unwrap(); // keep 2 + box
    assert_eq!(z.generators()[0], DVec2::new(0.5, 0.5));
    let mut z = Zonotope::<DVec2, 8>::new(DVec2::ZERO, &gens).unwrap();
    z.reduce(ReductionMethod::Combastel, 2).unwrap();
    assert!(z.generators()[..2].iter().all(|g| g.length() == 1.0));
}

#[test]
fn compact_merges_parallel_and_drops_zero_generators() {
    let gens = [
        DVec2::new(1.0, 1.0),
        DVec2::ZERO,
        DVec2::new(-2.0, -2.0),
        DVec2::new(1.0, 0.0),
    ];
    let mut z = Zonotope::<DVec2, 8>::new(DVec2::ZERO, &gens).unwrap();
    let before = z.clone();
    z.compact(1e-12);
    assert_eq!(z.generators().len(), 2);
    let mut rng = Rng::new(16);
    for _ in 0..100 {
        let d: DVec2 = rng.vector(1.0);
        assert!((z.support(d) - before.support(d)).abs() < 1e-12);
    }
}

#[test]
fn capacity_and_bad_input_are_errors_and_change_nothing() {
    let gens = [DVec2::X; 4];
    let mut z = Zonotope::<DVec2, 4>::new(DVec2::ZERO, &gens).unwrap();
    assert_eq!(z.capacity(), 4);
    assert_eq!(
        z.push_generators(&[DVec2::Y]),
        Err(ZonotopeError::Capacity {
            capacity: 4,
            needed: 5
        })
    );
    let before = z.clone();
    assert!(
        z.minkowski_sum(ZonoRef::new(DVec2::ONE, &[DVec2::Y]))
            .is_err()
    );
    assert!(
        z.add_input_box(DVec2::Y, InputBox::symmetric(1.0).unwrap())
            .is_err()
    );
    assert_eq!(
        z, before,
        "a failed operation leaves the zonotope unchanged"
    );
    assert!(Zonotope::<DVec2, 2>::new(DVec2::ZERO, &gens).is_err());
    assert!(matches!(
        Zonotope::<DVec2, 4>::new(DVec2::new(f64::NAN, 0.0), &[]),
        Err(ZonotopeError::NonFinite { .. })
    ));
    assert!(matches!(
        Zonotope::<DVec2, 4>::new(DVec2::ZERO, &[DVec2::new(0.0, f64::INFINITY)]),
        Err(ZonotopeError::NonFinite { .. })
    ));
    assert!(matches!(
        z.contains(DVec2::new(f64::NAN, 0.0)),
        Err(ZonotopeError::NonFinite { .. })
    ));
    let mut short = [0.0; 2];
    assert_eq!(
        z.as_ref().project_into(DVec2::ZERO, &mut short, None),
        Err(ZonotopeError::Capacity {
            capacity: 2,
            needed: 4
        })
    );
    let msg = ZonotopeError::Capacity {
        capacity: 4,
        needed: 5,
    }
    .to_string();
    assert!(msg.contains("capacity is 4"), "{msg}");
}

#[test]
fn warm_start_gives_the_same_answer() {
    let mut rng = Rng::new(17);
    let mut a1 = [0.0; 16];
    let mut a2 = [0.0; 16];
    for _ in 0..200 {
        let (c, gens) = random_zono::<DVec2>(&mut rng, 12, false);
        let z = ZonoRef::new(c, &gens);
        let y = c + rng.vector::<DVec2>(3.0);
        let cold = z.project_into(y, &mut a1, None).unwrap();
        let warm_dir: DVec2 = rng.vector(1.0);
        let warm = z.project_into(y, &mut a2, Some(warm_dir)).unwrap();
        assert!((cold.distance - warm.distance).abs() < 1e-12);
    }
    let _ = DMat2::IDENTITY;
}
