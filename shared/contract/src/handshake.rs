//! Contract version 2's handshake: each side's description of the run ([`RunDescription`]),
//! exchanged before state 0 and compared field by field by both sides, so that a plant and a
//! controller configured differently (another dt, input box, model parameter or start) end with
//! an error naming the field and both values instead of producing a wrong run.
//!
//! The exchange (shared/IPC-CONTRACT.md, "Handshake"): the controller publishes its description
//! on `zonoreach/<run-id>/controller-description` at once and every 50 ms until the plant's
//! arrives; the plant answers every controller description it receives (at start-up, and later
//! from a realtime controller started again) with its own on
//! `zonoreach/<run-id>/plant-description`, even when they differ. Both judge with [`compare`],
//! so both name the same first difference.

use crate::ipc::{CONTRACT_VERSION, Header, MAGIC, MAX_STATE_DIM, Mode, SystemId, dt_ns};
use crate::scenario::ScenarioConfig;
use iceoryx2::prelude::ZeroCopySend;
use zonoreach_core::{Dynamics, Vector};

/// Which side a description comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Role {
    /// The plant process.
    Plant = 1,
    /// The controller process.
    Controller = 2,
}

impl Role {
    /// "plant" or "controller".
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Plant => "plant",
            Self::Controller => "controller",
        }
    }
}

/// The number of model parameters a description carries ([`RunDescription::params`]).
pub const PARAMS: usize = 5;

/// One side's view of the run (144 bytes), exchanged before state 0.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("zonoreach.RunDescription.v2")]
#[repr(C)]
pub struct RunDescription {
    /// Header: version 2, the run's system, `seq` 0, `sim_time_ns` 0.
    pub header: Header,
    /// A [`Role`] value: who sent it.
    pub role: u32,
    /// The pacing: 1 lockstep, 2 realtime ([`Mode::code`]).
    pub mode: u32,
    /// The state dimension n.
    pub dim: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// round(dt * 1e9) as this side computes it ([`dt_ns`]).
    pub dt_ns: u64,
    /// The sampling period and integration step dt (s), exactly.
    pub dt: f64,
    /// The input box's lower end.
    pub u_min: f64,
    /// The input box's upper end.
    pub u_max: f64,
    /// The model parameters: mass (kg), length (m), damping (kg m^2/s), gravity (m/s^2), speed
    /// (m/s); the ones the system does not use are +0.0 (the pendulums use the first four, the
    /// Dubins car the speed, the integrators none).
    pub params: [f64; PARAMS],
    /// The initial state after wrapping (state 0 as the plant publishes it); entries past `dim`
    /// +0.0.
    pub x0: [f64; MAX_STATE_DIM],
}

const _: () = {
    assert!(core::mem::size_of::<RunDescription>() == 144);
    assert!(core::mem::align_of::<RunDescription>() == 8);
    assert!(core::mem::offset_of!(RunDescription, role) == 24);
    assert!(core::mem::offset_of!(RunDescription, dt_ns) == 40);
    assert!(core::mem::offset_of!(RunDescription, dt) == 48);
    assert!(core::mem::offset_of!(RunDescription, u_min) == 56);
    assert!(core::mem::offset_of!(RunDescription, params) == 72);
    assert!(core::mem::offset_of!(RunDescription, x0) == 112);
};

/// A field of a run description, as errors name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// `header.magic`.
    Magic,
    /// `header.version`.
    Version,
    /// `header.system`.
    System,
    /// `header.seq` (0).
    Seq,
    /// `header.sim_time_ns` (0).
    SimTime,
    /// `role`.
    Role,
    /// `mode`.
    Mode,
    /// `dim`.
    Dim,
    /// `reserved`.
    Reserved,
    /// `dt_ns`.
    DtNs,
    /// `dt`.
    Dt,
    /// `u_min`.
    UMin,
    /// `u_max`.
    UMax,
    /// `params[i]` (mass, length, damping, gravity, speed).
    Param(u8),
    /// `x0[i]`.
    X0(u8),
}

/// The names of `params[0..5]`, as the scenario files spell them (`model.<name>`).
pub const PARAM_NAMES: [&str; PARAMS] = ["mass", "length", "damping", "gravity", "speed"];

