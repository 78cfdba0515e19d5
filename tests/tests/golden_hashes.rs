//! The trajectory hash of every scenario, BRT backend, chattering filter and baseline, recorded
//! before the one-loop redesign and kept equal by it, and of the planner schedule,
//! recorded before its plans moved after the publish: a refactor changes no result.
//! Every grid row is pinned to `zonoreach.brt.precision=f64` (the hashes recorded before the solver
//! became generic over its real type, and kept equal by it) and has an f32 twin
//! (`zonoreach.brt.precision=f32`, single precision), recorded when f32 was added.
//!
//! The grid rows were re-recorded since, when WENO5 went from six divisions to one and its
//! smoothness indicators were written mirror-symmetrically to be shared between neighbouring
//! nodes (the same expressions in exact arithmetic, a few ulps apart). The hash covers
//! the value V at the current state, and only V moved: `python3 benches/compare_builds.py OLD
//! NEW` on the `zonoreach` binaries of ca34070 and of the change found t, x, u, x_int and the
//! replan flags identical in all 51 rows, and max |dV| 6.6e-16 (f64) and 6.6e-7 (f32).
//!
//! The hashes are those of `zonoreach simulate` (the in-process closed loop); the two-process
//! tests check that `zonoreach run` in lockstep gives the same hash. A change in any row means
//! a change in what the controller computes: if it is meant, re-record the row with
//! `cargo test -p zonoreach-tests --test golden_hashes -- --nocapture` and say why in the commit.

use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::simulate_policy;
use zonoreach_runtime::harness::PolicyChoice;

