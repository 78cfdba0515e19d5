#!/usr/bin/env python3
"""zonoreach_plant: a ZonoReach plant in Python over iceoryx2 (shared/IPC-CONTRACT.md).

    python zonoreach_plant.py <scenario> --run-id ID [--mode lockstep|realtime]
        [--set KEY=VALUE]... [--timeout-ms 2000] [--startup-timeout-ms 30000]
        [--max-missed 10] [--safe-u 0] [--contract 2|1] [--verbose]

The same plant as the Rust `plant-sim` binary: it publishes the plant state on
`zonoreach/<ID>/state`, receives commands on `zonoreach/<ID>/command`, and integrates the true
nonlinear dynamics with classic RK4 under zero-order hold, in exactly the floating-point order
of operations of the Rust code (controller/core/src/integrate.rs, controller/core/src/model.rs), so a
lockstep run gives the controller the same trajectory, bit for bit, as `zonoreach simulate`.

Contract version 2 (the default) adds the run-description handshake on
`zonoreach/<ID>/plant-description` and `zonoreach/<ID>/controller-description`; `--contract 1`
behaves as a contract-version-1 plant (a test tool).

Python 3.11 standard library plus the `iceoryx2` package (0.10.0) only. Exit status 0 on a
normal end (the controller's `finish`, or the time limit in realtime), 2 on any failure, with a
`zonoreach_plant: error: ...` line on stderr.
"""

from __future__ import annotations

import ctypes
import gc
import math
import os
import re
import signal
import sys
import time
import tomllib

PROG = "zonoreach_plant"

# --------------------------------------------------------------------------------------------
# The contract: constants and message layouts (shared/contract/src/ipc/wire.rs, shared/IPC-CONTRACT.md).
# --------------------------------------------------------------------------------------------

MAGIC = 0x4843525A  # b"ZRCH" little-endian
MAX_STATE_DIM = 4

FLAG_SAFE_COMMAND = 1
FLAG_END = 2

KIND_APPLY = 0
KIND_FINISH = 1
KIND_HOLD = 2

ROLE_PLANT = 1
ROLE_CONTROLLER = 2

MODE_IDS = {"lockstep": 1, "realtime": 2}

STARTUP_TIMEOUT_MS = 30_000
MAX_TIMEOUT_MS = 86_400_000

# Run limits of ScenarioConfig::validate (shared/contract/src/scenario/validate.rs).
MAX_RUN_STEPS = 1_000_000
MAX_DT = 60.0
MAX_STATE_ABS = 1e6
MAX_PARAMETER = 1e6
MAX_RATE_DT = 1.0

# The queue of the description subscriber (zonoreach_transport::endpoint::PEER_QUEUE), and the largest queue of a
# subscriber, which contract version 2 raised for recorders and the plant's command subscriber
# (zonoreach_transport::endpoint::RECORDER_QUEUE; contract version 1 used iceoryx2's default, 2).
PEER_QUEUE = 2
RECORDER_QUEUE = 64

# The settings of every service of the contract (zonoreach_transport::endpoint::SERVICE_SETTINGS), in the order
# in which they are compared after opening (contract version 2; version 1's
# subscriber_max_buffer_size is 2).
SERVICE_SETTINGS = (
    ("history_size", 0),
    ("subscriber_max_buffer_size", RECORDER_QUEUE),
    ("safe_overflow", True),
    ("subscriber_max_borrowed_samples", 2),
    ("max_publishers", 2),
    ("max_subscribers", 8),
    ("max_nodes", 20),
)

# Rejection reasons, in the order of ipc::Rejection::ALL: (key, name).
REJECTIONS = (
    ("magic", "wrong magic"),
    ("version", "wrong contract version"),
    ("system", "wrong system id"),
    ("sequence", "out-of-order, repeated or (lockstep) skipped sequence number"),
    ("value", "non-finite or malformed value"),
    ("time", "sim_time_ns not seq * round(dt * 1e9)"),
    ("reserved", "nonzero padding or reserved field, or an unknown flag"),
)

U64_MAX = (1 << 64) - 1