impl core::fmt::Display for Field {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::Magic => f.write_str("magic"),
            Self::Version => f.write_str("version"),
            Self::System => f.write_str("system"),
            Self::Seq => f.write_str("seq"),
            Self::SimTime => f.write_str("sim_time_ns"),
            Self::Role => f.write_str("role"),
            Self::Mode => f.write_str("mode"),
            Self::Dim => f.write_str("dim"),
            Self::Reserved => f.write_str("reserved"),
            Self::DtNs => f.write_str("dt_ns"),
            Self::Dt => f.write_str("dt"),
            Self::UMin => f.write_str("u_min"),
            Self::UMax => f.write_str("u_max"),
            Self::Param(i) => match PARAM_NAMES.get(usize::from(i)) {
                Some(n) => f.write_str(n),
                None => write!(f, "params[{i}]"),
            },
            Self::X0(i) => write!(f, "x0[{i}]"),
        }
    }
}

/// A field's value, as errors print it (floats compared by their bits, printed exactly: Rust's
/// shortest round-trip form, so -0.0 and 0.0 differ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// An integer field.
    Int(u64),
    /// A float field.
    Real(f64),
    /// A system id (`header.system`), printed as the system's name.
    System(u16),
    /// A mode code (`mode`), printed as `lockstep` or `realtime`.
    Mode(u32),
}

impl Value {
    /// Same bits.
    #[must_use]
    pub fn same(self, other: Self) -> bool {
        match (self, other) {
            (Self::Int(a), Self::Int(b)) => a == b,
            (Self::Real(a), Self::Real(b)) => a.to_bits() == b.to_bits(),
            (Self::System(a), Self::System(b)) => a == b,
            (Self::Mode(a), Self::Mode(b)) => a == b,
            _ => false,
        }
    }
}

impl core::fmt::Display for Value {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::Int(v) => write!(f, "{v}"),
            Self::Real(v) => write!(f, "{v:?}"),
            Self::System(id) => match crate::scenario::SYSTEMS
                .iter()
                .find(|s| s.wire as u16 == id)
            {
                Some(s) => write!(f, "{}", s.name),
                None => write!(f, "an unknown system (id {id})"),
            },
            Self::Mode(code) => match code {
                1 => f.write_str("lockstep"),
                2 => f.write_str("realtime"),
                _ => write!(f, "an unknown mode (code {code})"),
            },
        }
    }
}

/// Why the handshake failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandshakeError {
    /// The peer's description breaks a rule of the contract (wrong magic or role, nonzero
    /// reserved fields, a non-finite value, x0 padding not zero).
    Malformed {
        /// Who sent it.
        from: Role,
        /// The first field that breaks a rule.
        field: Field,
        /// Its value.
        value: Value,
    },
    /// The two sides describe different runs.
    Mismatch {
        /// The first field that differs, in the order of [`RunDescription::compared`].
        field: Field,
        /// The plant's value.
        plant: Value,
        /// The controller's value.
        controller: Value,
    },
}

impl core::fmt::Display for HandshakeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Malformed { from, field, value } => write!(
                f,
                "the {}'s run description has {field} = {value}, which contract version \
                 {CONTRACT_VERSION} does not allow (IPC-CONTRACT.md, \"Run description\")",
                from.name()
            ),
            Self::Mismatch {
                field,
                plant,
                controller,
            } => write!(
                f,
                "run description mismatch: {field}: plant {plant}, controller {controller}; the \
                 plant and the controller must run the same scenario with the same settings \
                 (compare their --set, --config and --mode)"
            ),
        }
    }
}

impl core::error::Error for HandshakeError {}

impl Mode {
    /// The `mode` field of a run description: 1 lockstep, 2 realtime.
    #[must_use]
    pub fn code(self) -> u32 {
        match self {
            Self::Lockstep => 1,
            Self::Realtime => 2,
        }
    }
}

impl RunDescription {
    /// `role`'s description of the run of `cfg` at `mode`: the model's input box and
    /// parameters, x0 wrapped as the plant wraps it.
    ///
    /// # Errors
    /// The model's [`ModelError`](zonoreach_core::ModelError) for parameters it refuses.
    pub fn of(
        cfg: &ScenarioConfig,
        mode: Mode,
        role: Role,
    ) -> Result<Self, zonoreach_core::ModelError> {
        use crate::scenario::Parameter;
        let model = cfg.model()?;
        let (dim, x0, lo, hi) = crate::with_model!(model, d => wrapped(&d, &cfg.x0));
        let m = &cfg.model;
        // The parameters the system reads, in the wire's order (0 for the others).
        let has = |p| cfg.system.spec().parameters.contains(&p);
        let params = [
            (Parameter::Mass, m.mass),
            (Parameter::Length, m.length),
            (Parameter::Damping, m.damping),
            (Parameter::Gravity, m.gravity),
            (Parameter::Speed, m.speed),
        ]
        .map(|(p, v)| if has(p) { v } else { 0.0 });
        Ok(Self {
            header: Header::new(SystemId::of(cfg.system), 0, 0),
            role: role as u32,
            mode: mode.code(),
            dim: dim as u32,
            reserved: 0,
            dt_ns: dt_ns(cfg.dt),
            dt: cfg.dt,
            u_min: lo,
            u_max: hi,
            params,
            x0,
        })
    }

