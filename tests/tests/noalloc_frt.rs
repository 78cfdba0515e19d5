//! No heap allocation in the forward tube, the intermediate target, projection and reduction
//! (after construction), proven with a counting global allocator.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use zonoreach_core::discretize::discretize;
use zonoreach_core::frt::{ForwardTube, IntermediateTarget};
use zonoreach_core::zonotope::{ReductionMethod, Zonotope};
use zonoreach_core::{DoubleIntegrator, DubinsCar, Dynamics};
use zonoreach_tests::{CountingAlloc, count_allocations};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn frt_and_intermediate_target_allocate_nothing() {
    let di = DoubleIntegrator::default();
    let car = DubinsCar::default();
    let mut tube2 = Box::new(ForwardTube::<DVec2, 256>::new());
    let mut tube3 = Box::new(ForwardTube::<DVec3, 256>::new());
    let mut it2 = Box::new(IntermediateTarget::<DVec2, 256>::new());
    let mut it3 = Box::new(IntermediateTarget::<DVec3, 256>::new());
    let x0 = DVec2::new(0.5, 0.25);
    let y0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let (result, n) = count_allocations(|| {
        let mut sum = 0.0;
        for rep in 0..20 {
            let m2 = discretize(&di.linearize(x0, 0.0)?, 0.01)?;
            tube2.compute(&m2, x0, di.input_box(), 50 + rep)?;
            tube2.intermediate_target(DVec2::ZERO, &mut it2)?;
            let m3 = discretize(&car.linearize(y0, 0.0)?, 0.01)?;
            tube3.compute(&m3, y0, car.input_box(), 40 + rep)?;
            tube3.intermediate_target(DVec3::ZERO, &mut it3)?;
            sum += it2.distance + it3.distance;
        }
        Ok::<f64, Box<dyn std::error::Error>>(sum)
    });
    let sum = result.unwrap();
    assert!(sum.is_finite() && sum > 0.0);
    assert_eq!(n, 0, "FRT + intermediate target allocated {n} times");
    assert!(it3.step > 0 && !it3.inputs.is_empty());
}

#[test]
fn zonotope_operations_allocate_nothing() {
    let gens: Vec<DVec3> = (0..40)
        .map(|i| {
            let t = i as f64 * 0.37;
            DVec3::new(t.cos(), t.sin(), 0.1 * t) * 0.1
        })
        .collect();
    let z = Zonotope::<DVec3, 64>::new(DVec3::ZERO, &gens).unwrap();
    let (total, n) = count_allocations(|| {
        let mut acc = 0.0;
        for method in [ReductionMethod::Girard, ReductionMethod::Combastel] {
            let mut r = z.clone();
            r.reduce(method, 3).unwrap();
            acc += r.support(DVec3::X);
        }
        let (pr, alpha) = z.project(DVec3::new(3.0, 1.0, -2.0)).unwrap();
        acc += pr.distance + alpha[0];
        acc += z.signed_distance(DVec3::new(0.01, 0.0, 0.0)).unwrap();
        acc += f64::from(u8::from(z.contains(DVec3::ONE).unwrap()));
        let mut c = z.clone();
        c.compact(1e-9);
        acc + c.interval_hull().1.x
    });
    assert!(total.is_finite());
    assert_eq!(n, 0, "zonotope operations allocated {n} times");
}

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = count_allocations(|| vec![1u8; 10]);
    assert_eq!(v.len(), 10);
    assert_eq!(n, 1, "the counting allocator must see a Vec allocation");
}
