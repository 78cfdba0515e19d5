//! `zonoreach brt`: solve one local BRT and report it (for checking the solver against other
//! toolboxes).

use clap::{Args, ValueEnum};
use glam::{DVec2, DVec3};
use serde_json::{Value, json};
use std::error::Error;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;
use zonoreach_core::hj::Real;
use zonoreach_core::hj::{
    BrtProblem, EarlyStop, SolverSettings, TimeIntegrator, TubeMembership, UpwindScheme,
};
use zonoreach_core::{
    DoubleIntegrator, DubinsCar, Dynamics, InputBox, LinearModel, Matrix, Pendulum,
    PendulumGravity, Vector,
};
use zonoreach_lab::npy;
use zonoreach_runtime::harness::{GridBrt, grid_brt_in};

/// A system of the paper whose linearisation defines the BRT's dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SystemArg {
    /// Eq. (22), |u| <= 1.
    DoubleIntegrator,
    /// Eq. (24) with gravity at the rod's centre of mass, |T| <= 2.
    Pendulum,
    /// Eq. (24) as printed, |T| <= 2.
    PendulumAsPrinted,
    /// Eq. (25), V = 1, |u| <= 1.
    Dubins,
}

/// Spatial scheme names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SchemeArg {
    /// First-order upwind.
    FirstOrder,
    /// ENO2.
    Eno2,
    /// WENO5.
    Weno5,
}

/// Time integrator names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Forward Euler.
    Rk1,
    /// TVD RK2.
    Rk2,
    /// TVD RK3.
    Rk3,
}

/// The grid solver's real type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// Double precision.
    F64,
    /// Single precision (the policy's default, `zonoreach.brt.precision`).
    F32,
}

/// Arguments of `zonoreach brt`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach brt --system double-integrator --at=0,0 --target=0,0 --radius 0.05 --lo=-1,-1 --hi 1,1 --nodes 101 --horizon 1 --dump values.npy\n  zonoreach brt --system dubins --at=0,0,0 --target=0,0,0 --radius 0.2 --lo=-1,-1,-3.2 --hi 1,1,3.2 --nodes 31 --horizon 0.5 --json"
)]
pub struct BrtArgs {
    /// A system of the paper, linearised at --at (and --u0). Alternatively give --a, --b, --e,
    /// --u-min and --u-max.
    #[arg(long, value_enum)]
    system: Option<SystemArg>,
    /// Linearisation state, comma-separated (with --system).
    #[arg(long, allow_hyphen_values = true)]
    at: Option<Coords>,
    /// Linearisation input (with --system).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    u0: f64,
    /// Explicit A, row-major: rows separated by ';', entries by ',' (e.g. "0,1;0,0").
    #[arg(long, allow_hyphen_values = true)]
    a: Option<String>,
    /// Explicit B (one input), comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    b: Option<Coords>,
    /// Explicit E, comma-separated (default zero).
    #[arg(long, allow_hyphen_values = true)]
    e: Option<Coords>,
    /// Explicit input lower bound.
    #[arg(long, allow_hyphen_values = true)]
    u_min: Option<f64>,
    /// Explicit input upper bound.
    #[arg(long, allow_hyphen_values = true)]
    u_max: Option<f64>,
    /// Target centre c, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    target: Coords,
    /// Target radius r > 0 (l(x) = ||x - c|| - r).
    #[arg(long)]
    radius: f64,
    /// Lower corner of the grid box, comma-separated (write --lo=-1,-1 for negative numbers).
    #[arg(long, allow_hyphen_values = true)]
    lo: Coords,
    /// Upper corner of the grid box, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    hi: Coords,
    /// Nodes per axis: at least 5 with weno5 (the default), 3 with eno2, 2 with first-order; at
    /// most the grid's capacity of 68 921 nodes in all (262 per axis in 2-D, 41 in 3-D).
    #[arg(long)]
    nodes: usize,
    /// Horizon T (s).
    #[arg(long)]
    horizon: f64,
    /// Spatial scheme.
    #[arg(long, value_enum, default_value_t = SchemeArg::Weno5)]
    scheme: SchemeArg,
    /// Time integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Rk3)]
    integrator: IntegratorArg,
    /// CFL number in (0, 1].
    #[arg(long, default_value_t = 0.75)]
    cfl: f64,
    /// Solve this many times (1 to 1000) and report the median as `solve_ms` (for an even
    /// count the upper of the two middle times; every time in `solve_ms_all`); the values are
    /// those of the last solve (every solve gives the same).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: u32,
    /// The real type of the grid's arrays and kernel (the box, the CFL step and the queries are
    /// f64 either way).
    #[arg(long, value_enum, default_value_t = PrecisionArg::F64)]
    precision: PrecisionArg,
    /// A periodic axis (repeatable): it spans one period hi - lo.
    #[arg(long)]
    periodic: Vec<usize>,
    /// The robust game: the disturbance box's lower corner on the state derivative
    /// (x' = A x + B u + E + w), comma-separated; with --disturbance-hi.
    #[arg(long, allow_hyphen_values = true, requires = "disturbance_hi")]
    disturbance_lo: Option<Coords>,
    /// The disturbance box's upper corner.
    #[arg(long, allow_hyphen_values = true, requires = "disturbance_lo")]
    disturbance_hi: Option<Coords>,
    /// Stop early once the value at this state is <= --stop-threshold.
    #[arg(long, allow_hyphen_values = true)]
    stop_at: Option<Coords>,
    /// Threshold for --stop-at.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    stop_threshold: f64,
    /// A state to query (repeatable): value, gradient and control of eq. (21).
    #[arg(long, allow_hyphen_values = true)]
    query: Vec<Coords>,
    /// Write the final value array as NumPy .npy (C order, float64 whatever --precision,
    /// axis 0 = state 0).
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// A comma-separated list of numbers, e.g. `0.5,0.25`.
#[derive(Debug, Clone, PartialEq)]
pub struct Coords(pub Vec<f64>);

impl std::str::FromStr for Coords {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_vec(s).map(Coords)
    }
}