/// (scenario, policy, overrides, SHA-256 of the trajectory bytes). The first eleven rows (recorded
/// when they were added) pin the identified models: the first two, recorded when
/// held state columns were added (`identify.state_after`), a noisy Dubins car on the grid
/// backend (f64 and f32) with them, the output-error refinement and an 8-step start-up; the
/// third, recorded when the hysteresis filter was made to hold only planned commands, a noisy
/// Dubins car with the output-error refinement and that filter; of the eight after it, the
/// first two are told the sensor noise (`identify.noise`). The next five pin the
/// plant's seeded draws (disturbance, noise, mismatch) and the robust variant.
const GOLDEN: &[(&str, &str, &[&str], &str)] = &[
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=1.1",
            "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
            "zonoreach.identify.output_error=3",
            "zonoreach.identify.state_after=46",
            "zonoreach.identify.startup_steps=8",
        ],
        "55e34bac4f849069aede6c52eb483dc404fafcc256d499e1eed9e38e9d59d564",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=1.1",
            "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
            "zonoreach.identify.output_error=3",
            "zonoreach.identify.state_after=46",
            "zonoreach.identify.startup_steps=8",
        ],
        "0a3e94cb8acd4ea270c99f132d94fff0fa6d8b276c98683bacb73ca01cd61961",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=exact",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=1.1",
            "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
            "zonoreach.identify.output_error=3",
            "zonoreach.chattering.mode=hysteresis",
            "zonoreach.chattering.hysteresis_band=0.2",
        ],
        "8abdc7980dadebee11376f0d1067e80b7835aeb244809929aefa6cd40cab82b8",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "plant.noise.kind=gaussian",
            "plant.noise.level=[0.002,0.01]",
            "plant.mismatch.mass=1.1",
            "plant.mismatch.length=1.1",
            "zonoreach.identify.noise=[0.002,0.01]",
        ],
        "b04de7cf6fb5b101af847bfcdcb647e1351e258da22e462120eb390b22ec95cd",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=exact",
            "zonoreach.identify.prior=jacobian",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=1.1",
            "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
        ],
        "10dc6e4e9fc11f71e3782617382e8258124eef3a9edd985fb85c65cd8d579496",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "6f021ab0de2fba02e75725002f58814f82af3a10d01be01044704dad2bafb948",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.model=identified", "zonoreach.brt.backend=exact"],
        "b9079d3182cb985c013e70d0a6640debebec6b3f27dbe00dc68543988e96aaea",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "2ba8d296752da88cd56d4f488863ff279f7f0273eb0d1bbfabe5a577f9e78693",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.model=identified", "zonoreach.brt.backend=exact"],
        "a87c0a22504a63515b86bdc6eeed44c56bb705bc694a7a43bd6644b4c00dbde5",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.model=identified",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "dacde73640160aeb2827b8f4f0c790f35c048ab1fa9198be102ba55931c5adec",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.model=identified", "zonoreach.brt.backend=exact"],
        "8cb0eaa9fa6416cd972aa9d70c9f294543a9eb5aaa646ecad6234ffd0f692b76",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "plant.disturbance.on=state",
            "plant.disturbance.lo=[0.0,-0.1]",
            "plant.disturbance.hi=[0.0,0.1]",
            "plant.seed=3",
            "zonoreach.robust.enabled=true",
            "zonoreach.robust.disturbance_lo=[0.0,-0.1]",
            "zonoreach.robust.disturbance_hi=[0.0,0.1]",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "029da6c849c937bdea4034a0ab2165541c5b88e77a3f5659e752d49e0a3bfddd",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "plant.disturbance.on=state",
            "plant.disturbance.lo=[0.0,-0.1]",
            "plant.disturbance.hi=[0.0,0.1]",
            "plant.seed=3",
            "zonoreach.robust.enabled=true",
            "zonoreach.robust.disturbance_lo=[0.0,-0.1]",
            "zonoreach.robust.disturbance_hi=[0.0,0.1]",
            "zonoreach.brt.backend=exact",
        ],
        "e8f2cdcf97d60eb70dc8a893ae3c4865e1c9b774513ffdbe3d1184bc69ac8820",
    ),
    (
        "double-integrator",
        "mpc",
        &[
            "plant.disturbance.on=state",
            "plant.disturbance.lo=[0.0,-0.1]",
            "plant.disturbance.hi=[0.0,0.1]",
            "plant.disturbance.pattern=away-from-target",
            "plant.seed=3",
        ],
        "573aaf4a7646ad4d7ba5ba1773fce70f00ebdb64e044493bd7f683a53934a635",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "plant.noise.kind=gaussian",
            "plant.noise.level=[0.002,0.01]",
            "plant.mismatch.mass=1.1",
            "plant.mismatch.length=1.1",
            "plant.seed=5",
            "zonoreach.brt.precision=f32",
        ],
        "00e9d091963f69115c66b80965147633c92225e64d22a5911d243151f52ec9f8",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=0.9",
            "plant.seed=2",
            "zonoreach.brt.backend=exact",
        ],
        "68ec2e3bdc17b5faec29c5e6b9729d8cd4ab7388fa12832e27d69a44e2cfeda5",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "532b617d813a11792b3c035b3ca20b60ef4661411fde9efa3a35a53a9da7ca79",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f32"],
        "0a5f7398db3dc35c71391a5de202ab2ce6b3f23c882c30e9dd2ffec657ddba3f",
    ),
    (
        "double-integrator",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
        "421adf05b0539d2d9fb721fa150d16a7c30009d8484288edd417e4858fc8edc3",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.chattering.mode=hysteresis",
        ],
        "9618b384302148af20bf71c3a2bb92e9c71646286e85976d27ce3d384bc24953",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.chattering.mode=hysteresis",
        ],
        "7e70de0166cbd3bc09f07f5e13eae834da903a1143a9784ffae138d9b9cb93a3",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=exact",
            "zonoreach.chattering.mode=hysteresis",
        ],
        "7df70e8dc3b9bbd950d42250bd620a136835f91780979133a2515cb1f311d21e",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.chattering.mode=low-pass",
        ],
        "89cf8b8b3e986980f66e63e78d56097ca7fe62b4fcf6618a22db8f4df32be50b",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.chattering.mode=low-pass",
        ],
        "fafcb62ee592c1c79e3204245eaf846bbe79c5851757cf6338fc7e5a71380300",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.brt.backend=exact",
            "zonoreach.chattering.mode=low-pass",
        ],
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
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "b21613c4e1ccf8f1a76ab94c63019466651756abb0268d5a716bf7d4fdec4bfc",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f32"],
        "08f77f2b79c4fe808ae6996a4530235b4e90e9040f3a6f0d7642d77ea381575d",
    ),
    (
        "pendulum",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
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
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "434a898da99df21b5f938b157d5aa04942d31d6890d554185bd2bea07005024c",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f32"],
        "403f7c77feaad6b1665f00f87c8f52f8f09f0046d78699a0e1234287c306e597",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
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
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "2ad06dc9111c7ad99d743601303418e8d5daff86de56f425a7edeed73efa8a9c",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f32"],
        "e5daa75437dcd3a44eb4c2aa486510964049d280ef038684a526654c218ff69e",
    ),
    (
        "dubins",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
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
        &["zonoreach.brt.backend=exact"],
        "3cafaefbac8f0960834e20567f7bc043a9a23456506f61f62c08f6386be67d41",
    ),
    // The planner schedule, recorded at d2b955a, before plans were adopted and
    // requested after the publish: the move changed no result. (The Dubins rows name the
    // plan delay they were recorded with, 8: the preset's is 10 since.)
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "ea7929044203922325a6394238922b3d1ece8ba4e1a7ccacc0973e390dccea79",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "486dbbe8cb68156a6f3cefd835b23276a8c863f1dfa3363d9a9bc7af8271abca",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.schedule.plan_from=newest",
        ],
        "65597d7f732db9f57bf1c0573472402f0f4b09a6d3efdebd9c5cf5b261871544",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.schedule.plan_from=newest",
        ],
        "adac77af92a3d55cfabf49d4e0a70324b6c7bf971a3a2cfa9c21576daa58039b",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
        ],
        "a0bef6090366b617ca8b1347a5750fee881fc14f3ee219e563ebf8b3f0bc52ac",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "c13bf1cfe3746ac092c9a58176c360fd0e3a7c255d5bcaef0d37ca7603bb9a01",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "9c719782633865fda765b3915af284a070cf1dac3b0a93adb7078ac466614d7a",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.schedule.plan_from=newest",
        ],
        "1fb1496c4f39a353ef0276a6fa29411de1d8caa2b4147346df06cd7518367ca7",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.schedule.plan_from=newest",
        ],
        "d6619742ffd01feeda9de39fcbeb7154754576f099560b90d192095315fac29c",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
        ],
        "35962a67e1de347fbcc18a333ab1a003820514640a34378cd37d788a99139c9e",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.schedule.plan_delay=8",
        ],
        "e28f5ce4189977ad3b2d9d6335e7acc668c830f6be3915e61d31970787556a88",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.schedule.plan_delay=8",
        ],
        "6e871502d685ae586f93debfda54da355a1d4d996b2400d6c1e3afe0e163258e",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.schedule.plan_from=newest",
            "zonoreach.schedule.plan_delay=8",
        ],
        "bd27783d2f6b7c4489678d33c023d8e013bb04e9c67964be00be28d619631d1e",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.schedule.plan_from=newest",
            "zonoreach.schedule.plan_delay=8",
        ],
        "68a4ff63b7cacb2bea27ab28f3a3fcc027a857ab83d67136f7146bea63938b97",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
            "zonoreach.schedule.plan_delay=8",
        ],
        "11d62a1173a371e317033e62cea6005fcb4f7902226c29dc625c1f32fe96270d",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "bb89d010db8e88ff9f5112a483b828ec5cf82e90f7a04f80997654465093002c",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "cc74d14bd4884da308f7640fcffc8268c066168b195997f6476f0fbde6290505",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
            "zonoreach.schedule.plan_from=newest",
        ],
        "89cbda4275a64aeb009653b8d5cd8900ea26b1641e0e8d12f2d1ab9cc72bfdd1",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
            "zonoreach.schedule.plan_from=newest",
        ],
        "4a2e8a9bc889fb72a39e34f0914b91b05eb7a49bdc97ae9031fe053e02c18482",
    ),
    (
        "pendulum-as-printed",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
        ],
        "058a976153cbdbcb68fc3d7cc48c2e9a09ac6d834d1917b406eb1c9153f170ea",
    ),
    (
        "quad-integrator",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
        ],
        "bcd22511f275e394d463a4cf34e5d91e843c450fe0a1d77f60973ea1b3763b8f",
    ),
    // The Dubins preset's plan delay of 10, recorded when it changed from 8.
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "80ac60bce7ca084d2f7579f7e34e46aee79f4716938dfa23bcee51e20e162703",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f32",
        ],
        "3bd999bbf12b5ee87677e6d8157fe2ac18ce2898e4f0f33042d9125111912c72",
    ),
    // Moving targets, recorded when the chase presets were added.
    (
        "double-integrator-chase",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "17193c4dfa7511fa17c379e72f350de3b71bca1d744a29f8a95e50fa3ac13813",
    ),
    (
        "double-integrator-chase",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
        "18531fa74d5cdf2318f468baa493de22c73833db6adfab8c5b2b6701194f1800",
    ),
    (
        "dubins-chase",
        "zonoreach",
        &["zonoreach.brt.backend=grid", "zonoreach.brt.precision=f64"],
        "f23620ffd65ae5584cc0bf94a9da7401d0b28eb1efaccb40657a607fcb9b4bf0",
    ),
    (
        "dubins-chase",
        "zonoreach",
        &["zonoreach.brt.backend=exact"],
        "b2b843d3112e5be635ab96fe164b7e3dce2c859fe4e119f96c8061ea8d075c5d",
    ),
    (
        "dubins-chase",
        "zonoreach",
        &[
            "zonoreach.schedule.replan=planner",
            "zonoreach.brt.backend=exact",
        ],
        "4a6d4dd9b258a9a742917233f71be8ba57849158049768f81ad9113b2a404866",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=exact",
            "zonoreach.brt.precision=f64",
        ],
        "a0e785c4a5bf3a75da02e91129ae5dc11450f5dd64c30ab8a4ad5e0c52887882",
    ),
    (
        "double-integrator",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "a0e785c4a5bf3a75da02e91129ae5dc11450f5dd64c30ab8a4ad5e0c52887882",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=exact",
            "zonoreach.brt.precision=f64",
        ],
        "acdea86753193979c982caaefd877d619c513f9c0d7010cd848b684002ca75ea",
    ),
    (
        "pendulum",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "acdea86753193979c982caaefd877d619c513f9c0d7010cd848b684002ca75ea",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=exact",
            "zonoreach.brt.precision=f64",
        ],
        "878d9c0f0d842319f24b8361f7126dcb1d07e7c6545d8ccec96409e749131c9e",
    ),
    (
        "dubins",
        "zonoreach",
        &[
            "zonoreach.plan.preset=adaptive",
            "zonoreach.brt.backend=grid",
            "zonoreach.brt.precision=f64",
        ],
        "4bc74ef00173d0235fa0840beddf0ebcc60f935d564483af17d5c070cccd4b67",
    ),
];

