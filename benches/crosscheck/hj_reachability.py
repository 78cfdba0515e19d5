"""Cross-check `zonoreach brt` against hj_reachability (JAX): double integrator, pendulum, Dubins.

Not part of the test suite (it needs JAX). Usage:

    python3 -m venv /tmp/hjvenv && /tmp/hjvenv/bin/pip install jax==0.10.2 jaxlib==0.10.2 \
        hj_reachability==0.7.0 numpy==2.4.6
    cargo build --release -p zonoreach-cli --bin zonoreach
    taskset -c 0 /tmp/hjvenv/bin/python benches/crosscheck/hj_reachability.py target/release/zonoreach

(`taskset -c 0` pins both solvers to one core, as the book's figures are; without it JAX uses
every core in 3-D.)

For each problem and each precision (JAX float64 against `zonoreach brt --precision f64`, JAX
float32 against `--precision f32`, in one run) it solves with hj_reachability ("very_high"
accuracy: WENO5 + TVD-RK3, CFL 0.75, global Lax-Friedrichs) and with `zonoreach brt --repeat 3
--dump`, and prints the node-wise differences (where the largest is, and the largest within 0.5
of the target) and both solve times (medians of 3 solves, JAX's after a compile run).

The tube is the paper's eq. (7): V <- min(V, l) after every time step, which hj_reachability
expresses as the value postprocessor `min(v, l)`; that is the comparison of record. The script
also solves hj_reachability's own tube formulation (the Hamiltonian postprocessor
`backwards_reachable_tube`, dV/dt = min(0, H)): the same tube in exact arithmetic, a different
discrete scheme, whose gap it prints on a second line ("formulation gap"); on the Dubins box it is
about 1.7e-2 at a corner of the box, about 80 times the solvers' difference there.

JAX's precision is process-wide (x64 on or off), so the script runs itself once per precision; it
prints the dtype JAX solved in.
"""
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

# This file's own name would shadow the package: import it from site-packages, not from here.
sys.path = [p for p in sys.path if os.path.abspath(p) != os.path.dirname(os.path.abspath(__file__))]

import jax  # noqa: E402

PRECISION = os.environ.get("ZR_CROSSCHECK_PRECISION", "")
jax.config.update("jax_enable_x64", PRECISION != "f32")
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import hj_reachability as hj  # noqa: E402


class Linear(hj.ControlAndDisturbanceAffineDynamics):
    """x' = A x + B u + E, u in [u_min, u_max], no disturbance."""

    def __init__(self, a, b, e, u_min, u_max, dtype):
        self.a = jnp.asarray(a, dtype)
        self.b = jnp.asarray(b, dtype).reshape(-1, 1)
        self.e = jnp.asarray(e, dtype)
        zero = hj.sets.Box(jnp.zeros(1, dtype), jnp.zeros(1, dtype))
        box = hj.sets.Box(jnp.full(1, u_min, dtype), jnp.full(1, u_max, dtype))
        super().__init__("min", "max", box, zero)

    def open_loop_dynamics(self, state, time):
        return self.a @ state + self.e

    def control_jacobian(self, state, time):
        return self.b

    def disturbance_jacobian(self, state, time):
        return jnp.zeros((self.a.shape[0], 1))


def problems():
    """(name, the model's `zonoreach brt` arguments, target centre, lo, hi, nodes, horizon).

    hj_reachability solves with the linear model `zonoreach brt` reports in its JSON (`model`),
    so both solve the same A, B, E and input box; the pendulum's is its linearisation at Table
    1's x0 = (pi/12, 0) (eq. 24, gravity at the centre of mass), with the policy's horizon
    k dt = 0.15 s.
    """
    fmt = lambda v: ",".join(repr(float(x)) for x in v)
    yield ("double integrator", ["--a", "0,1;0,0", "--b", "0,1", "--u-min=-1", "--u-max", "1"],
           [0, 0], [-1, -1], [1, 1], 101, 0.5)
    yield ("pendulum", ["--system", "pendulum", "--at=" + fmt([math.pi / 12, 0])],
           [0, 0], [-0.5, -1], [0.5, 1], 101, 0.15)
    th = math.pi / 6
    x0 = [-2.0, 0.5, th]
    lo, hi = [v - 0.5 for v in x0], [v + 0.5 for v in x0]
    yield ("linearised Dubins", ["--system", "dubins", "--at=" + fmt(x0)], x0, lo, hi, 41, 0.4)