class Header(ctypes.Structure):
    """The header of every message (24 bytes)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("version", ctypes.c_uint16),
        ("system", ctypes.c_uint16),
        ("seq", ctypes.c_uint64),
        ("sim_time_ns", ctypes.c_uint64),
    ]

    @classmethod
    def type_name(cls) -> str:
        return "zonoreach.Header.v1"


class PlantState(ctypes.Structure):
    """Plant state k (64 bytes)."""

    _fields_ = [
        ("header", Header),
        ("dim", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("x", ctypes.c_double * MAX_STATE_DIM),
    ]

    # iceoryx2's Python binding takes the payload's type name from this method
    # (iceoryx2.type_name.get_type_name); without it the name would be "PlantState".
    @classmethod
    def type_name(cls) -> str:
        return "zonoreach.PlantState.v1"


class Command(ctypes.Structure):
    """Command answering state k (40 bytes)."""

    _fields_ = [
        ("header", Header),
        ("kind", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("u", ctypes.c_double),
    ]

    @classmethod
    def type_name(cls) -> str:
        return "zonoreach.Command.v1"


class RunDescription(ctypes.Structure):
    """What a side is about to run (144 bytes, contract version 2)."""

    _fields_ = [
        ("header", Header),
        ("role", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("dim", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("dt_ns", ctypes.c_uint64),
        ("dt", ctypes.c_double),
        ("u_min", ctypes.c_double),
        ("u_max", ctypes.c_double),
        ("params", ctypes.c_double * 5),
        ("x0", ctypes.c_double * MAX_STATE_DIM),
    ]

    @classmethod
    def type_name(cls) -> str:
        return "zonoreach.RunDescription.v2"


def _check_layouts() -> None:
    checks = [
        (ctypes.sizeof(Header), 24),
        (Header.seq.offset, 8),
        (Header.sim_time_ns.offset, 16),
        (ctypes.sizeof(PlantState), 64),
        (PlantState.dim.offset, 24),
        (PlantState.x.offset, 32),
        (ctypes.sizeof(Command), 40),
        (Command.kind.offset, 24),
        (Command.u.offset, 32),
        (ctypes.sizeof(RunDescription), 144),
        (RunDescription.role.offset, 24),
        (RunDescription.mode.offset, 28),
        (RunDescription.dim.offset, 32),
        (RunDescription.reserved.offset, 36),
        (RunDescription.dt_ns.offset, 40),
        (RunDescription.dt.offset, 48),
        (RunDescription.u_min.offset, 56),
        (RunDescription.u_max.offset, 64),
        (RunDescription.params.offset, 72),
        (RunDescription.x0.offset, 112),
    ]
    for t in (PlantState, Command, RunDescription):
        checks.append((ctypes.alignment(t), 8))
    for got, want in checks:
        if got != want:
            raise AssertionError(f"message layout: {got} != {want}")


_check_layouts()


class PlantError(Exception):
    """A failure that ends the run with `zonoreach_plant: error: <message>`."""


def dt_ns_of(dt: float) -> int:
    """`(dt * 1e9).round() as u64` (`ipc::dt_ns`): f64::round rounds half away from zero, and
    `as u64` saturates (NaN and negatives to 0)."""
    v = dt * 1e9
    if math.isnan(v) or v <= 0.0:
        return 0
    if math.isinf(v):
        return U64_MAX
    r = math.floor(v)
    if v - r >= 0.5:  # exact: v and floor(v) are within a factor of two (or floor(v) is 0)
        r += 1
    return min(int(r), U64_MAX)


def sim_time_ns(seq: int, dt_ns: int) -> int | None:
    """seq * dt_ns in integers; None past u64 (`ipc::sim_time_ns`)."""
    v = seq * dt_ns
    return v if v <= U64_MAX else None


def rust_repr(v) -> str:
    """A value as Rust's `{:?}` prints it: integers as they are, floats in the shortest form
    that reads back exactly, with Rust's exponent spelling (1e-7, 1e16; Python writes 1e-07,
    1e+16)."""
    if isinstance(v, float):
        r = repr(v)
        if "e" in r:
            mantissa, exp = r.split("e")
            return f"{mantissa}e{int(exp)}"
        return r
    return str(v)


def f64_bits(v: float) -> int:
    return int.from_bytes(ctypes.c_double(v), "little")


# --------------------------------------------------------------------------------------------
# Scenarios (ScenarioConfig::preset) and --set overrides.
# --------------------------------------------------------------------------------------------

PI = math.pi
TAU = 2.0 * math.pi  # == core::f64::consts::TAU exactly
# core::f64::consts::FRAC_PI_6 is the correctly rounded pi/6, one ulp above math.pi / 6.
FRAC_PI_6 = float.fromhex("0x1.0c152382d7366p-1")

SYSTEMS = {
    # name: (system id, state dimension)
    "double-integrator": (1, 2),
    "pendulum": (2, 2),
    "pendulum-as-printed": (3, 2),
    "dubins": (4, 3),
    "quad-integrator": (5, 4),
}


def preset(scenario: str) -> dict:
    def model(u_max: float) -> dict:
        return {
            "u_max": u_max,
            "mass": 1.0,
            "length": 1.0,
            "damping": 0.05,
            "gravity": 9.81,
            "speed": 1.0,
        }

    if scenario == "double-integrator":
        return {
            "x0": [0.5, 0.25],
            "target": [0.0, 0.0],
            "target_radius": 0.1,
            "dt": 0.01,
            "time_limit": 10.0,
            "model": model(1.0),
        }
    if scenario in ("pendulum", "pendulum-as-printed"):
        return {
            "x0": [PI / 12.0, 0.0],
            "target": [0.0, 0.0],
            "target_radius": 0.05,
            "dt": 0.01,
            "time_limit": 10.0,
            "model": model(2.0),
        }
    if scenario == "dubins":
        return {
            "x0": [-2.0, 0.5, FRAC_PI_6],
            "target": [0.0, 0.0, 0.0],
            "target_radius": 0.5,
            "dt": 0.01,
            "time_limit": 20.0,
            "model": model(1.0),
        }
    if scenario == "quad-integrator":
        return {
            "x0": [1.0, 0.0, 0.0, 0.0],
            "target": [0.0, 0.0, 0.0, 0.0],
            "target_radius": 0.1,
            "dt": 0.04,
            "time_limit": 20.0,
            "model": model(1.0),
        }
    raise PlantError(
        f"scenario: unknown scenario '{scenario}'; use double-integrator, pendulum, "
        "pendulum-as-printed, dubins or quad-integrator"
    )


SCALAR_KEYS = (
    "dt",
    "time_limit",
    "target_radius",
    "model.u_max",
    "model.mass",
    "model.length",
    "model.damping",
    "model.gravity",
    "model.speed",
)
VECTOR_KEYS = ("x0", "target")


def _number(key: str, v: object) -> float:
    # TOML integers are accepted for floats (serde's f64 takes them), booleans are not.
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlantError(f"{key}: expected a number, got {v!r}")
    if isinstance(v, int):
        if not -(1 << 63) <= v < (1 << 63):
            raise PlantError(f"{key}: the integer {v} is out of range")
        return float(v)
    return v


def parse_value(key: str, text: str) -> object:
    """A TOML value (as `--set` takes it in Rust: `v = <text>`)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, KeyError) as e:
        try:
            if math.isinf(float(text)):
                raise PlantError(
                    f"{key}: cannot read the value '{text}': {text} is out of the range of a "
                    "64-bit float (about 1.8e308); give a finite number"
                ) from None
        except ValueError:
            pass
        if text and all(c.isascii() and (c.isalnum() or c in "-_") for c in text):
            return text  # a bare word: a string (refused below for these keys)
        raise PlantError(f"{key}: cannot read the value '{text}': {e}") from None


def apply_set(cfg: dict, item: str) -> None:
    if "=" not in item:
        raise PlantError(f"{item}: an override is key=value, e.g. dt=0.02")
    key, text = item.split("=", 1)
    key, text = key.strip(), text.strip()
    value = parse_value(key, text)
    if key in SCALAR_KEYS:
        v = _number(key, value)
        if key.startswith("model."):
            cfg["model"][key[len("model.") :]] = v
        else:
            cfg[key] = v
    elif key in VECTOR_KEYS:
        if not isinstance(value, list):
            raise PlantError(f"{key}: expected an array of numbers, e.g. {key}=[0.5,0.25]")
        cfg[key] = [_number(key, v) for v in value]
    elif key.startswith("zonoreach."):
        raise PlantError(
            f"{key}: a policy setting; the plant does not use it (give it to the controller "
            "only)"
        )
    else:
        raise PlantError(
            f"{key}: unknown key; the plant takes {', '.join(VECTOR_KEYS + SCALAR_KEYS)}"
        )


