//! The trajectory hash of every scenario, BRT backend, chattering filter and baseline, recorded
//! before the one-loop redesign (issue 12) and kept equal by it, and of the planner schedule
//! (issue 13), recorded before its plans moved after the publish: a refactor changes no result.
//! Every grid row is pinned to `zonoreach.precision=f64` (the hashes recorded before the solver
//! became generic over its real type, issue 15, and kept equal by it) and has an f32 twin
//! (`zonoreach.precision=f32`, single precision), recorded when f32 was added.
//!
//! The grid rows were re-recorded once since, when WENO5 went from six divisions to one (issue
//! 15: the same expression in exact arithmetic, a few ulps apart). The hash covers the value V
//! at the current state, and only V moved: `python3 benches/compare_builds.py OLD NEW` on the
//! two builds' `zonoreach` binaries found t, x, u, x_int and the replan flags identical in
//! every grid row, and max |dV| 9e-16 (f64) and 3.3e-7 (f32).
//!
//! The hashes are those of `zonoreach simulate` (the in-process closed loop); the two-process
//! tests check that `zonoreach run` in lockstep gives the same hash. A change in any row means
//! a change in what the controller computes: if it is meant, re-record the row with
//! `cargo test -p zonoreach-tests --test golden_hashes -- --nocapture` and say why in the commit.

use zonoreach_controller::experiment::simulate_policy;
use zonoreach_controller::harness::PolicyChoice;
use zonoreach_shared::scenario::ScenarioConfig;