    /// The fields both sides compare, in the order they are compared (the first that differs
    /// is the one an error names): version, system, mode, dim, dt, dt_ns, u_min, u_max, the
    /// five parameters, x0[0..4].
    #[must_use]
    pub fn compared(&self) -> [(Field, Value); 17] {
        let p = |i: usize| (Field::Param(i as u8), Value::Real(self.params[i]));
        let x = |i: usize| (Field::X0(i as u8), Value::Real(self.x0[i]));
        [
            (Field::Version, Value::Int(self.header.version.into())),
            (Field::System, Value::System(self.header.system)),
            (Field::Mode, Value::Mode(self.mode)),
            (Field::Dim, Value::Int(self.dim.into())),
            (Field::Dt, Value::Real(self.dt)),
            (Field::DtNs, Value::Int(self.dt_ns)),
            (Field::UMin, Value::Real(self.u_min)),
            (Field::UMax, Value::Real(self.u_max)),
            p(0),
            p(1),
            p(2),
            p(3),
            p(4),
            x(0),
            x(1),
            x(2),
            x(3),
        ]
    }
}

/// The dimension, x0 wrapped by the model (padded with +0.0) and the input box of `d`.
fn wrapped<D: Dynamics>(d: &D, x0: &[f64]) -> (usize, [f64; MAX_STATE_DIM], f64, f64) {
    let x = d.wrap_state(D::State::from_fn(|i| x0.get(i).copied().unwrap_or(0.0)));
    let mut out = [0.0; MAX_STATE_DIM];
    for i in 0..D::State::DIM {
        out[i] = x[i];
    }
    let b = d.input_box();
    (D::State::DIM, out, b.lo(), b.hi())
}

/// Checks a received description against the contract's rules (before comparing it): magic,
/// role `from`, `seq`, `sim_time_ns` and `reserved` 0, a dimension of 1-4, finite floats, x0
/// past `dim` all bits zero. The version is not a rule here but the first compared field.
///
/// # Errors
/// [`HandshakeError::Malformed`] naming the first field that breaks a rule.
pub fn check_description(d: &RunDescription, from: Role) -> Result<(), HandshakeError> {
    let bad = |field, value| Err(HandshakeError::Malformed { from, field, value });
    if d.header.magic != MAGIC {
        return bad(Field::Magic, Value::Int(d.header.magic.into()));
    }
    if d.role != from as u32 {
        return bad(Field::Role, Value::Int(d.role.into()));
    }
    if d.header.seq != 0 {
        return bad(Field::Seq, Value::Int(d.header.seq));
    }
    if d.header.sim_time_ns != 0 {
        return bad(Field::SimTime, Value::Int(d.header.sim_time_ns));
    }
    if d.reserved != 0 {
        return bad(Field::Reserved, Value::Int(d.reserved.into()));
    }
    let dim = d.dim as usize;
    if !(1..=MAX_STATE_DIM).contains(&dim) {
        return bad(Field::Dim, Value::Int(d.dim.into()));
    }
    for (field, value) in d.compared() {
        if let Value::Real(v) = value
            && !v.is_finite()
        {
            return bad(field, value);
        }
    }
    if let Some(i) = (dim..MAX_STATE_DIM).find(|&i| d.x0[i].to_bits() != 0) {
        return bad(Field::X0(i as u8), Value::Real(d.x0[i]));
    }
    Ok(())
}

/// Compares the plant's and the controller's descriptions field by field
/// ([`RunDescription::compared`]), floats by their bits.
///
/// # Errors
/// [`HandshakeError::Mismatch`] naming the first field that differs and both values.
pub fn compare(plant: &RunDescription, controller: &RunDescription) -> Result<(), HandshakeError> {
    match first_difference(plant, controller) {
        Some((field, p, c)) => Err(HandshakeError::Mismatch {
            field,
            plant: p,
            controller: c,
        }),
        None => Ok(()),
    }
}