class Scenario:
    """A validated scenario: what the plant integrates (ScenarioConfig::load + validate)."""

    def __init__(self, name: str, sets: list[str]):
        cfg = preset(name)
        for item in sets:
            apply_set(cfg, item)
        self.name = name
        self.system, self.dim = SYSTEMS[name]
        self.x0 = cfg["x0"]
        self.dt = cfg["dt"]
        self.time_limit = cfg["time_limit"]
        m = cfg["model"]
        self.u_max = m["u_max"]
        self.mass = m["mass"]
        self.length = m["length"]
        self.damping = m["damping"]
        self.gravity = m["gravity"]
        self.speed = m["speed"]
        self._validate(cfg)
        self.dynamics = self._model()
        rate = self.dynamics.fastest_rate()
        if rate * self.dt > MAX_RATE_DT:
            raise PlantError(
                f"dt: {self.dt} s is too long for this {name}: its fastest rate (from its "
                f"[model] parameters) is {rate:.4e} 1/s, and dt times it must be at most "
                f"{MAX_RATE_DT} (the plant integrates one RK4 step per dt); use dt <= "
                f"{MAX_RATE_DT / rate:.3e} s"
            )

    def _validate(self, cfg: dict) -> None:
        n = self.dim
        for key in VECTOR_KEYS:
            v = cfg[key]
            if len(v) != n:
                raise PlantError(f"{key}: has {len(v)} entries; the {self.name} state has {n}")
            if any(not math.isfinite(x) for x in v):
                raise PlantError(f"{key}: must be finite")
            big = [x for x in v if abs(x) > MAX_STATE_ABS]
            if big:
                raise PlantError(
                    f"{key}: entry {big[0]:e} is larger than {MAX_STATE_ABS:e} in magnitude"
                )

        def pos(key: str, v: float) -> None:
            if not (math.isfinite(v) and v > 0.0):
                raise PlantError(f"{key}: {v} must be a finite number > 0")

        pos("target_radius", cfg["target_radius"])
        if cfg["target_radius"] > MAX_STATE_ABS:
            raise PlantError(
                f"target_radius: {cfg['target_radius']:e} is larger than {MAX_STATE_ABS:e}"
            )
        pos("dt", self.dt)
        pos("time_limit", self.time_limit)
        if self.dt > MAX_DT:
            raise PlantError(
                f"dt: {self.dt:e} s is longer than the longest sampling period, {MAX_DT} s"
            )
        steps = self.time_limit / self.dt
        if steps > MAX_RUN_STEPS:
            raise PlantError(
                f"time_limit: time_limit / dt = {self.time_limit} / {self.dt} = {steps:.3e} "
                f"steps; a run has at most {MAX_RUN_STEPS} (raise dt or lower time_limit)"
            )
        pos("model.u_max", self.u_max)
        for key in ("u_max", "mass", "length", "damping", "gravity", "speed"):
            v = cfg["model"][key]
            if abs(v) > MAX_PARAMETER:
                raise PlantError(
                    f"model.{key}: {v:e} is larger than {MAX_PARAMETER:e} in magnitude"
                )

    def _model(self):
        if self.name == "double-integrator":
            return DoubleIntegrator(self.u_max)
        if self.name == "quad-integrator":
            return ChainOfIntegrators4(self.u_max)
        if self.name == "dubins":
            return DubinsCar(self.speed, self.u_max)
        return Pendulum(
            self.mass,
            self.length,
            self.damping,
            self.gravity,
            self.u_max,
            1.0 if self.name == "pendulum-as-printed" else 0.5,
        )

    def params(self) -> list[float]:
        """The description's params: mass, length, damping, gravity, speed (unused: +0.0)."""
        if self.name in ("pendulum", "pendulum-as-printed"):
            return [self.mass, self.length, self.damping, self.gravity, 0.0]
        if self.name == "dubins":
            return [0.0, 0.0, 0.0, 0.0, self.speed]
        return [0.0, 0.0, 0.0, 0.0, 0.0]


# --------------------------------------------------------------------------------------------
# Dynamics (controller/core/src/model.rs) and the plant (plant-sim/src/lib.rs). Every
# expression keeps the Rust order of operations; glam's vector operations are per component.
# --------------------------------------------------------------------------------------------


def _sin(v: float) -> float:
    # Rust's sin of an infinity is NaN; Python's raises.
    return math.sin(v) if math.isfinite(v) else math.nan


def _cos(v: float) -> float:
    return math.cos(v) if math.isfinite(v) else math.nan


def wrap_angle(theta: float) -> float:
    """To [-pi, pi): `(theta + PI).rem_euclid(TAU) - PI`, then `if w >= PI { w -= TAU }`.

    Rust's f64 `%` is C fmod (math.fmod), and `a.rem_euclid(b)` is
    `let r = a % b; if r < 0.0 { r + b.abs() } else { r }`.
    """
    a = theta + PI
    if not math.isfinite(a):
        return math.nan  # inf % TAU is NaN in Rust; math.fmod raises
    r = math.fmod(a, TAU)
    if r < 0.0:
        r = r + abs(TAU)
    w = r - PI
    if w >= PI:
        w -= TAU
    return w


def _check_positive(what: str, v: float) -> float:
    if not math.isfinite(v):
        raise PlantError(f"model: {what} is not finite (NaN or infinite); give a finite number")
    if v <= 0.0:
        raise PlantError(f"model: {what} = {v} must be strictly positive")
    return v


def _check_nonnegative(what: str, v: float) -> float:
    if not math.isfinite(v):
        raise PlantError(f"model: {what} is not finite (NaN or infinite); give a finite number")
    if v < 0.0:
        raise PlantError(f"model: {what} = {v} must be zero or positive")
    return v


class DoubleIntegrator:
    """Eq. (22): x1' = x2, x2' = u."""

    angle_axes: tuple[int, ...] = ()

    def __init__(self, u_max: float):
        self.u_max = _check_positive("double integrator u_max", u_max)
        self.lo, self.hi = -u_max, u_max

    def f(self, x: list[float], u: float) -> list[float]:
        return [x[1], u]

    def fastest_rate(self) -> float:
        return 0.0


class ChainOfIntegrators4:
    """x1' = x2, x2' = x3, x3' = x4, x4' = u."""

    angle_axes: tuple[int, ...] = ()

    def __init__(self, u_max: float):
        self.u_max = _check_positive("chain of integrators u_max", u_max)
        self.lo, self.hi = -u_max, u_max

    def f(self, x: list[float], u: float) -> list[float]:
        return [x[1], x[2], x[3], u]

    def fastest_rate(self) -> float:
        return 0.0


class Pendulum:
    """Eq. (24): theta'' = (T - b omega + m g l_g sin(theta)) / (m l^2 / 3)."""

    angle_axes = (0,)

    def __init__(self, mass, length, damping, gravity, torque_max, lever_fraction):
        _check_positive("pendulum mass", mass)
        _check_positive("pendulum length", length)
        _check_nonnegative("pendulum damping", damping)
        _check_nonnegative("pendulum gravity", gravity)
        _check_positive("pendulum torque_max", torque_max)
        self.mass, self.length, self.damping, self.gravity = mass, length, damping, gravity
        self.lo, self.hi = -torque_max, torque_max
        # Pendulum::gravity_torque and Pendulum::inertia, in their order of operations.
        self.gravity_torque = self.mass * self.gravity * self.length * lever_fraction
        self.inertia = self.mass * self.length * self.length / 3.0

    def f(self, x: list[float], u: float) -> list[float]:
        acc = (u - self.damping * x[1] + self.gravity_torque * _sin(x[0])) / self.inertia
        return [x[1], acc]

    def fastest_rate(self) -> float:
        a = self.gravity_torque / self.inertia
        c = self.damping / self.inertia
        return 0.5 * (c + math.sqrt(c * c + 4.0 * a))