impl std::ops::Deref for Coords {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

/// Removes a temporary file when dropped, unless disarmed (`.0 = None`).
struct TmpGuard(Option<PathBuf>);

impl Drop for TmpGuard {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let _ = std::fs::remove_file(p);
        }
    }
}

fn parse_vec(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            t.parse::<f64>()
                .map_err(|_| format!("'{t}' is not a number (in '{s}')"))
        })
        .collect()
}

fn parse_matrix(s: &str) -> Result<Vec<Vec<f64>>, String> {
    s.split(';').map(parse_vec).collect()
}

fn need_dim(what: &str, v: &[f64], n: usize) -> Result<(), String> {
    if v.len() == n {
        Ok(())
    } else {
        Err(format!(
            "{what} has {} entries but the state has {n}",
            v.len()
        ))
    }
}

fn vec_of<V: Vector>(v: &[f64]) -> V {
    V::from_fn(|i| v[i])
}

/// The dynamics of the BRT: a system's linearisation or the explicit model.
fn linear_model<V: Vector>(args: &BrtArgs) -> Result<(LinearModel<V>, InputBox), Box<dyn Error>>
where
    V::Matrix: Matrix<V>,
{
    let n = V::DIM;
    if let Some(system) = args.system {
        if args.a.is_some() || args.b.is_some() || args.e.is_some() {
            return Err("give either --system or --a/--b/--e, not both".into());
        }
        let at = args
            .at
            .as_ref()
            .ok_or("--system needs --at (the linearisation state)")?;
        need_dim("--at", at, n)?;
        return system_model::<V>(system, at, args.u0);
    }
    let a = parse_matrix(
        args.a
            .as_deref()
            .ok_or("give --system, or --a, --b, --u-min and --u-max")?,
    )?;
    if a.len() != n || a.iter().any(|r| r.len() != n) {
        return Err(format!("--a must be {n} x {n} (rows separated by ';')").into());
    }
    let b = args.b.as_ref().ok_or("--a needs --b")?;
    need_dim("--b", b, n)?;
    let e = args
        .e
        .as_ref()
        .map_or_else(|| vec![0.0; n], |c| c.0.clone());
    need_dim("--e", &e, n)?;
    let (lo, hi) = (
        args.u_min.ok_or("--a needs --u-min")?,
        args.u_max.ok_or("--a needs --u-max")?,
    );
    let input = InputBox::new(lo, hi)?;
    let am = <V::Matrix as Matrix<V>>::from_fn(|r, c| a[r][c]);
    Ok((
        LinearModel {
            a: am,
            b: vec_of(b),
            e: vec_of(&e),
        },
        input,
    ))
}

