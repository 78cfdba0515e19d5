//! "Bring your own plant": the Python plant in `plant-sim/python/` (written against
//! shared/IPC-CONTRACT.md with the official `iceoryx2` package from PyPI, pinned in its
//! requirements.txt) drives the Rust controller. The test makes its own virtual environment
//! (`target/python-plant-venv`, once; `python3 -m venv` and `pip install -r requirements.txt`).

use super::*;
use std::path::PathBuf;
use std::sync::OnceLock;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The virtual environment's Python with the pinned iceoryx2 installed (made on first use).
fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let venv = zonoreach_tests::rig::target_dir().join("python-plant-venv");
        let py = venv.join("bin").join("python");
        // The pinned version (requirements.txt: iceoryx2==X), installed: a changed pin is
        // installed again.
        let req =
            std::fs::read_to_string(repo().join("plant-sim/python/requirements.txt")).unwrap();
        let pin = req
            .lines()
            .find_map(|l| l.trim().strip_prefix("iceoryx2=="))
            .expect("requirements.txt pins iceoryx2==<version>")
            .to_string();
        let works = |py: &Path| {
            std::process::Command::new(py)
                .args([
                    "-c",
                    "import importlib.metadata as m, iceoryx2; print(m.version('iceoryx2'))",
                ])
                .output()
                .is_ok_and(|o| {
                    o.status.success() && String::from_utf8_lossy(&o.stdout).trim() == pin
                })
        };
        if !works(&py) {
            let run = |cmd: &mut std::process::Command, what: &str| {
                let o = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
                assert!(
                    o.status.success(),
                    "{what} failed: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
            };
            run(
                std::process::Command::new("python3")
                    .args(["-m", "venv"])
                    .arg(&venv),
                "python3 -m venv (the Python plant's test needs Python 3.8 or later)",
            );
            run(
                std::process::Command::new(&py)
                    .args([
                        "-m",
                        "pip",
                        "install",
                        "--disable-pip-version-check",
                        "-q",
                        "-r",
                    ])
                    .arg(repo().join("plant-sim/python/requirements.txt")),
                "pip install -r plant-sim/python/requirements.txt",
            );
            assert!(works(&py), "iceoryx2 does not import in {}", venv.display());
        }
        py
    })
}

/// Starts the Python plant with `args` (after the rig's binaries are built: a build while the
/// plant's start-up wait runs could outlast it).
fn python_plant(args: &[&str]) -> Proc {
    let _ = zonoreach_tests::rig::bin("controller");
    let script = repo().join("plant-sim/python/zonoreach_plant.py");
    let mut all = vec![script.to_str().unwrap()];
    all.extend_from_slice(args);
    Proc::start_program(python(), &all)
}

