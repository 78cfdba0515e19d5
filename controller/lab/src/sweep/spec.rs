//! The `--starts`, `--seeds` and `--policy` settings: [`StartsSpec`], [`SeedsSpec`] and
//! [`PolicySpec`], parsed and checked.

use super::error::{MAX_SEED, SweepError, seeds_err, starts_err};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use zonoreach_contract::scenario::SystemKind;
use zonoreach_runtime::harness::PolicyChoice;

/// A finite number of a `--starts` spec.
fn number(s: &str) -> Result<f64, SweepError> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| starts_err(format!("'{}' is not a number", s.trim())))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(starts_err(format!("'{}' is not finite", s.trim())))
    }
}

/// A count of a `--starts` spec (grid points, random starts): an integer >= 1.
fn count(s: &str, what: &str) -> Result<usize, SweepError> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| starts_err(format!("{what} '{}' is not an unsigned integer", s.trim())))?;
    if n == 0 {
        return Err(starts_err(format!("{what} is 0; it must be at least 1")));
    }
    Ok(n)
}

/// `LO,HI` of an axis (LO <= HI, both finite).
fn bounds(lo: &str, hi: &str, axis: usize) -> Result<(f64, f64), SweepError> {
    let (lo, hi) = (number(lo)?, number(hi)?);
    if lo > hi {
        return Err(starts_err(format!(
            "axis {axis}: LO {lo:?} is larger than HI {hi:?}"
        )));
    }
    Ok((lo, hi))
}

/// The axes of a spec, `;`-separated, none empty.
fn axes(rest: &str) -> Result<Vec<&str>, SweepError> {
    let axes: Vec<&str> = rest.split(';').collect();
    if let Some(i) = axes.iter().position(|a| a.trim().is_empty()) {
        return Err(starts_err(format!("axis {i} is empty")));
    }
    Ok(axes)
}

/// The `--starts` setting.
#[derive(Debug, Clone, PartialEq)]
pub enum StartsSpec {
    /// `x0`: the scenario's x0 (with the `--set`s) only.
    X0,
    /// `grid:LO,HI,N;...`: per axis N evenly spaced values from LO to HI inclusive (N = 1: LO).
    Grid(Vec<(f64, f64, usize)>),
    /// `values:a,b,c;d,e`: per axis a list.
    Values(Vec<Vec<f64>>),
    /// `random:N:LO,HI;...`: N starts uniform in the box (ChaCha8 seeded by `--start-seed`).
    Random {
        /// The number of starts.
        n: usize,
        /// Per axis (LO, HI).
        bounds: Vec<(f64, f64)>,
    },
}