fn system_model<V: Vector>(
    system: SystemArg,
    at: &[f64],
    u0: f64,
) -> Result<(LinearModel<V>, InputBox), Box<dyn Error>> {
    // Convert through the concrete types of each system; the dimension was checked by the caller.
    fn cast2<V: Vector>(m: LinearModel<DVec2>) -> Result<LinearModel<V>, Box<dyn Error>> {
        if V::DIM != 2 {
            return Err("this system has a 2-D state".into());
        }
        Ok(LinearModel {
            a: <V::Matrix as Matrix<V>>::from_fn(|r, c| Matrix::<DVec2>::get(&m.a, r, c)),
            b: V::from_fn(|i| m.b[i]),
            e: V::from_fn(|i| m.e[i]),
        })
    }
    fn cast3<V: Vector>(m: LinearModel<DVec3>) -> Result<LinearModel<V>, Box<dyn Error>> {
        if V::DIM != 3 {
            return Err("this system has a 3-D state".into());
        }
        Ok(LinearModel {
            a: <V::Matrix as Matrix<V>>::from_fn(|r, c| Matrix::<DVec3>::get(&m.a, r, c)),
            b: V::from_fn(|i| m.b[i]),
            e: V::from_fn(|i| m.e[i]),
        })
    }
    match system {
        SystemArg::DoubleIntegrator => {
            let d = DoubleIntegrator::default();
            Ok((
                cast2(d.linearize(DVec2::new(at[0], at[1]), u0)?)?,
                d.input_box(),
            ))
        }
        SystemArg::Pendulum | SystemArg::PendulumAsPrinted => {
            let g = if system == SystemArg::Pendulum {
                PendulumGravity::CentreOfMass
            } else {
                PendulumGravity::AsPrinted
            };
            let d = Pendulum::paper(g);
            Ok((
                cast2(d.linearize(DVec2::new(at[0], at[1]), u0)?)?,
                d.input_box(),
            ))
        }
        SystemArg::Dubins => {
            let d = DubinsCar::default();
            Ok((
                cast3(d.linearize(DVec3::new(at[0], at[1], at[2]), u0)?)?,
                d.input_box(),
            ))
        }
    }
}

fn state_dim(args: &BrtArgs) -> Result<usize, String> {
    let n = match args.system {
        Some(SystemArg::Dubins) => 3,
        Some(_) => 2,
        None => args.lo.len(),
    };
    if n != 2 && n != 3 {
        return Err(format!(
            "the BRT grid supports 2-D and 3-D states; --lo has {n} entries"
        ));
    }
    Ok(n)
}

