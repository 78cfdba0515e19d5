//! The trajectory hash of every scenario, BRT backend, chattering filter and baseline, recorded
//! before the one-loop redesign (issue 12) and kept equal by it, and of the planner schedule
//! (issue 13), recorded before its plans moved after the publish: a refactor changes no result.
//! Every grid row is pinned to `zonoreach.precision=f64` (the hashes recorded before the solver
//! became generic over its real type, issue 15, and kept equal by it) and has an f32 twin
//! (`zonoreach.precision=f32`, single precision), recorded when f32 was added.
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
        "a80ad66382d57408228c141ea865b7bf1212d60ec9840e733d4440d2508c1b02",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "929c669a5e898ef8eb5cbb05143838238d766c0d4b65f439553f539090431389",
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
        "4f4409d9242382acae405762780a0bf9aad8f042519e8a566a47d60b4d1db464",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.chattering=hysteresis",
        ],
        "fcc2a4df9254c0caa55dbb960f5cf240d05d804a128aeb4df3b8792bfcf4ded3",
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
        "3ea7b29a1f23a859c316574056010913785a68ebfb48e5fa99b0bd67413ba2d2",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
            "zonoreach.chattering=low-pass",
        ],
        "a0015a946777dd8038f90e545acb65f6ccabb8bc1e723d59c8c45fbcdb09b717",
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
        "96dd49a9689459122b67b43a004d9923af8486f4923c4a54a17ff9fa76113835",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "645206f8fbf3002c86d256c7e5428ea50c2eb17d1d250ec163598f79e64d147a",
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
        "e8d168fcd87d9bea0df07811f0b0836474899f71bcd6550ce970ee4bd0f3c4da",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "07079b523dba95de61f44752d3fea014db489b76b0ae82338284f917f3aba074",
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
        "87863d9a149a7bd1a38ae31263876457241bdfd7b4eb949ac383ddb9cf9c8548",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt=grid", "zonoreach.precision=f32"],
        "627101546f086e56e64e5b00ff8c0861b8db52ed29de25d99bce3514193ffc06",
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
        "e997bdbe8589d988765d4a7246f408421589c3a3ffeccd7646b50f2f559c2e22",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "c1aa8ba29d8093a6a73752169634a07843b0d87570c777cd6fd9d4eaf6f10248",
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
        "20e119bef6f20b0ce7b6a02772239564ee53fbda5b72c8476165474762be72f8",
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
        "70bc054bc1a8dd69b5f6c95f5b5ec05ec8d8e63dedd1ea50551ce4edbf8aea86",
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
        "35be5ed5f20fae4a4b017a930a6fcf6fff9f0ed90781db57703eabfa160e5301",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "abc52b003b11d9f713ad53af4931d08506d16ccf2fd2610b085c2588680c4799",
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
        "29549d957a019bf60ebc914be82708048827119f1aef5c7047511d7088f476d6",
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
        "54069241832cc49a20f8d1c837b599d05d9b1c6e3e3349f28ee98a6c1b41045f",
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
        "6f1900a4df27774a6cd006c3507217e3fce73ce3699423c11ce207e0e67c52ff",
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
        "727814130466c38182508ad86641f2aa60c37ba6f5d14856af88f10f80e63f63",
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
        "63a432396148bc0cd2fb9b2e8bf16c737c333487ae4d9bd33b44919f1baf28c1",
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
        "19130bbd73e1ec6aa37866ed00f2b366675b4132ad4bfcb32c221fafb203723c",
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
        "57b3f79390ebb15d83d29b8cd368074ea5fb40759361ac8e1cdf0b346089e641",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "ee3982da09ba199c6dc72b8faf3236b39be1d44cad212d1c2e774e8ce0e93396",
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
        "208fbf3827e081e7534a814ba281ae34be0ebd7fe663688ed3ff4b7e00aea146",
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
        "f26e5ca15524ba09358011a656478c1618c3c410704d08c13dfdaceea0262659",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.replan=planner",
            "zonoreach.brt=grid",
            "zonoreach.precision=f32",
        ],
        "a7144d3ce37315f4803d618a9795a93d8860087d64461bc24539b724c933055a",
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