impl StartsSpec {
    /// Parses a `--starts` value (syntax and numbers; the axis count is [`Self::check_dim`]'s).
    ///
    /// # Errors
    /// [`SweepError::Starts`] saying what is wrong.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let spec = spec.trim();
        if spec == "x0" {
            return Ok(Self::X0);
        }
        if let Some(rest) = spec.strip_prefix("grid:") {
            let mut out = Vec::new();
            for (i, a) in axes(rest)?.into_iter().enumerate() {
                let p: Vec<&str> = a.split(',').collect();
                let [lo, hi, n] = p[..] else {
                    return Err(starts_err(format!(
                        "grid axis {i} is '{a}'; a grid axis is LO,HI,N (three values)"
                    )));
                };
                let (lo, hi) = bounds(lo, hi, i)?;
                out.push((lo, hi, count(n, &format!("grid axis {i}: N"))?));
            }
            return Ok(Self::Grid(out));
        }
        if let Some(rest) = spec.strip_prefix("values:") {
            let mut out = Vec::new();
            for a in axes(rest)? {
                out.push(a.split(',').map(number).collect::<Result<Vec<_>, _>>()?);
            }
            return Ok(Self::Values(out));
        }
        if let Some(rest) = spec.strip_prefix("random:") {
            let Some((n, boxes)) = rest.split_once(':') else {
                return Err(starts_err(format!(
                    "'{spec}' has no box; use random:N:LO,HI;LO,HI"
                )));
            };
            let n = count(n, "random: N")?;
            let mut out = Vec::new();
            for (i, a) in axes(boxes)?.into_iter().enumerate() {
                let p: Vec<&str> = a.split(',').collect();
                let [lo, hi] = p[..] else {
                    return Err(starts_err(format!(
                        "random axis {i} is '{a}'; a box axis is LO,HI (two values)"
                    )));
                };
                out.push(bounds(lo, hi, i)?);
            }
            return Ok(Self::Random { n, bounds: out });
        }
        Err(starts_err(format!(
            "'{spec}' is not a start set; use x0, grid:LO,HI,N;LO,HI,N, values:a,b,c;d,e or \
             random:N:LO,HI;LO,HI (one ';'-separated part per state axis)"
        )))
    }

    /// The number of axes (`None` for `x0`).
    #[must_use]
    pub fn axes(&self) -> Option<usize> {
        match self {
            Self::X0 => None,
            Self::Grid(a) => Some(a.len()),
            Self::Values(a) => Some(a.len()),
            Self::Random { bounds, .. } => Some(bounds.len()),
        }
    }

    /// Checks that the spec has one axis per state dimension of `system`.
    ///
    /// # Errors
    /// [`SweepError::Starts`] naming both counts.
    pub fn check_dim(&self, system: SystemKind) -> Result<(), SweepError> {
        match self.axes() {
            Some(a) if a != system.dim() => Err(starts_err(format!(
                "{a} {} given but the {} state has {} (one ';'-separated part per axis)",
                if a == 1 { "axis" } else { "axes" },
                system.name(),
                system.dim()
            ))),
            _ => Ok(()),
        }
    }

    /// The number of starts (saturating).
    #[must_use]
    pub fn count(&self) -> u64 {
        let len = |n: usize| u64::try_from(n).unwrap_or(u64::MAX);
        match self {
            Self::X0 => 1,
            Self::Grid(a) => a
                .iter()
                .fold(1, |acc, &(_, _, n)| acc.saturating_mul(len(n))),
            Self::Values(a) => a.iter().fold(1, |acc, v| acc.saturating_mul(len(v.len()))),
            Self::Random { n, .. } => len(*n),
        }
    }

    /// The starts, in order (a product has its first axis slowest); `x0` is the scenario's
    /// x0, `seed` seeds the random draws.
    #[must_use]
    pub fn starts(&self, x0: &[f64], seed: u64) -> Vec<Vec<f64>> {
        match self {
            Self::X0 => vec![x0.to_vec()],
            Self::Grid(a) => product(
                &a.iter()
                    .map(|&(lo, hi, n)| {
                        if n == 1 {
                            return vec![lo];
                        }
                        (0..n)
                            .map(|i| {
                                // Exact at both ends: t = 0 gives LO, t = 1 gives HI.
                                let t = i as f64 / (n - 1) as f64;
                                lo * (1.0 - t) + hi * t
                            })
                            .collect()
                    })
                    .collect::<Vec<_>>(),
            ),
            Self::Values(a) => product(a),
            Self::Random { n, bounds } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..*n)
                    .map(|_| {
                        bounds
                            .iter()
                            .map(|&(lo, hi)| {
                                let t: f64 = rng.random();
                                lo + (hi - lo) * t
                            })
                            .collect()
                    })
                    .collect()
            }
        }
    }
}

/// The product of per-axis value lists, the first axis slowest.
fn product(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for values in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

/// The `--seeds` setting.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SeedsSpec {
    /// `N`: seeds 0..N-1.
    Count(u64),
    /// `A..B`: seeds A to B-1.
    Range(u64, u64),
    /// `3,7,11`: these seeds.
    List(Vec<u64>),
}