/// The BRT problem of the arguments, every dimension and box checked.
fn brt_problem<V: Vector>(args: &BrtArgs) -> Result<BrtProblem<V>, Box<dyn Error>> {
    let n = V::DIM;
    need_dim("--target", &args.target, n)?;
    need_dim("--lo", &args.lo, n)?;
    need_dim("--hi", &args.hi, n)?;
    for q in &args.query {
        need_dim("--query", q, n)?;
    }
    let mut periodic = [false; 3];
    for &axis in &args.periodic {
        if axis >= n {
            return Err(format!("--periodic {axis}: the state has axes 0..{}", n - 1).into());
        }
        periodic[axis] = true;
    }
    let early_stop = match &args.stop_at {
        Some(x) => {
            need_dim("--stop-at", x, n)?;
            Some(EarlyStop {
                state: vec_of::<V>(x),
                threshold: args.stop_threshold,
            })
        }
        None => None,
    };
    let (model, input) = linear_model::<V>(args)?;
    Ok(BrtProblem {
        model,
        input,
        target_center: vec_of(&args.target),
        target_radius: args.radius,
        horizon: args.horizon,
        lo: vec_of(&args.lo),
        hi: vec_of(&args.hi),
        periodic,
        early_stop,
        disturbance: match (&args.disturbance_lo, &args.disturbance_hi) {
            (Some(lo), Some(hi)) => {
                need_dim("--disturbance-lo", lo, n)?;
                need_dim("--disturbance-hi", hi, n)?;
                if let Some(i) =
                    (0..n).find(|&i| lo[i].partial_cmp(&hi[i]).is_none_or(|o| o.is_gt()))
                {
                    return Err(format!(
                        "--disturbance-lo / --disturbance-hi: not a box, lo[{i}] = {:?} is not at \
                         most hi[{i}] = {:?}",
                        lo[i], hi[i]
                    )
                    .into());
                }
                Some((vec_of::<V>(lo), vec_of::<V>(hi)))
            }
            _ => None,
        },
    })
}

/// The solver settings of the arguments: scheme, integrator, CFL number.
fn solver_settings(args: &BrtArgs) -> SolverSettings {
    SolverSettings {
        scheme: match args.scheme {
            SchemeArg::FirstOrder => UpwindScheme::FirstOrder,
            SchemeArg::Eno2 => UpwindScheme::Eno2,
            SchemeArg::Weno5 => UpwindScheme::Weno5,
        },
        integrator: match args.integrator {
            IntegratorArg::Rk1 => TimeIntegrator::Rk1,
            IntegratorArg::Rk2 => TimeIntegrator::Rk2,
            IntegratorArg::Rk3 => TimeIntegrator::Rk3,
        },
        cfl: args.cfl,
    }
}

/// What [`open_dump`] returns: the temporary path, its guard and the open file.
type OpenDump = (Option<PathBuf>, TmpGuard, Option<std::fs::File>);

/// The dump's temporary path, its guard and the open file (`None`s without --dump).
fn open_dump(args: &BrtArgs) -> Result<OpenDump, Box<dyn Error>> {
    // Open the dump's temporary file before solving so an unwritable path fails before any
    // work; it is renamed into place once complete (a failed write leaves nothing).
    let dump_tmp = args.dump.as_ref().map(|p| {
        let mut t = p.clone().into_os_string();
        t.push(".tmp");
        PathBuf::from(t)
    });
    // Whatever ends this function early (a solver error) removes the temporary file too.
    let guard = TmpGuard(dump_tmp.clone());
    let dump = match &dump_tmp {
        Some(tmp) => Some(std::fs::File::create(tmp).map_err(|e| {
            format!(
                "cannot write --dump {}: {e}",
                args.dump.as_ref().map_or(tmp.display(), |p| p.display())
            )
        })?),
        None => None,
    };
    Ok((dump_tmp, guard, dump))
}

/// The value, gradient, control and tube membership at each --query state.
fn query_values<V: Vector, T: Real>(solver: &GridBrt<V, T>, query: &[Coords]) -> Vec<Value> {
    let n = V::DIM;
    let mut queries = Vec::new();
    for q in query {
        let x: V = vec_of(q);
        match solver.query(x) {
            Ok(a) => queries.push(json!({
                "x": q.0,
                "value": a.value,
                "grad": (0..n).map(|i| a.grad[i]).collect::<Vec<_>>(),
                "u": a.control,
                "in_tube": a.membership == TubeMembership::InTube,
            })),
            Err(e) => queries.push(json!({ "x": q.0, "error": e.to_string() })),
        }
    }
    queries
}

/// Writes the value array as .npy into the temporary file and renames it into place.
fn write_dump<V: Vector, T: Real>(
    solver: &GridBrt<V, T>,
    shape: &[usize],
    file: std::fs::File,
    path: &std::path::Path,
    tmp: &std::path::Path,
) -> Result<(), Box<dyn Error>> {
    let mut w = BufWriter::new(file);
    let written = npy::write_f64(&mut w, shape, |f| solver.for_each_value(f))
        .and_then(|()| std::io::Write::flush(&mut w))
        .and_then(|()| w.get_ref().sync_all())
        .and_then(|()| std::fs::rename(tmp, path));
    if let Err(e) = written {
        return Err(format!(
            "cannot write --dump {}: {e}; nothing was written",
            path.display()
        )
        .into());
    }
    Ok(())
}

