//! Messages compared field by field, every byte (floats by their bits): the first field that
//! differs, with both values as the report prints them.

use zonoreach_contract::handshake::Value;
use zonoreach_contract::ipc::{Command, Header, MAX_STATE_DIM, PlantState};

/// A field that differs: its name and the two values, printed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Difference {
    /// The field (`magic`, `seq`, `x[0]`, ...).
    pub field: String,
    /// The first message's value.
    pub a: String,
    /// The second's.
    pub b: String,
}

impl core::fmt::Display for Difference {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {} against {}", self.field, self.a, self.b)
    }
}

/// A float printed exactly, with its bits where the shortest form does not tell two apart.
fn real(v: f64, other: f64) -> String {
    if format!("{v:?}") == format!("{other:?}") {
        format!("{v:?} (bits {:#018x})", v.to_bits())
    } else {
        format!("{v:?}")
    }
}

/// The header's fields in wire order: (name, value a, value b) of the first that differs.
fn header_difference(a: &Header, b: &Header) -> Option<Difference> {
    let d = |field: &str, x: String, y: String| {
        Some(Difference {
            field: field.to_string(),
            a: x,
            b: y,
        })
    };
    if a.magic != b.magic {
        return d(
            "magic",
            format!("{:#010x}", a.magic),
            format!("{:#010x}", b.magic),
        );
    }
    if a.version != b.version {
        return d("version", a.version.to_string(), b.version.to_string());
    }
    if a.system != b.system {
        let s = |id: u16| format!("{} (id {id})", Value::System(id));
        return d("system", s(a.system), s(b.system));
    }
    if a.seq != b.seq {
        return d("seq", a.seq.to_string(), b.seq.to_string());
    }
    if a.sim_time_ns != b.sim_time_ns {
        return d(
            "sim_time_ns",
            a.sim_time_ns.to_string(),
            b.sim_time_ns.to_string(),
        );
    }
    None
}

/// The first field in which two commands differ (`u` by its bits).
pub(super) fn command_difference(a: &Command, b: &Command) -> Option<Difference> {
    if let Some(d) = header_difference(&a.header, &b.header) {
        return Some(d);
    }
    let kind = |k: u32| format!("{} ({k})", super::kind_name(k));
    let (field, x, y) = if a.kind != b.kind {
        ("kind", kind(a.kind), kind(b.kind))
    } else if a.reserved != b.reserved {
        ("reserved", a.reserved.to_string(), b.reserved.to_string())
    } else if a.u.to_bits() != b.u.to_bits() {
        ("u", real(a.u, b.u), real(b.u, a.u))
    } else {
        return None;
    };
    Some(Difference {
        field: field.to_string(),
        a: x,
        b: y,
    })
}

/// The first field in which two states differ (every entry of `x` by its bits).
pub(super) fn state_difference(a: &PlantState, b: &PlantState) -> Option<Difference> {
    if let Some(d) = header_difference(&a.header, &b.header) {
        return Some(d);
    }
    let (field, x, y) = if a.dim != b.dim {
        ("dim".to_string(), a.dim.to_string(), b.dim.to_string())
    } else if a.flags != b.flags {
        (
            "flags".to_string(),
            format!("{:#x}", a.flags),
            format!("{:#x}", b.flags),
        )
    } else if let Some(i) = (0..MAX_STATE_DIM).find(|&i| a.x[i].to_bits() != b.x[i].to_bits()) {
        (
            format!("x[{i}]"),
            real(a.x[i], b.x[i]),
            real(b.x[i], a.x[i]),
        )
    } else {
        return None;
    };
    Some(Difference { field, a: x, b: y })
}

#[cfg(test)]
mod tests {
    use super::*;
    use zonoreach_contract::ipc::SystemId;

    #[test]
    fn every_field_is_compared_and_named() {
        let s = PlantState {
            header: Header::new(SystemId::DoubleIntegrator, 3, 30),
            dim: 2,
            flags: 0,
            x: [1.0, 0.0, 0.0, 0.0],
        };
        assert_eq!(state_difference(&s, &s), None);
        let mut t = s;
        t.x[1] = -0.0;
        let d = state_difference(&s, &t).unwrap();
        assert_eq!(d.field, "x[1]");
        assert_eq!(d.a, "0.0");
        assert_eq!(d.b, "-0.0");
        t = s;
        t.header.system = 4;
        let d = state_difference(&s, &t).unwrap();
        assert_eq!(
            (d.field.as_str(), d.b.as_str()),
            ("system", "dubins (id 4)")
        );
        let c = Command {
            header: s.header,
            kind: 0,
            reserved: 0,
            u: 1.0,
        };
        let mut e = c;
        e.kind = 2;
        let d = command_difference(&c, &e).unwrap();
        assert_eq!((d.field.as_str(), d.b.as_str()), ("kind", "hold (2)"));
        e = c;
        e.u = f64::from_bits(1.0f64.to_bits() + 1);
        assert_eq!(command_difference(&c, &e).unwrap().field, "u");
        e = c;
        e.header.magic ^= 1;
        assert_eq!(command_difference(&c, &e).unwrap().a, "0x4843525a");
    }
}
