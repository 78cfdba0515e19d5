"""Cross-check `zonoreach brt` against hj_reachability (JAX) on the issue's two problems.

Not part of the test suite (it needs JAX). Usage:

    python3 -m venv /tmp/hjvenv && /tmp/hjvenv/bin/pip install jax hj_reachability numpy
    cargo build --release -p zonoreach-controller --bin zonoreach
    /tmp/hjvenv/bin/python benches/crosscheck/hj_reachability.py target/release/zonoreach

For each problem it solves with hj_reachability ("very_high" accuracy: WENO5 + TVD-RK3, CFL
0.75, backwards_reachable_tube), times the median of 3 solves after a compile run, runs the same
problem with `zonoreach brt --dump`, and prints the node-wise differences.
"""
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)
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
    for name, a, b, e, c, lo, hi, n, horizon in problems():
        grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
            hj.sets.Box(np.array(lo, float), np.array(hi, float)), (n,) * len(lo))
        target = jnp.linalg.norm(grid.states - jnp.asarray(c, float), axis=-1) - 0.1
        dyn = Linear(a, b, e)
        solve = lambda: hj.step(settings, dyn, grid, 0.0, target, -horizon, progress_bar=False)
        ref = solve().block_until_ready()
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            ref = solve().block_until_ready()
            times.append(time.perf_counter() - t0)
        ref = np.asarray(ref)
        fmt = lambda v: ",".join(repr(float(x)) for x in v)
        with tempfile.TemporaryDirectory() as d:
            dump = os.path.join(d, "v.npy")
            out = subprocess.run(
                [zonoreach, "brt", "--a", ";".join(fmt(r) for r in a), "--b", fmt(b),
                 "--e=" + fmt(e), "--u-min=-1", "--u-max", "1", "--target=" + fmt(c),
                 "--radius", "0.1", "--lo=" + fmt(lo), "--hi=" + fmt(hi), "--nodes", str(n),
                 "--horizon", str(horizon), "--dump", dump, "--json"],
                check=True, capture_output=True, text=True)
            ours = np.load(dump)
        summary = json.loads(out.stdout)
        diff = np.abs(ours - ref)
        print(f"{name}, {n} nodes per axis: max |zonoreach - hj_reachability| = {diff.max():.2e}, "
              f"mean {diff.mean():.2e}; tube nodes {int((ours <= 0).sum())} vs {int((ref <= 0).sum())}; "
              f"solve {summary['solve_ms']:.1f} ms vs hj_reachability median {1e3 * statistics.median(times):.1f} ms")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/release/zonoreach")