/// The first field of [`RunDescription::compared`] in which `a` and `b` differ (by bits), with
/// `a`'s and `b`'s values.
#[must_use]
pub fn first_difference(a: &RunDescription, b: &RunDescription) -> Option<(Field, Value, Value)> {
    a.compared()
        .into_iter()
        .zip(b.compared())
        .find(|((_, x), (_, y))| !x.same(*y))
        .map(|((field, x), (_, y))| (field, x, y))
}

/// Judges a peer's description against this side's (`mine`): the rules first
/// ([`check_description`]), then the comparison ([`compare`]), with the plant's values first
/// whoever judges.
///
/// ```
/// use zonoreach_contract::handshake::{Field, HandshakeError, Value, judge};
/// use zonoreach_contract::ipc::{Mode, Role, RunDescription};
/// use zonoreach_contract::scenario::ScenarioConfig;
///
/// let cfg = ScenarioConfig::load("double-integrator", None, &[])?;
/// let plant = RunDescription::of(&cfg, Mode::Lockstep, Role::Plant)?;
/// let controller = RunDescription::of(&cfg, Mode::Lockstep, Role::Controller)?;
/// assert_eq!(judge(&plant, &controller), Ok(()));
/// assert_eq!(judge(&controller, &plant), Ok(()));
/// // A controller at another dt: both sides name the field and both values, the plant's first.
/// let other = ScenarioConfig::load("double-integrator", None, &["dt=0.02".to_string()])?;
/// let controller = RunDescription::of(&other, Mode::Lockstep, Role::Controller)?;
/// let want = HandshakeError::Mismatch {
///     field: Field::Dt,
///     plant: Value::Real(0.01),
///     controller: Value::Real(0.02),
/// };
/// assert_eq!(judge(&plant, &controller), Err(want));
/// assert_eq!(judge(&controller, &plant), Err(want));
/// assert!(want.to_string().starts_with("run description mismatch: dt: plant 0.01, controller 0.02"));
/// // A description that breaks a rule is malformed, whatever the other fields say.
/// let mut bad = controller;
/// bad.reserved = 1;
/// assert!(matches!(
///     judge(&plant, &bad),
///     Err(HandshakeError::Malformed { from: Role::Controller, field: Field::Reserved, .. })
/// ));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The [`HandshakeError`].
pub fn judge(mine: &RunDescription, theirs: &RunDescription) -> Result<(), HandshakeError> {
    let (my_role, their_role) = if mine.role == Role::Plant as u32 {
        (Role::Plant, Role::Controller)
    } else {
        (Role::Controller, Role::Plant)
    };
    check_description(theirs, their_role)?;
    match my_role {
        Role::Plant => compare(mine, theirs),
        Role::Controller => compare(theirs, mine),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn describe(name: &str, set: &[&str], mode: Mode, role: Role) -> RunDescription {
        let set: Vec<String> = set.iter().map(|s| (*s).to_string()).collect();
        let cfg = ScenarioConfig::load(name, None, &set).unwrap();
        RunDescription::of(&cfg, mode, role).unwrap()
    }

    #[test]
    fn the_same_scenario_agrees_and_every_system_fills_its_own_fields() {
        for name in ["double-integrator", "pendulum", "dubins", "quad-integrator"] {
            let p = describe(name, &[], Mode::Lockstep, Role::Plant);
            let c = describe(name, &[], Mode::Lockstep, Role::Controller);
            assert_eq!(judge(&p, &c), Ok(()), "{name}");
            assert_eq!(judge(&c, &p), Ok(()), "{name}");
            assert_eq!(check_description(&p, Role::Plant), Ok(()));
            assert_eq!(p.header.version, CONTRACT_VERSION);
        }
        let p = describe("pendulum", &[], Mode::Lockstep, Role::Plant);
        assert_eq!(p.params[4], 0.0);
        assert!(p.params[..4].iter().all(|v| *v > 0.0));
        assert_eq!(p.u_min, -p.u_max);
        let d = describe("dubins", &[], Mode::Lockstep, Role::Plant);
        assert_eq!(d.params[..4], [0.0; 4]);
        assert_eq!(d.dim, 3);
    }

    #[test]
    fn x0_is_described_wrapped() {
        // 3.5 rad is past pi: the plant publishes it wrapped, and so both sides describe it.
        let p = describe("pendulum", &["x0=[3.5, 0.0]"], Mode::Lockstep, Role::Plant);
        assert!((p.x0[0] - (3.5 - 2.0 * core::f64::consts::PI)).abs() < 1e-15);
    }

    #[test]
    fn a_mismatch_names_the_first_differing_field_and_both_values_whoever_judges() {
        let p = describe(
            "double-integrator",
            &["dt=0.01"],
            Mode::Lockstep,
            Role::Plant,
        );
        let c = describe(
            "double-integrator",
            &["dt=0.05"],
            Mode::Lockstep,
            Role::Controller,
        );
        let want = HandshakeError::Mismatch {
            field: Field::Dt,
            plant: Value::Real(0.01),
            controller: Value::Real(0.05),
        };
        assert_eq!(judge(&p, &c), Err(want));
        assert_eq!(judge(&c, &p), Err(want));
        assert_eq!(
            want.to_string().split(';').next().unwrap(),
            "run description mismatch: dt: plant 0.01, controller 0.05"
        );
        let cases: [(&str, &[&str], Mode, Field); 5] = [
            (
                "pendulum",
                &["model.damping=0.1"],
                Mode::Lockstep,
                Field::Param(2),
            ),
            (
                "dubins",
                &["model.speed=2"],
                Mode::Lockstep,
                Field::Param(4),
            ),
            (
                "dubins",
                &["x0=[-2.0, 0.5, 0.1]"],
                Mode::Lockstep,
                Field::X0(2),
            ),
            (
                "pendulum",
                &["model.u_max=1.5"],
                Mode::Lockstep,
                Field::UMin,
            ),
            ("pendulum", &[], Mode::Realtime, Field::Mode),
        ];
        for (name, set, mode, field) in cases {
            let p = describe(name, &[], Mode::Lockstep, Role::Plant);
            let c = describe(name, set, mode, Role::Controller);
            match judge(&p, &c) {
                Err(HandshakeError::Mismatch { field: f, .. }) => assert_eq!(f, field, "{set:?}"),
                other => panic!("{name} {set:?}: {other:?}"),
            }
        }
        // Another system: the system id comes before every parameter.
        let p = describe("pendulum", &[], Mode::Lockstep, Role::Plant);
        let c = describe("dubins", &[], Mode::Lockstep, Role::Controller);
        assert!(matches!(
            judge(&p, &c),
            Err(HandshakeError::Mismatch {
                field: Field::System,
                plant: Value::System(2),
                controller: Value::System(4)
            })
        ));
        let e = judge(&p, &c).unwrap_err().to_string();
        assert!(
            e.contains("system: plant pendulum, controller dubins"),
            "{e}"
        );
        // -0.0 is not 0.0: the comparison is by bits.
        let mut c = describe("double-integrator", &[], Mode::Lockstep, Role::Controller);
        let p = describe("double-integrator", &[], Mode::Lockstep, Role::Plant);
        c.params[0] = -0.0;
        assert!(matches!(
            judge(&p, &c),
            Err(HandshakeError::Mismatch {
                field: Field::Param(0),
                ..
            })
        ));
    }

    #[test]
    fn malformed_descriptions_name_the_field() {
        let good = describe("dubins", &[], Mode::Lockstep, Role::Plant);
        let mine = describe("dubins", &[], Mode::Lockstep, Role::Controller);
        type Spoil = fn(&mut RunDescription);
        let cases: [(Spoil, Field); 8] = [
            (|d| d.header.magic = 7, Field::Magic),
            (|d| d.role = 2, Field::Role),
            (|d| d.header.seq = 1, Field::Seq),
            (|d| d.header.sim_time_ns = 10, Field::SimTime),
            (|d| d.reserved = 1, Field::Reserved),
            (|d| d.dim = 5, Field::Dim),
            (|d| d.dt = f64::NAN, Field::Dt),
            (|d| d.x0[3] = 1.0, Field::X0(3)),
        ];
        for (spoil, field) in cases {
            let mut d = good;
            spoil(&mut d);
            match judge(&mine, &d) {
                Err(HandshakeError::Malformed {
                    from: Role::Plant,
                    field: f,
                    ..
                }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        // A future version is well formed but differs: the first compared field.
        let mut d = good;
        d.header.version = 3;
        assert!(matches!(
            judge(&mine, &d),
            Err(HandshakeError::Mismatch {
                field: Field::Version,
                ..
            })
        ));
    }
}
