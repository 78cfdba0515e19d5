"""Cross-check `zonoreach brt` against hj_reachability (JAX) on the issue's two problems.

Not part of the test suite (it needs JAX). Usage:

    python3 -m venv /tmp/hjvenv && /tmp/hjvenv/bin/pip install jax==0.10.2 jaxlib==0.10.2 \
        hj_reachability==0.7.0 numpy==2.4.6
    cargo build --release -p zonoreach-controller --bin zonoreach
    /tmp/hjvenv/bin/python benches/crosscheck/hj_reachability.py target/release/zonoreach

For each problem and each precision (JAX float64 against `zonoreach brt --precision f64`, JAX
float32 against `--precision f32`, in one run) it solves with hj_reachability ("very_high"
accuracy: WENO5 + TVD-RK3, CFL 0.75, backwards_reachable_tube), times the median of 3 solves
after a compile run, runs the same problem with `zonoreach brt --dump`, and prints the node-wise
differences and both solve times. JAX's precision is process-wide (x64 on or off), so the script
runs itself once per precision; it prints the dtype JAX solved in.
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
    """x' = A x + B u + E, u in [-1, 1], no disturbance."""

    def __init__(self, a, b, e):
        self.a, self.b, self.e = jnp.asarray(a), jnp.asarray(b).reshape(-1, 1), jnp.asarray(e)
        zero = hj.sets.Box(jnp.zeros(1), jnp.zeros(1))
        super().__init__("min", "max", hj.sets.Box(-jnp.ones(1), jnp.ones(1)), zero)

    def open_loop_dynamics(self, state, time):
        return self.a @ state + self.e

    def control_jacobian(self, state, time):
        return self.b

    def disturbance_jacobian(self, state, time):
        return jnp.zeros((self.a.shape[0], 1))


def problems():
    yield "double integrator", [[0, 1], [0, 0]], [0, 1], [0, 0], [0, 0], [-1, -1], [1, 1], 101, 0.5
    th = math.pi / 6
    x0 = [-2.0, 0.5, th]
    a = [[0, 0, -math.sin(th)], [0, 0, math.cos(th)], [0, 0, 0]]
    e = list(np.array([math.cos(th), math.sin(th), 0.0]) - np.array(a) @ np.array(x0))
    lo, hi = [v - 0.5 for v in x0], [v + 0.5 for v in x0]
    yield "linearised Dubins", a, [0, 0, 1], e, x0, lo, hi, 41, 0.4


def main(zonoreach):
    settings = hj.SolverSettings.with_accuracy(
        "very_high", hamiltonian_postprocessor=hj.solver.backwards_reachable_tube)
    if PRECISION not in ("f64", "f32"):
        for p in ("f64", "f32"):
            env = dict(os.environ, ZR_CROSSCHECK_PRECISION=p)
            subprocess.run([sys.executable, os.path.abspath(__file__), zonoreach], env=env,
                           check=True)
        return
    dtype = np.float64 if PRECISION == "f64" else np.float32
    for precision in (PRECISION,):
        for name, a, b, e, c, lo, hi, n, horizon in problems():
            grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
                hj.sets.Box(np.array(lo, dtype), np.array(hi, dtype)), (n,) * len(lo))
            target = (jnp.linalg.norm(grid.states - jnp.asarray(c, dtype), axis=-1)
                      - jnp.asarray(0.1, dtype))
            dyn = Linear(np.array(a, dtype), np.array(b, dtype), np.array(e, dtype))
            solve = lambda: hj.step(settings, dyn, grid, 0.0, target, -horizon,
                                    progress_bar=False)
            ref = solve().block_until_ready()
            times = []
            for _ in range(3):
                t0 = time.perf_counter()
                ref = solve().block_until_ready()
                times.append(time.perf_counter() - t0)
            got = ref.dtype
            ref = np.asarray(ref, np.float64)
            fmt = lambda v: ",".join(repr(float(x)) for x in v)
            with tempfile.TemporaryDirectory() as d:
                dump = os.path.join(d, "v.npy")
                out = subprocess.run(
                    [zonoreach, "brt", "--a", ";".join(fmt(r) for r in a), "--b", fmt(b),
                     "--e=" + fmt(e), "--u-min=-1", "--u-max", "1", "--target=" + fmt(c),
                     "--radius", "0.1", "--lo=" + fmt(lo), "--hi=" + fmt(hi), "--nodes", str(n),
                     "--horizon", str(horizon), "--precision", precision, "--dump", dump,
                     "--json"],
                    check=True, capture_output=True, text=True)
                ours = np.load(dump)
            summary = json.loads(out.stdout)
            diff = np.abs(ours - ref)
            hj_ms = 1e3 * statistics.median(times)
            print(f"{precision} (JAX {got}) {name}, {n} nodes per axis: max |zonoreach - "
                  f"hj_reachability| = {diff.max():.2e}, mean {diff.mean():.2e}; tube nodes "
                  f"{int((ours <= 0).sum())} vs {int((ref <= 0).sum())}; solve "
                  f"{summary['solve_ms']:.1f} ms vs hj_reachability median {hj_ms:.1f} ms "
                  f"({hj_ms / summary['solve_ms']:.1f}x)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/release/zonoreach")
