//! The unit tests of the sweep module.

use super::output::csv_field;
use super::*;
use zonoreach_contract::scenario::SystemKind;
use zonoreach_runtime::harness::PolicyChoice;

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| (*s).to_string()).collect()
}

/// The error of a sweep that must be refused (a plan is not printed: it can be large).
fn refused(input: &SweepInput<'_>) -> SweepError {
    match SweepPlan::new(input) {
        Ok(p) => panic!("a sweep of {} runs was accepted", p.runs()),
        Err(e) => e,
    }
}

#[test]
fn starts_specs_parse() {
    assert_eq!(StartsSpec::parse("x0"), Ok(StartsSpec::X0));
    let g = StartsSpec::parse("grid:-1,1,3;0,2,1").unwrap();
    assert_eq!(g.count(), 3);
    assert_eq!(
        g.starts(&[], 0),
        vec![vec![-1.0, 0.0], vec![0.0, 0.0], vec![1.0, 0.0]]
    );
    let g = StartsSpec::parse("grid:-1,1,20;-1,1,20").unwrap();
    let s = g.starts(&[], 0);
    assert_eq!(s.len(), 400);
    assert_eq!(
        (s[0].clone(), s[399].clone()),
        (vec![-1.0, -1.0], vec![1.0, 1.0])
    );
    // The first axis is the slowest.
    assert_eq!(s[1][0], -1.0);
    let v = StartsSpec::parse("values:1,2;3,4,5").unwrap();
    assert_eq!(v.count(), 6);
    assert_eq!(
        v.starts(&[], 0)[..4],
        [
            vec![1.0, 3.0],
            vec![1.0, 4.0],
            vec![1.0, 5.0],
            vec![2.0, 3.0]
        ]
    );
    let r = StartsSpec::parse("random:5:-1,1;2,2").unwrap();
    let a = r.starts(&[], 7);
    assert_eq!(a, r.starts(&[], 7));
    assert_ne!(a, r.starts(&[], 8));
    assert_eq!(a.len(), 5);
    assert!(
        a.iter()
            .all(|s| (-1.0..=1.0).contains(&s[0]) && s[1] == 2.0)
    );
    assert_eq!(
        StartsSpec::X0.starts(&[0.5, 0.25], 0),
        vec![vec![0.5, 0.25]]
    );
}

#[test]
fn bad_starts_name_the_flag_and_the_problem() {
    for (spec, what) in [
        ("grid:-1,1,0;0,1,2", "N is 0"),
        ("grid:1,-1,3;0,1,2", "larger than HI"),
        ("grid:-1,1;0,1,2", "LO,HI,N"),
        ("grid:-1,x,3;0,1,2", "'x' is not a number"),
        ("values:1,nan;2", "not finite"),
        ("values:1,inf;2", "not finite"),
        ("values:1,2;", "axis 1 is empty"),
        ("random:0:-1,1;0,1", "N is 0"),
        ("random:3", "no box"),
        ("random:3:-1,1,2;0,1", "LO,HI"),
        ("random:-3:-1,1;0,1", "not an unsigned integer"),
        ("lattice:1,2", "not a start set"),
    ] {
        let e = StartsSpec::parse(spec).unwrap_err().to_string();
        assert!(e.starts_with("--starts: "), "{spec}: {e}");
        assert!(e.contains(what), "{spec}: {e}");
    }
    let e = StartsSpec::parse("grid:-1,1,2;0,1,2;0,1,2")
        .unwrap()
        .check_dim(SystemKind::DoubleIntegrator)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--starts: 3 axes"), "{e}");
    assert!(e.contains("has 2"), "{e}");
}

#[test]
fn seeds_specs_parse_and_bad_ones_name_the_flag() {
    assert_eq!(SeedsSpec::parse("1").unwrap().seeds(), vec![0]);
    assert_eq!(SeedsSpec::parse("3").unwrap().seeds(), vec![0, 1, 2]);
    assert_eq!(SeedsSpec::parse("5..8").unwrap().seeds(), vec![5, 6, 7]);
    assert_eq!(SeedsSpec::parse("3,7,11").unwrap().seeds(), vec![3, 7, 11]);
    assert_eq!(
        SeedsSpec::parse("9223372036854775807,0").unwrap().count(),
        2
    );
    for (spec, what) in [
        ("0", "0 seeds"),
        ("-1", "'-1' is not an unsigned integer"),
        ("1.5", "not an unsigned integer"),
        ("a", "not an unsigned integer"),
        ("3,x", "'x' is not an unsigned integer"),
        ("5..5", "empty"),
        ("9..2", "empty"),
        ("9223372036854775808,1", "larger than 9223372036854775807"),
        ("18446744073709551616", "not an unsigned integer"),
    ] {
        let e = SeedsSpec::parse(spec).unwrap_err().to_string();
        assert!(e.starts_with("--seeds: "), "{spec}: {e}");
        assert!(e.contains(what), "{spec}: {e}");
    }
}