class DubinsCar:
    """Eq. (25): x' = V cos(theta), y' = V sin(theta), theta' = u."""

    angle_axes = (2,)

    def __init__(self, speed: float, turn_rate_max: float):
        _check_positive("Dubins speed", speed)
        _check_positive("Dubins turn_rate_max", turn_rate_max)
        self.speed = speed
        self.lo, self.hi = -turn_rate_max, turn_rate_max

    def f(self, x: list[float], u: float) -> list[float]:
        s, c = _sin(x[2]), _cos(x[2])  # f64::sin_cos is (sin, cos)
        return [self.speed * c, self.speed * s, u]

    def fastest_rate(self) -> float:
        return 0.0


def rk4_step(d, x: list[float], u: float, dt: float) -> list[float]:
    """`controller/core/src/integrate.rs`, rk4_step, per component."""
    h = 0.5 * dt
    k1 = d.f(x, u)
    k2 = d.f([a + b * h for a, b in zip(x, k1)], u)
    k3 = d.f([a + b * h for a, b in zip(x, k2)], u)
    k4 = d.f([a + b * dt for a, b in zip(x, k3)], u)
    s = dt / 6.0
    return [
        xi + (a + b * 2.0 + c * 2.0 + e) * s for xi, a, b, c, e in zip(x, k1, k2, k3, k4)
    ]


class Plant:
    """The true plant: the state, wrapped after every step, and the steps taken."""

    def __init__(self, dynamics, x0: list[float], dt: float):
        if not (math.isfinite(dt) and dt > 0.0):
            raise PlantError(f"plant time step dt = {dt} must be finite and > 0")
        if not all(math.isfinite(v) for v in x0):
            raise PlantError("integration produced a non-finite state")
        self.d = dynamics
        self.dt = dt
        self.state = self._wrap(list(x0))
        self.steps = 0

    def _wrap(self, x: list[float]) -> list[float]:
        for i in self.d.angle_axes:
            x[i] = wrap_angle(x[i])
        return x

    def step(self, u: float) -> None:
        if not math.isfinite(u):
            raise PlantError("the command is not finite; the plant holds its state")
        lo, hi = self.d.lo, self.d.hi
        # f64::clamp: `if self < min { min } else if self > max { max } else { self }`.
        if u < lo:
            u = lo
        elif u > hi:
            u = hi
        x = self._wrap(rk4_step(self.d, self.state, u, self.dt))
        if not all(math.isfinite(v) for v in x):
            raise PlantError("integration produced a non-finite state")
        self.state = x
        self.steps += 1


# --------------------------------------------------------------------------------------------
# Command-line options (as `plant-sim` parses them).
# --------------------------------------------------------------------------------------------

USAGE = (
    "usage: zonoreach_plant.py <scenario> --run-id ID [--mode lockstep|realtime] "
    "[--set KEY=VALUE]... [--timeout-ms MS] [--startup-timeout-ms MS] [--max-missed N] "
    "[--safe-u U] [--contract 2|1] [--verbose]"
)

RUN_ID_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


class Args:
    def __init__(self) -> None:
        self.scenario = ""
        self.run_id = ""
        self.mode = "lockstep"
        self.sets: list[str] = []
        self.timeout_ms = 2000
        self.startup_timeout_ms = STARTUP_TIMEOUT_MS
        self.max_missed = 10
        self.safe_u = 0.0
        self.contract = 2
        self.verbose = False


def parse_timeout_ms(flag: str, v: str) -> int:
    if not re.fullmatch(r"\+?[0-9]+", v):
        raise PlantError(f"{flag} {v} is not a number of milliseconds")
    ms = int(v)
    if ms > MAX_TIMEOUT_MS:
        raise PlantError(
            f"{flag} {v} is more than a day ({MAX_TIMEOUT_MS} ms); give at most that"
        )
    return ms


def parse_args(argv: list[str]) -> Args:
    a = Args()
    seen: set[str] = set()
    it = iter(argv)
    for arg in it:
        if arg in ("-h", "--help"):
            print(__doc__.strip())
            sys.exit(0)
        if arg.startswith("--") and arg != "--set":
            if arg in seen:
                raise PlantError(f"{arg} is given twice; give it once")
            seen.add(arg)

        def val(name: str) -> str:
            v = next(it, None)
            if v is None:
                raise PlantError(f"{name} needs a value")
            return v

        if arg == "--run-id":
            a.run_id = val(arg)
        elif arg == "--set":
            a.sets.append(val(arg))
        elif arg == "--mode":
            v = val(arg)
            if v not in MODE_IDS:
                raise PlantError(f"--mode {v}: choose lockstep or realtime")
            a.mode = v
        elif arg == "--timeout-ms":
            a.timeout_ms = parse_timeout_ms(arg, val(arg))
        elif arg == "--startup-timeout-ms":
            a.startup_timeout_ms = parse_timeout_ms(arg, val(arg))
        elif arg == "--max-missed":
            v = val(arg)
            if not re.fullmatch(r"\+?[0-9]+", v) or not 1 <= int(v) <= 0xFFFF_FFFF:
                raise PlantError(f"--max-missed {v}: give a whole number >= 1")
            a.max_missed = int(v)
        elif arg == "--safe-u":
            v = val(arg)
            try:
                u = float(v)
            except ValueError:
                u = math.nan
            if not math.isfinite(u):
                raise PlantError(f"--safe-u {v}: give a finite number")
            a.safe_u = u
        elif arg == "--contract":
            v = val(arg)
            if v not in ("1", "2"):
                raise PlantError(f"--contract {v}: give 2 (the current contract) or 1")
            a.contract = int(v)
        elif arg == "--verbose":
            a.verbose = True
        elif arg.startswith("--"):
            raise PlantError(f"unknown option {arg}; {USAGE}")
        else:
            a.scenario = arg
    if not a.scenario or not a.run_id:
        raise PlantError(USAGE)
    if not RUN_ID_RE.match(a.run_id):
        raise PlantError(f"run id '{a.run_id}' must be 1-64 characters of A-Z a-z 0-9 - _")
    return a


# --------------------------------------------------------------------------------------------
# Signals: SIGINT, SIGTERM and SIGHUP set a flag that every wait checks.
# --------------------------------------------------------------------------------------------

_terminated: list[int] = []


def _on_signal(signum, _frame) -> None:
    _terminated.append(signum)


def install_signal_handlers() -> None:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _on_signal)


def terminated() -> bool:
    return bool(_terminated)


def signal_name() -> str:
    return f"terminated by a signal ({signal.Signals(_terminated[0]).name})"