/// (scenario, policy, overrides, SHA-256 of the trajectory bytes).
const GOLDEN: &[(&str, &str, &[&str], &str)] = &[
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f64"],
        "53aaa32335b8bfdeb2cdf429bdb4d997e2e999bf43453f87b4a126605beb9c4f",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "36876bf09e006ab3e069829eac1114888930bf52a96520b6afd3ddef7667b539",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=exact"],
        "421adf05b0539d2d9fb721fa150d16a7c30009d8484288edd417e4858fc8edc3",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.chattering=hysteresis",
        ],
        "f20ce2bf7c4a5815c2bcfc93f9bdd8301d02a3db87a88983863aa1012ffdf422",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.chattering=hysteresis",
        ],
        "41794f77f4a320296de201b2201113c3d2d3c8a6866b53d5191b3871a4e384c5",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=exact", "zonoreach.chattering=hysteresis"],
        "7df70e8dc3b9bbd950d42250bd620a136835f91780979133a2515cb1f311d21e",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.chattering=low-pass",
        ],
        "76fa8d75ea5eac254d875b8e5cddfe2232ef517b9b7f0a6e8036c60df3b323a1",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.chattering=low-pass",
        ],
        "e2747b839be7ca938eb71f441380babf4a7c55420f70238732b6bedad5d4e8dc",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=exact", "zonoreach.chattering=low-pass"],
        "2cb81c74be70c77af95a9c5f5538a11ca3045304ef11ca7cef2e5d2441b0a602",
    ),
    (
        "double-integrator",
        "time-optimal",
        &[],
        "a0c836bd56e1e26af806e8ad04793f64d23cf65a76647a3aa6245525ce7dbf14",
    ),
    (
        "double-integrator",
        "mpc",
        &[],
        "471dd7ad7e100775ec7a5d71b2f6bab170925c3212ade8dbc2f71fded6425876",
    ),
    (
        "double-integrator",
        "mpc-q-diag",
        &[],
        "244030ccdfda31ae7873978da68a3b3aaecd1ec6911e96b460dc9c8ea7ddb472",
    ),
    (
        "double-integrator",
        "mpc-no-terminal",
        &[],
        "aaa847236a0f0819a512ed40d4bd39dc067e069ab8af82515fe9aded8a740b5d",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f64"],
        "58173a1b06151c424b9b66f8db80f7f6e9440e8e048caa696df765e5ba97fadf",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "e1edad4a2625aae613a6e816e2df9b97af4ef9e344c8cb8dbd1f9a0a37dd3964",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt=exact"],
        "879c5ca5bf0e2086c23a092fb38e262ac41ce0181bc1ec331062f090e14defa4",
    ),
    (
        "pendulum",
        "nmpc",
        &[],
        "05b8973faee31932a198bf18dde6107a65c7412dc07831fb8e4e625607a7eca8",
    ),
    (
        "pendulum",
        "nmpc-100",
        &[],
        "4c2f422cc0fb77e18967ab36fd30d310b3f29f5d7ea8c158b5982405cf3bf365",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f64"],
        "e29c537d2ef0eee23a7aac873a5d1ba31aa8cdcb5cd56d1a973516f61e1805bd",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "783ab310248de7a4ad8fe022b7b9724fab47e01a49e6fc06c5cd634b1a9fd2cf",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt=exact"],
        "a6ea3f7b471e59ddb622ba0229a38050654b95855c051044936e99b357ee4cda",
    ),
    (
        "pendulum-as-printed",
        "nmpc",
        &[],
        "7646fe6f76bece92c56ee16813295f457a8879a94e161d20ebe0fa24ff6ab7a7",
    ),
    (
        "pendulum-as-printed",
        "nmpc-100",
        &[],
        "4229198527d5b3bda9fbd504afb7a5a352a69e52b4455b1ad5bb3645015ae686",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f64"],
        "ab38f2001cc8de6a99a43cd02dcdd1c158f8686bc37bf3e38e95c9d5b15a41a9",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "d19b2336e20f2dd0cb4608c5ba26ef55bdb3c3e0f23eaa1573cfed9f9e00c7c5",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt=exact"],
        "4310bed3c17d4e2a02643124a2a1310e7a43363013e638c9b6e6277e20d8ae87",
    ),
    (
        "dubins",
        "nmpc",
        &[],
        "e1128c850f97fb2052e886c14d172435d8b1c15bb54ef4b4fa9fc7d650d2cb11",
    ),
    (
        "quad-integrator",
        "zonoreach",
        &["zonoreach.brt=exact"],
        "3cafaefbac8f0960834e20567f7bc043a9a23456506f61f62c08f6386be67d41",
    ),
    // The planner schedule (issue 13), recorded at d2b955a, before plans were adopted and
    // requested after the publish: the move changed no result. (The Dubins rows name the
    // plan delay they were recorded with, 8: the preset's is 10 since.)
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
        ],
        "cab593264f60facd835261215ea822765b80752175d49ccdd005c0ee8ddb2437",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "3255c602c7d3d5a4e0d2091b1214a59f481ae2040e4bb9736848f10a352d827b",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.plan_from=newest",
        ],
        "4eea4f4d5125bb29647e89e838591085ca2cf3f5dbf909a94e342918c2e00971",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.plan_from=newest",
        ],
        "439f9c6517be141604c35bb8a71b9b8808214c77f60a85d1f352af3cf925754f",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.replan=planner", "zonoreach.brt=exact"],
        "a0bef6090366b617ca8b1347a5750fee881fc14f3ee219e563ebf8b3f0bc52ac",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
        ],
        "d81f3a812803c25b2fd5483de8028c866707e26e5496fbd10d3032cc5a14c4b4",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "cd12fa00a822f8487c02cf8ee5c85982eb2a8fc22f81dd08f333a599abbccc9c",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.plan_from=newest",
        ],
        "df0f51dc65d48cdbf34f70ec3c7cc84d50df986dcec381ba86ac407fc5fdfdd4",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.plan_from=newest",
        ],
        "cc12786568c6a3d02e831470ebbd1b8785a49a5936d1eb8b12d4114d323c2133",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.replan=planner", "zonoreach.brt=exact"],
        "35962a67e1de347fbcc18a333ab1a003820514640a34378cd37d788a99139c9e",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.plan_delay=8",
        ],
        "3557da5e3989e3a104c7cfd6b10541569fb20e274d6b0dbd154a0b6928bfbd88",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.plan_delay=8",
        ],
        "79bbecb1694914e2a4a159562bcae3c53dbb7955a5d7de35cfbe12f30364b13c",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.plan_from=newest",
            "zonoreach.plan_delay=8",
        ],
        "7890cd12c25649183b434b34e52bf00f1d6ff8802373c32ccc90a3c35660efaf",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.plan_from=newest",
            "zonoreach.plan_delay=8",
        ],
        "89a4059de4bdbed3f373f588f1100b325ea59a9ec915894f320d0711c83fab89",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=exact",
            "zonoreach.plan_delay=8",
        ],
        "11d62a1173a371e317033e62cea6005fcb4f7902226c29dc625c1f32fe96270d",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
        ],
        "d46f86e5452c1f8e39785197dd217f968523fbb93673a03f224d23f954524cd0",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "91caa5ef89dd4456039e9fe63d28b2227b44a481ebd1265663f95b178d80583b",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
            "zonoreach.plan_from=newest",
        ],
        "89cbda4275a64aeb009653b8d5cd8900ea26b1641e0e8d12f2d1ab9cc72bfdd1",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.plan_from=newest",
        ],
        "3b2d3f579c8c606eb0de724a5e30623258fd0f56e62c3c0e76ad302f37eb4132",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.replan=planner", "zonoreach.brt=exact"],
        "058a976153cbdbcb68fc3d7cc48c2e9a09ac6d834d1917b406eb1c9153f170ea",
    ),
    (
        "quad-integrator",
        "zonoreach",
        &["zonoreach.replan=planner", "zonoreach.brt=exact"],
        "bcd22511f275e394d463a4cf34e5d91e843c450fe0a1d77f60973ea1b3763b8f",
    ),
    // The Dubins preset's plan delay of 10, recorded when it changed from 8.
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f64",
        ],
        "ed6c1734ab23fc9c5d19e7ddb4dfce33e82b8a5ef0d302c7f5f213aa5f8c6b81",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "5a10a1fdf6cfd4ba4a1fd61c5cf7cdabbf39772da7b363747aa79f4923586acf",
    ),
];

fn config(scenario: &str, overrides: &[&str]) -> ScenarioConfig {
    let overrides: Vec<String> = overrides.iter().map(|o| (*o).to_owned()).collect();
    ScenarioConfig::load(scenario, None, &overrides).expect("scenario and overrides in the table")
}

#[test]
fn every_scenario_backend_and_baseline_keeps_its_trajectory_hash() {
    assert!(!GOLDEN.is_empty(), "no golden hashes recorded");
    let mut wrong = Vec::new();
    for (scenario, policy, overrides, want) in GOLDEN {
        let choice = PolicyChoice::parse(policy).expect("policy name in the table");
        let e = simulate_policy(&config(scenario, overrides), choice)
            .unwrap_or_else(|err| panic!("{scenario} {policy} {overrides:?}: {err}"));
        println!(
            "    (\"{scenario}\", \"{policy}\", &{overrides:?}, \"{}\"),",
            e.trajectory_sha256
        );
        if e.trajectory_sha256 != *want {
            wrong.push(format!(
                "{scenario} {policy} {overrides:?}: {} (recorded {want})",
                e.trajectory_sha256
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "trajectory hashes changed:\n{}",
        wrong.join("\n")
    );
}