#[test]
fn policy_specs_parse_and_are_checked_before_any_run() {
    let p = PolicySpec::parse("zonoreach@zonoreach.brt.backend=exact@zonoreach.k=60").unwrap();
    assert_eq!(p.choice, PolicyChoice::ZonoReach);
    assert_eq!(
        p.overrides,
        strings(&["zonoreach.brt.backend=exact", "zonoreach.k=60"])
    );
    assert_eq!(
        p.label,
        "zonoreach@zonoreach.brt.backend=exact@zonoreach.k=60"
    );
    let named = PolicySpec::parse("exact-k60:zonoreach@zonoreach.brt.backend=exact@zonoreach.k=60")
        .unwrap();
    assert_eq!(
        (named.label.as_str(), named.overrides),
        ("exact-k60", p.overrides.clone())
    );
    for (spec, what) in [
        ("nope", "unknown policy 'nope'"),
        ("zonoreach@k", "'k' is not an override"),
        ("zonoreach@=3", "'=3' is not an override"),
    ] {
        let e = PolicySpec::parse(spec).unwrap_err().to_string();
        assert!(e.starts_with(&format!("--policy '{spec}'")), "{e}");
        assert!(e.contains(what), "{spec}: {e}");
    }
    let plan = |policies: &[&str]| {
        SweepPlan::new(&SweepInput {
            scenario: "double-integrator",
            file: None,
            set: &[],
            starts: "x0",
            start_seed: 0,
            seeds: "1",
            policies: &strings(policies),
            min_time: true,
        })
    };
    let e = plan(&["nmpc"]).unwrap_err().to_string();
    assert!(
        e.contains("--policy 'nmpc'") && e.contains("not defined"),
        "{e}"
    );
    let e = plan(&["zonoreach@zonoreach.k=-3"]).unwrap_err().to_string();
    assert!(e.contains("--policy 'zonoreach@zonoreach.k=-3'"), "{e}");
    assert!(e.contains("zonoreach.k"), "{e}");
    let e = plan(&["zonoreach@zonoreach.nope=1"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("zonoreach.nope"), "{e}");
    let e = plan(&["mpc", "mpc"]).unwrap_err().to_string();
    assert!(e.contains("given twice"), "{e}");
    assert!(plan(&["mpc", "zonoreach@zonoreach.brt.backend=exact"]).is_ok());
    let e = refused(&SweepInput {
        scenario: "double-integrator",
        file: None,
        set: &[],
        starts: "values:1e300;0",
        start_seed: 0,
        seeds: "1",
        policies: &strings(&["zonoreach"]),
        min_time: true,
    })
    .to_string();
    assert!(e.starts_with("--starts: the start (1e300, 0.0)"), "{e}");
}

#[test]
fn the_cap_names_the_counts() {
    let e = refused(&SweepInput {
        scenario: "double-integrator",
        file: None,
        set: &[],
        starts: "grid:-1,1,100;-1,1,100",
        start_seed: 0,
        seeds: "6",
        policies: &strings(&["zonoreach", "mpc"]),
        min_time: true,
    });
    assert_eq!(
        e,
        SweepError::TooManyRuns {
            starts: 10_000,
            seeds: 6,
            policies: 2
        }
    );
    let m = e.to_string();
    assert!(m.contains("more runs than a sweep can hold"), "{m}");
    assert!(m.contains("10000 starts") && m.contains("6 seeds"), "{m}");
    assert!(m.contains("2 policies") && m.contains("120000 runs"), "{m}");
    // Counts that overflow are refused before anything is made.
    let e = refused(&SweepInput {
        scenario: "double-integrator",
        file: None,
        set: &[],
        starts: "grid:0,1,18446744073709551615;0,1,18446744073709551615",
        start_seed: 0,
        seeds: "0..9223372036854775807",
        policies: &strings(&["zonoreach"]),
        min_time: true,
    })
    .to_string();
    assert!(e.contains("more than 2^64"), "{e}");
    assert_eq!(
        pool(Some(0)).unwrap_err().to_string().get(..10),
        Some("--threads:")
    );
}

#[test]
fn csv_quotes_what_needs_it() {
    assert_eq!(csv_field("a,b"), "\"a,b\"");
    assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    assert_eq!(csv_field("plain"), "plain");
}

#[test]
fn counts_are_in_words_with_their_plural() {
    use super::counted;
    assert_eq!(counted(1, "seed"), "1 seed");
    assert_eq!(counted(36, "run"), "36 runs");
    assert_eq!(counted(2, "policy"), "2 policies");
    assert_eq!(counted(3, "minimum-time search"), "3 minimum-time searches");
    assert_eq!(counted(0, "thread"), "0 threads");
}