def die_with_parent() -> None:
    """prctl(PR_SET_PDEATHSIG, SIGTERM), as plant-sim does: the run ends with its launcher."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def sleep_ns(ns: int) -> None:
    """Sleeps up to `ns` nanoseconds, in slices of at most 20 ms so that a termination
    request is seen promptly."""
    end = time.monotonic_ns() + ns
    while not terminated():
        left = end - time.monotonic_ns()
        if left <= 0:
            return
        time.sleep(min(left, 20_000_000) / 1e9)


MS = 1_000_000  # ns
US = 1_000


# --------------------------------------------------------------------------------------------
# iceoryx2 (shared/transport/src/endpoint.rs).
# --------------------------------------------------------------------------------------------


def import_iceoryx2():
    try:
        import iceoryx2  # noqa: PLC0415
    except ImportError as e:
        raise PlantError(
            f"cannot import the iceoryx2 Python package ({e}); install it with "
            "`pip install -r requirements.txt` (iceoryx2==0.10.0)"
        ) from None
    return iceoryx2


class Domain:
    """The run's iceoryx2 domain: the default config with the prefix `zr_<ID>_`."""

    ALIVE, DEAD, ABSENT = "alive", "dead", "absent"

    def __init__(self, iox2, run_id: str):
        self.iox2 = iox2
        self.prefix = f"zr_{run_id}_"
        # A copy of the process-wide config (a config file if one exists, else the defaults).
        cfg = iox2.config.global_config()
        try:
            cfg.global_cfg.prefix = iox2.FileName.new(self.prefix)
        except Exception as e:  # noqa: BLE001 - the binding's own error types
            raise PlantError(f"iceoryx2 prefix {self.prefix}: {e}") from None
        self.cfg = cfg

    def _list(self):
        iox2 = self.iox2
        try:
            return iox2.Node.list(iox2.ServiceType.Ipc, self.cfg)
        except iox2.NodeListFailure as e:
            raise PlantError(f"cannot list the iceoryx2 nodes of the run: {e}") from None

    def peer(self, name: str) -> str:
        """The state of the node called `name` (the first alive one, else a dead one)."""
        NS = self.iox2.NodeState
        found = self.ABSENT
        for st in self._list():
            if isinstance(st, NS.Alive):
                kind = self.ALIVE
            elif isinstance(st, NS.Dead):
                kind = self.DEAD
            else:
                continue
            details = st[0].details
            if details is not None and details.name.as_str() == name:
                found = kind
                if kind == self.ALIVE:
                    return kind
        return found

    def alive_nodes(self) -> int:
        NS = self.iox2.NodeState
        try:
            return sum(1 for st in self._list() if isinstance(st, NS.Alive))
        except PlantError:
            return 1  # unknown: assume someone is there, remove nothing

    def cleanup_dead_nodes(self) -> int:
        NS = self.iox2.NodeState
        cleaned = 0
        try:
            states = self._list()
        except PlantError:
            return 0
        for st in states:
            if isinstance(st, NS.Dead):
                try:
                    st[0].try_remove_stale_resources()
                    cleaned += 1
                except self.iox2.NodeCleanupFailure:
                    pass
        del states
        return cleaned

    def leftover_files(self) -> list[str]:
        """Files of the run in /dev/shm and under iceoryx2's root directory (/tmp/iceoryx2)."""
        out: list[str] = []
        root = self.cfg.global_cfg.root_path.to_string()

        def collect(d: str, depth: int) -> None:
            try:
                entries = list(os.scandir(d))
            except OSError:
                return
            for e in entries:
                if e.name.startswith(self.prefix):
                    out.append(e.path)
                elif depth < 4 and d != "/dev/shm" and e.is_dir(follow_symlinks=False):
                    collect(e.path, depth + 1)

        collect("/dev/shm", 0)
        collect(root, 0)
        return out

    def release(self) -> list[str]:
        """Called after this process dropped its node (`endpoint::release_domain`): cleans up
        dead nodes of the run and, if no node of the run is left, removes the run's remaining
        files (iceoryx2's persistent node counter `<prefix>…node….global_mgmt` in /dev/shm,
        which iceoryx2 keeps and which the Python binding offers no call to remove). Only files
        whose names start with the run's prefix are touched. Returns what could not be removed.
        """
        self.cleanup_dead_nodes()
        if self.alive_nodes() > 0:
            return []
        try:
            if self._list():
                return []  # an inaccessible or undefined node: leave its files alone
        except PlantError:
            return []
        left = []
        for path in self.leftover_files():
            try:
                if os.path.isdir(path) and not os.path.islink(path):
                    os.rmdir(path)
                else:
                    os.unlink(path)
            except FileNotFoundError:
                pass
            except OSError:
                left.append(path)
        return left


def type_detail_numbers(td) -> tuple[str, int, int]:
    """(type name, size, alignment) of an iceoryx2 TypeDetail, which has no getters in the
    Python binding: read from its text form
    `TypeDetail { variant: FixedSize, type_name: StaticString<256> { len: 23, data: "..." },
    size: 64, alignment: 8 }`."""
    s = str(td)
    m = re.search(r'data: "(.*)" \}, size: (\d+), alignment: (\d+)', s)
    if not m:
        raise PlantError(f"cannot read the iceoryx2 type details {s}")
    return m.group(1), int(m.group(2)), int(m.group(3))