/// Algorithm 1's plan, which every row was recorded with (the presets' default since is the
/// adaptive plan, which the last six rows pin with `zonoreach.plan.preset=adaptive`): the row's own
/// overrides come after these.
const PAPER_PLAN: [&str; 4] = [
    "zonoreach.plan.frt_model=local",
    "zonoreach.plan.frt_stretch=1",
    "zonoreach.plan.approach=brt",
    "zonoreach.plan.target_metric=distance",
];

fn config(scenario: &str, overrides: &[&str]) -> ScenarioConfig {
    let overrides: Vec<String> = PAPER_PLAN
        .iter()
        .chain(overrides)
        .map(|o| (*o).to_owned())
        .collect();
    ScenarioConfig::load(scenario, None, &overrides).expect("scenario and overrides in the table")
}

/// Runs row `i` of [`GOLDEN`] and checks that its trajectory hash is the recorded one (prints the
/// row as the table writes it, to re-record a changed row on purpose).
fn check_row(i: usize) {
    let (scenario, policy, overrides, want) = GOLDEN[i];
    let choice = PolicyChoice::parse(policy).expect("policy name in the table");
    let e = simulate_policy(&config(scenario, overrides), choice)
        .unwrap_or_else(|err| panic!("{scenario} {policy} {overrides:?}: {err}"));
    println!(
        "    (\"{scenario}\", \"{policy}\", &{overrides:?}, \"{}\"),",
        e.trajectory_sha256
    );
    assert_eq!(
        e.trajectory_sha256, want,
        "row {i}, {scenario} {policy} {overrides:?}: the trajectory hash changed"
    );
}

