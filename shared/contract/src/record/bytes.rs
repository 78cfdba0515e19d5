//! The messages' bytes as the contract lays them out (little-endian, `repr(C)`), and back.

use crate::ipc::{Command, Header, MAX_STATE_DIM, PlantState, RunDescription};

fn header_bytes(h: &Header, out: &mut Vec<u8>) {
    out.extend_from_slice(&h.magic.to_le_bytes());
    out.extend_from_slice(&h.version.to_le_bytes());
    out.extend_from_slice(&h.system.to_le_bytes());
    out.extend_from_slice(&h.seq.to_le_bytes());
    out.extend_from_slice(&h.sim_time_ns.to_le_bytes());
}

/// A state's bytes as the contract lays them out.
#[must_use]
pub fn state_bytes(s: &PlantState) -> Vec<u8> {
    let mut b = Vec::with_capacity(64);
    header_bytes(&s.header, &mut b);
    b.extend_from_slice(&s.dim.to_le_bytes());
    b.extend_from_slice(&s.flags.to_le_bytes());
    for v in s.x {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// A command's bytes as the contract lays them out.
#[must_use]
pub fn command_bytes(c: &Command) -> Vec<u8> {
    let mut b = Vec::with_capacity(40);
    header_bytes(&c.header, &mut b);
    b.extend_from_slice(&c.kind.to_le_bytes());
    b.extend_from_slice(&c.reserved.to_le_bytes());
    b.extend_from_slice(&c.u.to_le_bytes());
    b
}

/// A run description's bytes as the contract lays them out.
#[must_use]
pub fn description_bytes(d: &RunDescription) -> Vec<u8> {
    let mut b = Vec::with_capacity(144);
    header_bytes(&d.header, &mut b);
    for v in [d.role, d.mode, d.dim, d.reserved] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&d.dt_ns.to_le_bytes());
    for v in [d.dt, d.u_min, d.u_max] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in d.params.iter().chain(&d.x0) {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// Little-endian fields read in order from a message's bytes.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.0[..N]);
        self.0 = &self.0[N..];
        out
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn header(&mut self) -> Header {
        Header {
            magic: self.u32(),
            version: self.u16(),
            system: self.u16(),
            seq: self.u64(),
            sim_time_ns: self.u64(),
        }
    }
}

/// A state from its contract bytes (`None` unless exactly 64 bytes).
#[must_use]
pub fn parse_state(b: &[u8]) -> Option<PlantState> {
    (b.len() == 64).then(|| {
        let mut f = Fields(b);
        PlantState {
            header: f.header(),
            dim: f.u32(),
            flags: f.u32(),
            x: core::array::from_fn::<f64, MAX_STATE_DIM, _>(|_| f.f64()),
        }
    })
}

/// A command from its contract bytes (`None` unless exactly 40 bytes).
#[must_use]
pub fn parse_command(b: &[u8]) -> Option<Command> {
    (b.len() == 40).then(|| {
        let mut f = Fields(b);
        Command {
            header: f.header(),
            kind: f.u32(),
            reserved: f.u32(),
            u: f.f64(),
        }
    })
}

/// A run description from its contract bytes (`None` unless exactly 144 bytes).
#[must_use]
pub fn parse_description(b: &[u8]) -> Option<RunDescription> {
    (b.len() == 144).then(|| {
        let mut f = Fields(b);
        RunDescription {
            header: f.header(),
            role: f.u32(),
            mode: f.u32(),
            dim: f.u32(),
            reserved: f.u32(),
            dt_ns: f.u64(),
            dt: f.f64(),
            u_min: f.f64(),
            u_max: f.f64(),
            params: core::array::from_fn(|_| f.f64()),
            x0: core::array::from_fn(|_| f.f64()),
        }
    })
}