/// One seed of `--seeds`.
fn seed(s: &str) -> Result<u64, SweepError> {
    let s = s.trim();
    s.parse()
        .map_err(|_| seeds_err(format!("'{s}' is not an unsigned integer")))
}

fn check_seed_max(largest: u64) -> Result<(), SweepError> {
    if largest > MAX_SEED {
        return Err(seeds_err(format!(
            "seed {largest} is larger than {MAX_SEED}, the largest plant.seed (a TOML integer)"
        )));
    }
    Ok(())
}

impl SeedsSpec {
    /// Parses a `--seeds` value: `N`, `A..B` or a list `a,b,c`.
    ///
    /// # Errors
    /// [`SweepError::Seeds`] saying what is wrong.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let spec = spec.trim();
        if let Some((a, b)) = spec.split_once("..") {
            let (a, b) = (seed(a)?, seed(b)?);
            if a >= b {
                return Err(seeds_err(format!(
                    "the range {a}..{b} is empty (A..B is A to B-1)"
                )));
            }
            check_seed_max(b - 1)?;
            return Ok(Self::Range(a, b));
        }
        if spec.contains(',') {
            let list = spec.split(',').map(seed).collect::<Result<Vec<_>, _>>()?;
            check_seed_max(list.iter().copied().max().unwrap_or(0))?;
            return Ok(Self::List(list));
        }
        let n = seed(spec)?;
        if n == 0 {
            return Err(seeds_err(
                "0 seeds; give N >= 1 (seeds 0..N-1), A..B or a list a,b,c",
            ));
        }
        check_seed_max(n - 1)?;
        Ok(Self::Count(n))
    }

    /// The number of seeds.
    #[must_use]
    pub fn count(&self) -> u64 {
        match self {
            Self::Count(n) => *n,
            Self::Range(a, b) => b - a,
            Self::List(l) => u64::try_from(l.len()).unwrap_or(u64::MAX),
        }
    }

    /// The seeds, in order.
    #[must_use]
    pub fn seeds(&self) -> Vec<u64> {
        match self {
            Self::Count(n) => (0..*n).collect(),
            Self::Range(a, b) => (*a..*b).collect(),
            Self::List(l) => l.clone(),
        }
    }
}

/// One `--policy` value: a policy name and its own overrides, `name@key=value@key=value`,
/// optionally named: `LABEL:name@...` (a label of letters, digits, `-` and `_`).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySpec {
    /// The label given before a `:`, else the whole spec: the policy's name in every output.
    pub label: String,
    /// The policy.
    pub choice: PolicyChoice,
    /// Its overrides (`key=value`), applied after the sweep's `--set`s.
    pub overrides: Vec<String>,
}

impl PolicySpec {
    /// Parses a `--policy` value (the name must exist; each override must be `key=value`).
    ///
    /// # Errors
    /// [`SweepError::Policy`] naming the spec.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::Policy {
            spec: spec.to_string(),
            message,
        };
        let whole = spec.trim();
        let (label, body) = match whole.split_once(':') {
            Some((l, rest))
                if !l.is_empty()
                    && l.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
            {
                (l, rest)
            }
            _ => (whole, whole),
        };
        let mut parts = body.split('@');
        let name = parts.next().unwrap_or("").trim();
        let choice = PolicyChoice::parse(name).map_err(|e| bad(e.to_string()))?;
        let mut overrides = Vec::new();
        for o in parts {
            let o = o.trim();
            match o.split_once('=') {
                Some((k, _)) if !k.trim().is_empty() => overrides.push(o.to_string()),
                _ => {
                    return Err(bad(format!(
                        "'{o}' is not an override; write NAME@key=value@key=value, e.g. \
                         zonoreach@zonoreach.brt.backend=exact"
                    )));
                }
            }
        }
        Ok(Self {
            label: label.to_string(),
            choice,
            overrides,
        })
    }
}