/// One test per row of [`GOLDEN`], so that the rows run in parallel; `ROW_TESTS` lists their rows.
macro_rules! golden_rows {
    ($($name:ident: $i:expr),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                check_row($i);
            }
        )*
        /// The rows the tests run, in the order they are listed.
        const ROW_TESTS: &[usize] = &[$($i),*];
    };
}

golden_rows!(
    row_00: 0,
    row_01: 1,
    row_02: 2,
    row_03: 3,
    row_04: 4,
    row_05: 5,
    row_06: 6,
    row_07: 7,
    row_08: 8,
    row_09: 9,
    row_10: 10,
    row_11: 11,
    row_12: 12,
    row_13: 13,
    row_14: 14,
    row_15: 15,
    row_16: 16,
    row_17: 17,
    row_18: 18,
    row_19: 19,
    row_20: 20,
    row_21: 21,
    row_22: 22,
    row_23: 23,
    row_24: 24,
    row_25: 25,
    row_26: 26,
    row_27: 27,
    row_28: 28,
    row_29: 29,
    row_30: 30,
    row_31: 31,
    row_32: 32,
    row_33: 33,
    row_34: 34,
    row_35: 35,
    row_36: 36,
    row_37: 37,
    row_38: 38,
    row_39: 39,
    row_40: 40,
    row_41: 41,
    row_42: 42,
    row_43: 43,
    row_44: 44,
    row_45: 45,
    row_46: 46,
    row_47: 47,
    row_48: 48,
    row_49: 49,
    row_50: 50,
    row_51: 51,
    row_52: 52,
    row_53: 53,
    row_54: 54,
    row_55: 55,
    row_56: 56,
    row_57: 57,
    row_58: 58,
    row_59: 59,
    row_60: 60,
    row_61: 61,
    row_62: 62,
    row_63: 63,
    row_64: 64,
    row_65: 65,
    row_66: 66,
    row_67: 67,
    row_68: 68,
    row_69: 69,
    row_70: 70,
    row_71: 71,
    row_72: 72,
    row_73: 73,
    row_74: 74,
    row_75: 75,
    row_76: 76,
    row_77: 77,
);

#[test]
fn every_row_has_its_test() {
    assert!(!GOLDEN.is_empty(), "no golden hashes recorded");
    let all: Vec<usize> = (0..GOLDEN.len()).collect();
    assert_eq!(
        ROW_TESTS, all,
        "every row of GOLDEN needs its `row_NN: NN` line, each index once and in order"
    );
}