fn hash_of_simulate(scenario: &str, out: &Path) -> String {
    let (ok, s, err) = zonoreach(&[
        "simulate",
        scenario,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    s["trajectory_sha256"].as_str().unwrap().to_string()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_python_plant_drives_the_rust_controller_bit_for_bit_as_simulate() {
    let d = temp_dir("py-plant");
    for scenario in ["double-integrator", "pendulum", "dubins"] {
        let run = run_id(&format!("py-{scenario}"));
        let report = d.join(format!("{scenario}.json"));
        let rec = d.join(format!("rec-{scenario}"));
        let plant = python_plant(&[scenario, "--run-id", &run]);
        let controller = Proc::start(
            "controller",
            &[
                scenario,
                "--run-id",
                &run,
                "--report",
                report.to_str().unwrap(),
                "--record",
                rec.to_str().unwrap(),
            ],
        );
        let oc = controller.wait(Duration::from_secs(60));
        let op = plant.wait(Duration::from_secs(30));
        assert!(
            oc.status.success(),
            "{}",
            String::from_utf8_lossy(&oc.stderr)
        );
        assert!(
            op.status.success(),
            "{}",
            String::from_utf8_lossy(&op.stderr)
        );
        let c = json_file(&report);
        assert_eq!(c["status"], "reached", "{scenario}");
        assert_eq!(
            c["trajectory_sha256"].as_str().unwrap(),
            hash_of_simulate(scenario, &d.join(format!("sim-{scenario}"))),
            "{scenario}: the Python plant's run is not simulate's"
        );
        assert_clean(&run);
        // Its recording (made by the controller's recorder) replays identically.
        let (ok, _, err) = zonoreach(&[
            "replay",
            scenario,
            rec.to_str().unwrap(),
            "--out",
            d.join(format!("replay-{scenario}")).to_str().unwrap(),
        ]);
        assert!(ok, "{scenario}: {err}");
    }
    // Realtime: the Python plant paces the run; it reaches the target.
    let run = run_id("py-realtime");
    let report = d.join("realtime.json");
    let plant = python_plant(&["double-integrator", "--run-id", &run, "--mode", "realtime"]);
    let controller = Proc::start(
        "controller",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--mode",
            "realtime",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let oc = controller.wait(Duration::from_secs(60));
    let op = plant.wait(Duration::from_secs(30));
    assert!(
        oc.status.success(),
        "{}",
        String::from_utf8_lossy(&oc.stderr)
    );
    assert!(
        op.status.success(),
        "{}",
        String::from_utf8_lossy(&op.stderr)
    );
    assert_eq!(json_file(&report)["status"], "reached");
    assert_eq!(json_file(&report)["mode"], "realtime");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_python_plant_and_the_rust_controller_refuse_each_others_mismatches_by_name() {
    let d = temp_dir("py-refuse");
    let report = d.join("c.json");
    // The issue's case: a plant at dt = 0.02 and a controller at dt = 0.01 of the same
    // scenario. Both stop before state 0, naming the field and both values.
    let run = run_id("py-dt");
    let plant = python_plant(&["double-integrator", "--run-id", &run, "--set", "dt=0.02"]);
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
    let (oc, op) = (
        controller.wait(Duration::from_secs(30)),
        plant.wait(Duration::from_secs(30)),
    );
    let want = "run description mismatch: dt: plant 0.02, controller 0.01";
    let (ec, ep) = (
        String::from_utf8_lossy(&oc.stderr),
        String::from_utf8_lossy(&op.stderr),
    );
    assert!(!oc.status.success() && ec.contains(want), "{ec}");
    assert!(!op.status.success() && ep.contains(want), "{ep}");
    // The controller's report says why.
    let r = json_file(&report);
    assert_eq!(r["status"], "error", "{r}");
    assert!(
        r["message"].as_str().is_some_and(|m| m.contains(want)),
        "{r}"
    );
    std::fs::remove_file(&report).unwrap();
    assert_clean(&run);
    // A plant of contract version 1 (the Python plant's --contract 1) that made the services
    // with version 1's settings: the controller cannot open them and says why.
    let run = run_id("py-v1");
    let plant = python_plant(&[
        "double-integrator",
        "--run-id",
        &run,
        "--contract",
        "1",
        "--startup-timeout-ms",
        "3000",
    ]);
    // Once the plant has made its services (with version 1's settings, queues of 2)...
    {
        let peer = Peer::new("observer", &run);
        let name: ServiceName = ipc::service_names(&run)
            .unwrap()
            .0
            .as_str()
            .try_into()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        while peer
            .node()
            .service_builder(&name)
            .publish_subscribe::<PlantState>()
            .open()
            .is_err()
        {
            assert!(
                Instant::now() < deadline,
                "the v1 plant never made its services"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    // ... the controller cannot open them with version 2's, and says why.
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
    let oc = controller.wait(Duration::from_secs(30));
    let op = plant.wait(Duration::from_secs(30));
    let ec = String::from_utf8_lossy(&oc.stderr);
    assert!(
        !oc.status.success() && ec.contains("a peer of contract version 1"),
        "{ec}"
    );
    assert!(!op.status.success());
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}
