//! A run's trajectory as the reports keep it, for any state dimension: the dimension-free rows,
//! the FRS polygons and the trajectory's hash (`trajectory_sha256`), one definition for the
//! controller process, `simulate` and `run`.

use crate::closed_loop::{self, Record};
use sha2::{Digest, Sha256};
use zonoreach_core::Vector;

/// One row of a trajectory, for any state dimension (n <= 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// State (first `n` entries).
    pub x: [f64; 4],
    /// Command applied from t.
    pub u: f64,
    /// Intermediate target.
    pub x_int: [f64; 4],
    /// V at the state.
    pub value: f64,
    /// Replan flag.
    pub replan: bool,
    /// Whether a command was applied at this row (false on the final row).
    pub commanded: bool,
}

/// An FRS (the one holding x_int) at one replan, projected on the first two state axes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrsSnapshot {
    /// Replan time (s).
    pub t: f64,
    /// Polygon vertices in order.
    pub polygon: Vec<[f64; 2]>,
}

/// Vertices of a zonotope projected on axes 0 and 1 (centre c, generators g), in order.
#[must_use]
pub fn polygon_2d(c: [f64; 2], gens: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut g: Vec<[f64; 2]> = gens
        .iter()
        .filter(|v| v[0] != 0.0 || v[1] != 0.0)
        .map(|&v| {
            if v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0) {
                [-v[0], -v[1]]
            } else {
                v
            }
        })
        .collect();
    g.sort_by(|a, b| a[1].atan2(a[0]).total_cmp(&b[1].atan2(b[0])));
    let mut p = [c[0], c[1]];
    for v in &g {
        p[0] -= v[0];
        p[1] -= v[1];
    }
    let mut out = Vec::with_capacity(2 * g.len() + 1);
    out.push(p);
    for sign in [2.0, -2.0] {
        for v in &g {
            p[0] += sign * v[0];
            p[1] += sign * v[1];
            out.push(p);
        }
    }
    out
}

/// The dimension-free rows of a log.
#[must_use]
pub fn rows_of<V: Vector>(records: &[Record<V>]) -> Vec<Row> {
    let arr = |v: V| {
        let mut a = [0.0; 4];
        for i in 0..V::DIM {
            a[i] = v[i];
        }
        a
    };
    records
        .iter()
        .map(|r| Row {
            t: r.t,
            x: arr(r.x),
            u: r.u,
            x_int: arr(r.x_int),
            value: r.value,
            replan: r.replan,
            commanded: r.source.is_some(),
        })
        .collect()
}

/// The trajectory's exact bytes, hashed as `trajectory_sha256`: for every row, in order, the
/// little-endian f64 bytes of t, the `n` state components, u, the `n` intermediate-target
/// components, V and the replan flag (1.0 or 0.0). NaN values hash as their bit patterns. One
/// definition for `simulate`, `run` in lockstep and `run` in realtime (the plant's rows).
#[must_use]
pub fn trajectory_bytes(rows: &[Row], n: usize) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(rows.len() * 8 * (4 + 2 * n));
    for r in rows {
        let mut put = |v: f64| bytes.extend_from_slice(&v.to_le_bytes());
        put(r.t);
        for &x in &r.x[..n] {
            put(x);
        }
        put(r.u);
        for &x in &r.x_int[..n] {
            put(x);
        }
        put(r.value);
        put(if r.replan { 1.0 } else { 0.0 });
    }
    bytes
}

/// SHA-256 (hex) of bytes.
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The FRS snapshots of a log as polygons.
#[must_use]
pub fn frs_snapshots(frs: &[closed_loop::FrsRaw]) -> Vec<FrsSnapshot> {
    frs.iter()
        .map(|(t, c, g, len)| FrsSnapshot {
            t: *t,
            polygon: polygon_2d(*c, &g[..*len]),
        })
        .collect()
}
