//! "Bring your own plant" in Rust: `plant-sim/examples/plant.rs` (the contract, the transport
//! and the core's model and integrator, nothing of `plant-sim`'s library) drives the Rust
//! controller to the target, bit for bit as `zonoreach simulate`.

use super::*;
use zonoreach_tests::rig::example;

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_example_plant_drives_the_controller_bit_for_bit_as_simulate() {
    set_log_level(LogLevel::Error);
    let d = temp_dir("example-plant");
    let run = run_id("example-plant");
    let report = d.join("controller.json");
    // Built with the controller (one group: the rig's programs) before either starts.
    let plant = Proc::start_program(&example("plant"), &[&run]);
    let controller = Proc::start(
        "controller",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let oc = controller.wait(Duration::from_secs(60));
    let op = plant.wait(Duration::from_secs(30));
    let (ce, pe) = (
        String::from_utf8_lossy(&oc.stderr),
        String::from_utf8_lossy(&op.stderr),
    );
    assert!(oc.status.success(), "controller: {ce}");
    assert!(op.status.success(), "plant: {pe}");
    let c = json_file(&report);
    assert_eq!(c["status"], "reached", "{ce}");
    assert!(
        pe.contains(&format!("finished after {} steps", c["steps"])),
        "{pe}"
    );
    let (ok, sim, err) = zonoreach(&[
        "simulate",
        "double-integrator",
        "--out",
        d.join("sim").to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    assert_eq!(
        c["trajectory_sha256"], sim["trajectory_sha256"],
        "the example plant's run is not simulate's"
    );
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}