fn run_grid<V: Vector, T: Real>(args: &BrtArgs) -> Result<Value, Box<dyn Error>> {
    let n = V::DIM;
    let problem = brt_problem::<V>(args)?;
    let settings = solver_settings(args);
    let (dump_tmp, mut guard, dump) = open_dump(args)?;
    let mut solver = grid_brt_in::<V, T>(args.nodes)?;
    let mut times = Vec::with_capacity(args.repeat as usize);
    let mut report = None;
    for _ in 0..args.repeat {
        let t0 = Instant::now();
        report = Some(solver.solve(&problem, &settings)?);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let report = report.ok_or("--repeat must be at least 1")?;
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let solve_ms = sorted[sorted.len() / 2];
    let queries = query_values(&solver, &args.query);
    let shape: Vec<usize> = solver.nodes()[..n].to_vec();
    if let (Some(file), Some(path), Some(tmp)) = (dump, &args.dump, &dump_tmp) {
        write_dump(&solver, &shape, file, path, tmp)?;
        guard.0 = None;
    }
    Ok(json!({
        "nodes": shape,
        "lo": args.lo.0,
        "hi": args.hi.0,
        "scheme": settings.scheme.name(),
        "integrator": settings.integrator.name(),
        "cfl": settings.cfl,
        "precision": solver.precision().name(),
        "horizon": args.horizon,
        "steps": report.steps,
        "dt": report.dt,
        "time_reached": report.time,
        "stopped_early": report.stopped_early,
        "solve_ms": solve_ms,
        "solve_ms_all": times,
        "model": {
            "a": (0..n)
                .map(|r| (0..n).map(|c| problem.model.a.get(r, c)).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
            "b": (0..n).map(|r| problem.model.b[r]).collect::<Vec<_>>(),
            "e": (0..n).map(|r| problem.model.e[r]).collect::<Vec<_>>(),
            "u_min": problem.input.lo(),
            "u_max": problem.input.hi(),
        },
        "workspace_bytes": solver.workspace_bytes(),
        "queries": queries,
    }))
}

/// Runs `zonoreach brt`.
///
/// # Errors
/// Invalid arguments or a failed solve, with a message naming the cause.
pub fn run(args: &BrtArgs) -> Result<(), Box<dyn Error>> {
    let n = state_dim(args)?;
    let nodes = args.nodes;
    let summary = match (n, args.precision) {
        (2, PrecisionArg::F64) => run_grid::<DVec2, f64>(args),
        (2, PrecisionArg::F32) => run_grid::<DVec2, f32>(args),
        (_, PrecisionArg::F64) => run_grid::<DVec3, f64>(args),
        (_, PrecisionArg::F32) => run_grid::<DVec3, f32>(args),
    }?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "BRT solved: {} nodes per axis, {} + {}, CFL {:?}, {}, {} of {:.6} s to tau = {} s in {:.2} ms (workspace {} bytes)",
            nodes,
            summary["scheme"].as_str().unwrap_or(""),
            summary["integrator"].as_str().unwrap_or(""),
            args.cfl,
            summary["precision"].as_str().unwrap_or(""),
            zonoreach_lab::sweep::counted(
                usize::try_from(summary["steps"].as_u64().unwrap_or(0)).unwrap_or(usize::MAX),
                "step"
            ),
            summary["dt"].as_f64().unwrap_or(f64::NAN),
            summary["time_reached"],
            summary["solve_ms"].as_f64().unwrap_or(f64::NAN),
            summary["workspace_bytes"],
        );
        if let Some(qs) = summary["queries"].as_array() {
            for q in qs {
                println!("  query {q}");
            }
        }
        if let Some(path) = &args.dump {
            println!("  values written to {}", path.display());
        }
    }
    Ok(())
}