class Rig:
    """This process's node, services and ports; `close` drops them all."""

    def __init__(self, iox2, domain: Domain, args: Args):
        self.iox2 = iox2
        self.domain = domain
        self.args = args
        self.run_id = args.run_id
        self.controller_name = f"controller-{args.run_id}"
        self.node = None
        self.services: dict[str, object] = {}
        self.ports: list[object] = []
        self.state_pub = None
        self.command_sub = None
        self.plant_desc_pub = None
        self.controller_desc_sub = None

    def open(self) -> None:
        iox2, domain = self.iox2, self.domain
        domain.cleanup_dead_nodes()
        name = f"plant-{self.run_id}"
        if domain.peer(name) == Domain.ALIVE:
            raise PlantError(
                f"run id '{self.run_id}' is in use: a live plant of that run exists on this "
                "host; choose another --run-id or stop the other rig"
            )
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(name))
                .config(domain.cfg)
                # Python's own handlers (install_signal_handlers) take SIGINT/SIGTERM/SIGHUP.
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # noqa: BLE001
            raise PlantError(f"cannot create the iceoryx2 node: {e!r}") from None
        base = f"zonoreach/{self.run_id}"
        self.open_service("state", f"{base}/state", PlantState)
        self.open_service("command", f"{base}/command", Command)
        if self.args.contract >= 2:
            self.open_service("plant-description", f"{base}/plant-description", RunDescription)
            self.open_service(
                "controller-description", f"{base}/controller-description", RunDescription
            )
        try:
            self.state_pub = self._port(self.services["state"].publisher_builder().create())
            self.command_sub = self._port(
                # Commands are drained at every wait: a deep queue loses none.
                self.services["command"]
                .subscriber_builder()
                .buffer_size(RECORDER_QUEUE if self.args.contract >= 2 else 2)
                .create()
            )
            if self.args.contract >= 2:
                self.plant_desc_pub = self._port(
                    self.services["plant-description"].publisher_builder().create()
                )
                self.controller_desc_sub = self._port(
                    self.services["controller-description"]
                    .subscriber_builder()
                    .buffer_size(PEER_QUEUE)
                    .create()
                )
        except Exception as e:  # noqa: BLE001
            raise PlantError(f"cannot create an iceoryx2 port: {e!r}") from None

    def _port(self, p):
        self.ports.append(p)
        return p

    def open_service(self, key: str, name: str, payload) -> None:
        iox2 = self.iox2
        try:
            sn = iox2.ServiceName.new(name)
        except Exception as e:  # noqa: BLE001
            raise PlantError(f"service name {name}: {e}") from None
        settings = [
            (f, 2 if f == "subscriber_max_buffer_size" and self.args.contract == 1 else v)
            for f, v in SERVICE_SETTINGS
        ]
        s = dict(settings)
        try:
            svc = (
                self.node.service_builder(sn)
                .publish_subscribe(payload)
                .history_size(s["history_size"])
                .subscriber_max_buffer_size(s["subscriber_max_buffer_size"])
                .enable_safe_overflow(s["safe_overflow"])
                .subscriber_max_borrowed_samples(s["subscriber_max_borrowed_samples"])
                .max_publishers(s["max_publishers"])
                .max_subscribers(s["max_subscribers"])
                .max_nodes(s["max_nodes"])
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            raise PlantError(
                f"cannot open service {name}: {e!r}; if it exists with another message type, "
                f"the peer speaks another contract version (this is {payload.type_name()}, "
                f"contract version {self.args.contract})"
            ) from None
        self.services[key] = svc
        sc = svc.static_config
        got = {
            "history_size": sc.history_size,
            "subscriber_max_buffer_size": sc.subscriber_max_buffer_size,
            "safe_overflow": sc.has_safe_overflow,
            "subscriber_max_borrowed_samples": sc.subscriber_max_borrowed_samples,
            "max_publishers": sc.max_publishers,
            "max_subscribers": sc.max_subscribers,
            "max_nodes": sc.max_nodes,
        }
        for field, want in settings:
            if got[field] != want:
                g = str(got[field]).lower() if isinstance(want, bool) else got[field]
                w = str(want).lower() if isinstance(want, bool) else want
                raise PlantError(
                    f"service {name} was created with {field} = {g}; the contract's is {w} "
                    '(shared/IPC-CONTRACT.md, "Services"): set every service setting as the '
                    "contract lists it, remove the run's files and start again"
                )
        details = sc.message_type_details
        want = (
            iox2.TypeDetail.new()
            .type_variant(iox2.TypeVariant.FixedSize)
            .type_name(iox2.TypeName.new(payload.type_name()))
            .size(ctypes.sizeof(payload))
            .alignment(ctypes.alignment(payload))
        )
        if details.payload == want and details.user_header == iox2.TypeDetail.new():
            return
        # TypeDetail has no getters in the Python binding: its text form names the values.
        p_name, p_size, p_align = type_detail_numbers(details.payload)
        _, h_size, _ = type_detail_numbers(details.user_header)
        if p_align != 8 or h_size != 0:
            raise PlantError(
                f"service {name} was created with payload alignment {p_align} and user header "
                f"size {h_size}; the contract's are 8 and 0 (a `repr(C)` struct with u64 and f64 "
                "fields, user header `()`)"
            )
        raise PlantError(
            f"service {name} carries {p_name} of {p_size} bytes (user header {details.user_header}"
            f"); the contract's is {payload.type_name()} of {ctypes.sizeof(payload)} bytes, "
            "user header `()`"
        )

    def subscribers(self, key: str) -> int:
        return self.services[key].dynamic_config.number_of_subscribers

    def publishers(self, key: str) -> int:
        return self.services[key].dynamic_config.number_of_publishers

    def publish(self, publisher, msg) -> None:
        try:
            publisher.send_copy(msg)
        except Exception as e:  # noqa: BLE001 - LoanError, SendError
            raise PlantError(f"iceoryx2 could not publish a sample: {e!r}") from None

    def receive(self, subscriber, cls):
        """The next message on `subscriber` as a copy, or None; the sample is released at once
        (a subscriber may borrow only 2)."""
        try:
            sample = subscriber.receive()
        except Exception as e:  # noqa: BLE001 - ReceiveError
            raise PlantError(f"iceoryx2 could not receive a sample: {e!r}") from None
        if sample is None:
            return None
        try:
            return cls.from_buffer_copy(ctypes.string_at(sample.payload_ptr, ctypes.sizeof(cls)))
        finally:
            sample.delete()

    def close(self) -> None:
        """Drops the ports, the services and the node, in that order."""
        for p in reversed(self.ports):
            try:
                p.delete()
            except Exception:  # noqa: BLE001
                pass
        self.ports.clear()
        self.state_pub = self.command_sub = None
        self.plant_desc_pub = self.controller_desc_sub = None
        self.services.clear()
        self.node = None
        gc.collect()


# --------------------------------------------------------------------------------------------
# The run.
# --------------------------------------------------------------------------------------------


class Log:
    def __init__(self) -> None:
        self.on_time = 0
        self.late = 0
        self.missed = 0
        self.holds = 0
        self.safe_steps = 0
        self.first_safe_t: float | None = None
        self.overruns = 0
        self.descriptions = 0
        self.rejected = dict.fromkeys((k for k, _ in REJECTIONS), 0)

    def reject(self, key: str) -> None:
        self.rejected[key] += 1

    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def rejected_summary(self) -> str:
        return ", ".join(f"{self.rejected[k]} x {n}" for k, n in REJECTIONS if self.rejected[k])


class Run:
    def __init__(self, args: Args, sc: Scenario, rig: Rig):
        self.args = args
        self.sc = sc
        self.rig = rig
        self.version = args.contract
        self.realtime = args.mode == "realtime"
        self.dt_ns = dt_ns_of(sc.dt)
        self.plant = Plant(sc.dynamics, sc.x0, sc.dt)
        self.max_steps = math.ceil(sc.time_limit / sc.dt)
        self.log = Log()
        self.timeout_ns = args.timeout_ms * MS
        self.startup_ns = args.startup_timeout_ms * MS
        self.own = self.description() if self.version >= 2 else None

    def say(self, text: str) -> None:
        if self.args.verbose:
            print(f"{PROG}: {text}", file=sys.stderr)

    def header(self, seq: int, t_ns: int) -> Header:
        return Header(MAGIC, self.version, self.sc.system, seq, t_ns)

    def state_msg(self, k: int, x: list[float], flags: int) -> PlantState:
        t = sim_time_ns(k, self.dt_ns)
        m = PlantState()
        m.header = self.header(k, U64_MAX if t is None else t)
        m.dim = self.sc.dim
        m.flags = flags
        for i, v in enumerate(x):
            m.x[i] = v
        return m

    # ----- contract version 2: the run description -----------------------------------------

    def description(self) -> RunDescription:
        sc = self.sc
        d = RunDescription()
        d.header = self.header(0, 0)
        d.role = ROLE_PLANT
        d.mode = MODE_IDS[self.args.mode]
        d.dim = sc.dim
        d.reserved = 0
        d.dt_ns = self.dt_ns
        d.dt = sc.dt
        d.u_min = -sc.u_max
        d.u_max = sc.u_max
        for i, v in enumerate(sc.params()):
            d.params[i] = v
        for i, v in enumerate(self.plant.state):  # x0 after wrapping: state 0 as published
            d.x0[i] = v
        return d

    @staticmethod
    def description_fields(d: RunDescription) -> list[tuple[str, object, bool]]:
        """(name, value, is_float) in the contract's order of comparison."""
        out: list[tuple[str, object, bool]] = [
            ("version", d.header.version, False),
            ("system", d.header.system, False),
            ("mode", d.mode, False),
            ("dim", d.dim, False),
            ("dt", d.dt, True),
            ("dt_ns", d.dt_ns, False),
            ("u_min", d.u_min, True),
            ("u_max", d.u_max, True),
        ]
        for i, n in enumerate(("mass", "length", "damping", "gravity", "speed")):
            out.append((n, d.params[i], True))
        for i in range(MAX_STATE_DIM):
            out.append((f"x0[{i}]", d.x0[i], True))
        return out

    def check_description(self, d: RunDescription) -> None:
        """Judges the controller's description as Rust's `handshake::judge` does: the rules
        first (magic, role, seq, sim_time_ns, reserved, dim 1-4, finite floats, x0 padding),
        then the comparison field by field, the version first; the same messages."""

        def bad(field: str, value) -> PlantError:
            return PlantError(
                f"the controller's run description has {field} = {rust_repr(value)}, which "
                'contract version 2 does not allow (IPC-CONTRACT.md, "Run description")'
            )

        h = d.header
        if h.magic != MAGIC:
            raise bad("magic", h.magic)
        if d.role != ROLE_CONTROLLER:
            raise bad("role", d.role)
        if h.seq != 0:
            raise bad("seq", h.seq)
        if h.sim_time_ns != 0:
            raise bad("sim_time_ns", h.sim_time_ns)
        if d.reserved != 0:
            raise bad("reserved", d.reserved)
        if not 1 <= d.dim <= MAX_STATE_DIM:
            raise bad("dim", d.dim)
        for field, v, is_float in self.description_fields(d):
            if is_float and not math.isfinite(v):
                raise bad(field, v)
        for i in range(d.dim, MAX_STATE_DIM):
            if f64_bits(d.x0[i]) != 0:
                raise bad(f"x0[{i}]", d.x0[i])
        mine = self.description_fields(self.own)
        theirs = self.description_fields(d)
        for (field, p, is_float), (_, c, _) in zip(mine, theirs):
            same = f64_bits(p) == f64_bits(c) if is_float else p == c
            if not same:
                raise PlantError(
                    f"run description mismatch: {field}: plant {rust_repr(p)}, controller "
                    f"{rust_repr(c)}; the plant and the controller must run the same scenario "
                    "with the same settings (compare their --set, --config and --mode)"
                )

    def answer_descriptions(self) -> bool:
        """Answers every controller description received since the last call with ours, and
        checks each. Returns whether one was received (and equal)."""
        got = False
        while True:
            d = self.rig.receive(self.rig.controller_desc_sub, RunDescription)
            if d is None:
                return got
            self.log.descriptions += 1
            self.rig.publish(self.rig.plant_desc_pub, self.own)
            try:
                self.check_description(d)
            except PlantError:
                self.wait_controller_gone()
                raise
            got = True

    def wait_controller_gone(self) -> None:
        """After a refused description: until the controller's node is gone, at most 1 s, so
        that it reads our answer (answering any repeat meanwhile)."""
        end = time.monotonic_ns() + 1000 * MS
        while time.monotonic_ns() < end and not terminated():
            try:
                while self.rig.receive(self.rig.controller_desc_sub, RunDescription) is not None:
                    self.rig.publish(self.rig.plant_desc_pub, self.own)
                if self.rig.domain.peer(self.rig.controller_name) != Domain.ALIVE:
                    return
            except PlantError:
                return
            sleep_ns(5 * MS)

    def handshake(self) -> None:
        """Contract version 2, before state 0: wait for the controller's description (bounded
        by --startup-timeout-ms), answer it, check it."""
        base = f"zonoreach/{self.args.run_id}"
        deadline = time.monotonic_ns() + self.startup_ns
        v1_since = None
        while True:
            if self.answer_descriptions():
                self.say("run descriptions agree; the run starts")
                return
            now = time.monotonic_ns()
            # A command publisher without a description publisher (a version-2 controller makes
            # its description publisher first; a recorder only subscribes): version 1.
            if self.rig.publishers("command") > 0 and self.rig.publishers(
                "controller-description"
            ) == 0:
                if v1_since is None:
                    v1_since = now
                elif (
                    now - v1_since >= 500 * MS
                    and self.rig.domain.peer(self.rig.controller_name) == Domain.ALIVE
                ):
                    raise PlantError(
                        f"the controller speaks contract version 1: it publishes on "
                        f"{base}/command but has published no run description on "
                        f"{base}/controller-description for 500 ms; this plant speaks "
                        "contract version 2, and a version 2 controller is needed (or run "
                        "this plant with --contract 1)"
                    )
            else:
                v1_since = None
            if now > deadline:
                raise PlantError(
                    f"no controller description on {base}/controller-description within "
                    f"{self.args.startup_timeout_ms} ms (--startup-timeout-ms); start "
                    f"`controller {self.args.scenario} --run-id {self.args.run_id}`"
                )
            if terminated():
                raise PlantError(f"{signal_name()} while waiting for the controller")
            sleep_ns(1 * MS)

    def wait_subscriber(self) -> None:
        """Contract version 1: wait until the state service has a subscriber."""
        deadline = time.monotonic_ns() + self.startup_ns
        while self.rig.subscribers("state") == 0:
            if time.monotonic_ns() > deadline:
                raise PlantError(
                    f"no controller connected to zonoreach/{self.args.run_id}/state within "
                    f"{self.args.startup_timeout_ms} ms (--startup-timeout-ms); start "
                    f"`controller {self.args.scenario} --run-id {self.args.run_id}`"
                )
            if terminated():
                raise PlantError(f"{signal_name()} while waiting for the controller")
            sleep_ns(1 * MS)

    # ----- commands ---------------------------------------------------------------------------

    def check_command(self, c: Command) -> str | None:
        """ipc::check_command: the first rejection reason, or None."""
        h = c.header
        if h.magic != MAGIC:
            return "magic"
        if h.version != self.version:
            return "version"
        if h.system != self.sc.system:
            return "system"
        hold = c.kind == KIND_HOLD
        if not hold and sim_time_ns(h.seq, self.dt_ns) != h.sim_time_ns:
            return "time"
        if not math.isfinite(c.u) or c.kind > KIND_HOLD:
            return "value"
        if c.reserved != 0:
            return "reserved"
        return None

    def receive_command(self) -> Command | None:
        """The next valid command that is not a hold (holds and refused ones are counted)."""
        while True:
            c = self.rig.receive(self.rig.command_sub, Command)
            if c is None:
                return None
            why = self.check_command(c)
            if why is None and c.kind == KIND_HOLD:
                self.log.holds += 1
            elif why is None:
                return c
            else:
                self.log.reject(why)

    # ----- the stepping loop (plant-sim.rs, step_loop) ---------------------------------------

    def start(self) -> str:
        if self.version >= 2:
            self.handshake()
        else:
            self.wait_subscriber()
        return self.step_loop()

    def step_loop(self) -> str:
        realtime = self.realtime
        args, log, plant, rig = self.args, self.log, self.plant, self.rig
        period = self.dt_ns
        start = time.monotonic_ns()
        held = args.safe_u
        silent_periods = 0
        safe_last = False
        while True:
            k = plant.steps
            x = plant.state
            end = realtime and k >= self.max_steps
            flags = (FLAG_SAFE_COMMAND if safe_last else 0) | (FLAG_END if end else 0)
            rig.publish(rig.state_pub, self.state_msg(k, x, flags))
            t_pub = time.monotonic_ns()
            if end:
                return "time_limit"
            heard_before = log.holds + log.rejected_total()
            startup_wait = k == 0
            answer_wait = self.startup_ns if startup_wait else self.timeout_ns
            deadline = start + period * (k + 1) if realtime else t_pub + answer_wait
            if realtime and t_pub > deadline:
                log.overruns += 1
            next_check = t_pub + 50 * MS
            next_resend = t_pub + 50 * MS
            answer = None
            late = None
            while True:
                if self.version >= 2:
                    self.answer_descriptions()
                broke = False
                while (c := self.receive_command()) is not None:
                    seq = c.header.seq
                    finish = c.kind == KIND_FINISH
                    if not realtime and seq != k:
                        log.reject("sequence")
                    elif realtime and finish and seq <= k:
                        return "finished"
                    elif seq == k:
                        if finish:
                            log.on_time += 1
                            return "finished"
                        answer = c.u
                        if not realtime:
                            broke = True
                            break
                    elif seq < k:
                        log.late += 1
                        if c.kind == KIND_APPLY:
                            late = c.u
                    else:
                        log.reject("sequence")
                if broke:
                    break
                now = time.monotonic_ns()
                if (
                    not realtime
                    and startup_wait
                    and log.holds + log.rejected_total() > heard_before
                ):
                    startup_wait = False
                    deadline = min(deadline, now + self.timeout_ns)
                if not realtime:
                    if log.on_time == 0 and now > next_resend:
                        # Until the first answer: a subscriber sees only what is published
                        # after it connected. The controller ignores an exact repeat.
                        next_resend = now + 50 * MS
                        rig.publish(rig.state_pub, self.state_msg(k, x, 0))
                    if now > next_check:
                        next_check = now + 50 * MS
                        if rig.domain.peer(rig.controller_name) == Domain.DEAD:
                            rig.domain.cleanup_dead_nodes()
                            raise PlantError(
                                "the controller process died (its iceoryx2 node is dead) "
                                f"while state {k} waited for its answer"
                            )
                if now >= deadline:
                    if realtime:
                        break
                    why = (
                        f"; its commands were rejected: {log.rejected_summary()}"
                        if log.rejected_total() > 0
                        else ""
                    )
                    ms, flag = (
                        (args.startup_timeout_ms, "--startup-timeout-ms")
                        if startup_wait
                        else (args.timeout_ms, "--timeout-ms")
                    )
                    raise PlantError(
                        f"controller did not answer state {k} within {ms} ms ({flag}){why}"
                    )
                if realtime and answer is not None:
                    wait = deadline - now
                elif realtime:
                    wait = min(deadline - now, 50 * US)
                else:
                    wait = 10 * US
                sleep_ns(wait)
                if terminated():
                    return "interrupted"
            t = k * plant.dt
            if answer is not None:
                log.on_time += 1
                u = answer
            else:
                log.missed += 1
                u = late
            if u is not None:
                held = u
                silent_periods = 0
            else:
                silent_periods = min(silent_periods + 1, 0xFFFF_FFFF)
            safe = silent_periods >= args.max_missed
            if safe and not safe_last:
                if log.first_safe_t is None:
                    log.first_safe_t = t
                print(
                    f"{PROG}: no command for {silent_periods} periods at t = {t:.3f} s; "
                    f"applying the safe command u = {args.safe_u}",
                    file=sys.stderr,
                )
                rig.domain.cleanup_dead_nodes()
            applied = args.safe_u if safe else held
            if safe:
                log.safe_steps += 1
            safe_last = safe
            plant.step(applied)


def main(argv: list[str]) -> int:
    install_signal_handlers()
    die_with_parent()
    rig = None
    domain = None
    error = None
    status = None
    run = None
    try:
        args = parse_args(argv)
        sc = Scenario(args.scenario, args.sets)
        if not (-sc.u_max <= args.safe_u <= sc.u_max):
            raise PlantError(
                f"--safe-u {args.safe_u} is outside the input box [{-sc.u_max}, {sc.u_max}]"
            )
        if args.mode == "realtime" and sc.dt * 1e3 >= args.timeout_ms:
            raise PlantError(
                f"dt = {sc.dt} s is not shorter than --timeout-ms {args.timeout_ms}: in "
                "realtime a state comes every dt, so the wait for one would time out; raise "
                "--timeout-ms or lower dt"
            )
        iox2 = import_iceoryx2()
        # iceoryx2 warns when no config file exists; the defaults are what we want.
        iox2.set_log_level(iox2.LogLevel.Error)
        domain = Domain(iox2, args.run_id)
        rig = Rig(iox2, domain, args)
        rig.open()
        run = Run(args, sc, rig)
        status = run.start()
    except PlantError as e:
        error = str(e)
    except Exception as e:  # noqa: BLE001 - anything else is still a clear failure
        error = f"internal error: {e!r}"
    # Drop the ports and the node, then leave nothing of the run behind if this was its last
    # process.
    if rig is not None:
        rig.close()
        rig = None
    if domain is not None:
        gc.collect()
        left = domain.release()
        if left:
            print(f"{PROG}: warning: could not remove {', '.join(left)}", file=sys.stderr)
    if run is not None and run.log.rejected_total() > 0:
        print(
            f"{PROG}: rejected {run.log.rejected_total()} commands "
            f"({run.log.rejected_summary()})",
            file=sys.stderr,
        )
    if run is not None and run.args.verbose:
        lg = run.log
        print(
            f"{PROG}: {status or 'failed'}: {run.plant.steps} steps, {lg.on_time} on time, "
            f"{lg.late} late, {lg.missed} missed, {lg.holds} holds, {lg.safe_steps} safe "
            f"steps, {lg.overruns} deadline overruns, {lg.descriptions} controller "
            "descriptions",
            file=sys.stderr,
        )
    if error is None and status == "interrupted":
        error = signal_name()
    if error is not None:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