def main(zonoreach):
    if PRECISION not in ("f64", "f32"):
        for p in ("f64", "f32"):
            env = dict(os.environ, ZR_CROSSCHECK_PRECISION=p)
            subprocess.run([sys.executable, os.path.abspath(__file__), zonoreach], env=env,
                           check=True)
        return
    dtype = np.float64 if PRECISION == "f64" else np.float32
    fmt = lambda v: ",".join(repr(float(x)) for x in v)
    for name, model_args, c, lo, hi, n, horizon in problems():
        with tempfile.TemporaryDirectory() as d:
            dump = os.path.join(d, "v.npy")
            out = subprocess.run(
                [zonoreach, "brt", *model_args, "--target=" + fmt(c), "--radius", "0.1",
                 "--lo=" + fmt(lo), "--hi=" + fmt(hi), "--nodes", str(n),
                 "--horizon", str(horizon), "--precision", PRECISION, "--repeat", "3",
                 "--dump", dump, "--json"],
                check=True, capture_output=True, text=True)
            ours = np.load(dump)
        summary = json.loads(out.stdout)
        m = summary["model"]
        grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
            hj.sets.Box(np.array(lo, dtype), np.array(hi, dtype)), (n,) * len(lo))
        target = (jnp.linalg.norm(grid.states - jnp.asarray(c, dtype), axis=-1)
                  - jnp.asarray(0.1, dtype))
        dyn = Linear(m["a"], m["b"], m["e"], m["u_min"], m["u_max"], dtype)
        # The paper's eq. (7): V <- min(V, l) after every step.
        eq7 = hj.SolverSettings.with_accuracy(
            "very_high", value_postprocessor=lambda t, v: jnp.minimum(v, target))
        # hj_reachability's own BRT: dV/dt = min(0, H).
        clamp = hj.SolverSettings.with_accuracy(
            "very_high", hamiltonian_postprocessor=hj.solver.backwards_reachable_tube)
        ref, hj_ms, got = solve_timed(eq7, dyn, grid, target, horizon)
        alt, _, _ = solve_timed(clamp, dyn, grid, target, horizon)
        near = np.linalg.norm(np.asarray(grid.states, np.float64) - np.asarray(c), axis=-1) <= 0.5
        print(f"{PRECISION} (JAX {got}) {name}, {n} nodes per axis: max |zonoreach - "
              f"hj_reachability| = {gap(ours, ref, near, lo, hi, n)}; tube nodes "
              f"{int((ours <= 0).sum())} vs {int((ref <= 0).sum())}; solve median of 3 "
              f"{summary['solve_ms']:.1f} ms vs hj_reachability {hj_ms:.1f} ms "
              f"({hj_ms / summary['solve_ms']:.1f}x)")
        print(f"    formulation gap (hj_reachability's min(0, H) tube against eq. 7's): "
              f"zonoreach {gap(ours, alt, near, lo, hi, n)}; hj_reachability's own "
              f"{gap(ref, alt, near, lo, hi, n)}")


def solve_timed(settings, dyn, grid, target, horizon):
    """The final values (as float64), the median of 3 timed solves in ms, and JAX's dtype."""
    solve = lambda: hj.step(settings, dyn, grid, 0.0, target, -horizon, progress_bar=False)
    ref = solve().block_until_ready()
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        ref = solve().block_until_ready()
        times.append(time.perf_counter() - t0)
    return np.asarray(ref, np.float64), 1e3 * statistics.median(times), ref.dtype


def gap(a, b, near, lo, hi, n):
    """max |a - b| with where it is, and the max within 0.5 of the target."""
    diff = np.abs(a - b)
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    at = ",".join(f"{lo[k] + worst[k] * (hi[k] - lo[k]) / (n - 1):.3f}" for k in range(len(lo)))
    return f"{diff.max():.2e} at x = ({at}), within 0.5 of the target {diff[near].max():.2e}"


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/release/zonoreach")
