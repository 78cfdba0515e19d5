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
        "210dfc7aa4aee6a629284d3fa190c0fedfc4758c7a1fa1cd48926ded5cb4510f",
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
        "4eac7506ac3f5e73fb6faeff51e70d00e7a1ea3389893ee3f5e31864421f3abb",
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
        "a1d8471535f06bdd750193918a53f7dc96e2f6301ec07f4af72ad427f9ad802a",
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
        "2bb6063b960da01f9235b1c43f1d4a63a4899947308dea33f0221b742a31cce8",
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
        "ab5bdd4434f18a4873ea10f1706ac574d9123cdc01cc0c129453f26b1f3d3f9b",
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
        "315e10b150b116018a92f5f104bbaa4ddf6f290aee9cd44c881389b7602e4d83",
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
        "1dc34bc637dc5b91ca3a064d514575f044466f17fe1d6ab49c973a17a15fa91c",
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
        "3489f89c4aa11f3a78784e4b891915d752ace108db720769e89fae8e59607d66",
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
        "86ef8459442b5c500acc49c28d2be5100695f783b60aa107f895a68c4a1d838d",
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
        "e8631628ffa8dce461cf52d2c1f71666d83c243ad93afe8622239ec39945f561",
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
        "07911282d7a3e4c81c16d76fbd8119eaa72dca867545a4ac8c9b68b74a8d99eb",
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
        "56b85ac9a00b1ffbcf743305cb50eabfdb8d16bc94bb9b9c68947df39d14c4f2",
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
        "4af31b47864119080a6299a0d26f5c70bf644d4489c3c0f2f5e712cb64db0b1f",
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
        "2473cd9c86c68268308becef3dcfc6186d8052985b5556a6672c2ef6c13bc57c",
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
