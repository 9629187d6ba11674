//! `magbeads bench dipoles`: time the dipolar solvers on an interchange CSV (`bench generate`).

use crate::cli::{BenchDipolesArgs, BenchSolver, Format, Units};
use crate::input::{bad, parse_point, read_csv, refuse_close_pairs};
use magbeads_core::constants::MU0_OVER_4PI;
use magbeads_core::dipole::auto::uses_p3m;
use magbeads_core::dipole::{
    rel_rms, DipoleOutput, DipoleSolver, DirectSum, Ewald, OpenP3m, P3m, SolverChoice,
};
use magbeads_core::DVec3;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

/// Tightest `--accuracy` accepted (the Ewald reference itself is converged to about 1e-13).
const MIN_ACCURACY: f64 = 1e-12;
/// A tuning whose self-check is this many times worse than the target failed.
const MISSED_TARGET: f64 = 3.0;

/// Smallest periodic box edge accepted (metres or reduced units): the Ewald splitting's
/// powers of 1/L overflow double precision far below it.
const MIN_BOX: f64 = 1e-9;
/// Largest coordinate or box edge accepted.
const MAX_COORDINATE: f64 = 1e9;

/// Most timed evaluations of `--repeat`.
const MAX_REPEAT: usize = 1000;

/// Reads `x,y,z,mx,my,mz` rows; coincident dipoles (whose pair sum is singular) and a file of
/// zero moments (nothing to compute, no relative error) are errors.
fn read_dipoles(path: &Path) -> anyhow::Result<(Vec<DVec3>, Vec<DVec3>)> {
    let csv = read_csv(path, &["x", "y", "z", "mx", "my", "mz"])?;
    if csv.rows.len() < 2 {
        return Err(bad(format!(
            "{}: need at least two dipoles",
            path.display()
        )));
    }
    let (pos, mom): (Vec<DVec3>, Vec<DVec3>) = csv
        .rows
        .iter()
        .map(|r| (DVec3::new(r[0], r[1], r[2]), DVec3::new(r[3], r[4], r[5])))
        .unzip();
    // Coordinates beyond the range the solvers' arithmetic serves.
    if let Some(i) = pos
        .iter()
        .position(|p| p.abs().max_element() > MAX_COORDINATE)
    {
        return Err(bad(format!(
            "{}:{}: coordinates must lie within ±{MAX_COORDINATE:e}",
            path.display(),
            csv.lines[i]
        )));
    }
    let (lo, hi) = pos
        .iter()
        .fold((pos[0], pos[0]), |(a, b), p| (a.min(*p), b.max(*p)));
    // Coincident: nearer than 1e-12 of the configuration's extent (exactly equal in practice).
    let tiny = 1e-12 * (hi - lo).max_element();
    refuse_close_pairs(
        path,
        &csv,
        tiny.max(f64::MIN_POSITIVE),
        "dipoles",
        "the field of a point dipole is singular at its centre",
    )?;
    if mom.iter().all(|m| *m == DVec3::ZERO) {
        return Err(bad(format!(
            "{}: every moment is zero: no field, no force and no relative error to measure",
            path.display()
        )));
    }
    Ok((pos, mom))
}

/// What `--check` compares with.
fn reference_name(periodic: bool, n: usize) -> &'static str {
    match periodic {
        false => "exact direct sum",
        true if n <= 20_000 => "Ewald sum to ~1e-13",
        true => "P3M tuned 100x tighter (Ewald too slow above 20000 dipoles)",
    }
}

/// Exponent of the Ewald truncation errors for a relative accuracy target.
fn ewald_exponent(accuracy: f64) -> f64 {
    (-accuracy.ln() + 2.0).max(4.0)
}

/// Runs the subcommand: the options checked, the solver chosen and tuned, the evaluations
/// timed, the optional check against a reference and dump, then the report as text or JSON.
pub fn run(a: &BenchDipolesArgs) -> anyhow::Result<()> {
    let (pos, mom) = read_dipoles(&a.input)?;
    check_options(a)?;
    let prefactor = match a.units {
        Units::Si => MU0_OVER_4PI,
        Units::Reduced => 1.0,
    };
    let periodic = periodic_box(a, &pos)?;
    let kind = solver_kind(a.solver, periodic, pos.len())?;
    let tune_start = Instant::now();
    let mut tuned = tune(kind, periodic, prefactor, &pos, &mom, a.accuracy);
    let tuning = tune_start.elapsed().as_secs_f64();
    let worst_check = tuned
        .self_check
        .map(|f| f.max(tuned.self_check_field.unwrap_or(0.0)));
    if let Some(measured) = worst_check.filter(|m| *m > MISSED_TARGET * a.accuracy) {
        return Err(anyhow::anyhow!(
            "P3M could not reach --accuracy {:e}: its tuning self-check measured {measured:.3e}; P3M reaches about 1e-6 with open boundaries and 1e-9 periodic",
            a.accuracy
        ));
    }
    let mut out = DipoleOutput::default();
    let mut times = Vec::new();
    for _ in 0..a.repeat {
        let t = Instant::now();
        tuned.solver.compute(&pos, &mom, &mut out);
        times.push(t.elapsed().as_secs_f64());
    }
    if !(out.energy.is_finite() && out.force.iter().chain(&out.torque).all(|v| v.is_finite())) {
        return Err(anyhow::anyhow!(
            "the {} sum gave non-finite forces or energy for {}: check the units and the box",
            tuned.solver.name(),
            a.input.display()
        ));
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let measured = a
        .check
        .then(|| check_against_reference(periodic, prefactor, &pos, &mom, a.accuracy, &out));
    if let Some(dump) = &a.dump {
        write_dump(dump, &out)?;
    }
    let report = Report {
        n: pos.len(),
        kind,
        periodic: periodic.is_some(),
        median,
        repeat: a.repeat,
        tuning,
        tuned: &tuned,
        measured,
        energy: out.energy,
    };
    match a.format {
        Format::Json => println!("{}", report.json()),
        _ => report.print(),
    }
    Ok(())
}

/// The accuracy, dump folder and repeat count in range.
fn check_options(a: &BenchDipolesArgs) -> anyhow::Result<()> {
    if !(a.accuracy >= MIN_ACCURACY && a.accuracy < 0.1) {
        return Err(bad(format!(
            "--accuracy must lie in [{MIN_ACCURACY:e}, 0.1), got {:e}",
            a.accuracy
        )));
    }
    if let Some(dump) = &a.dump {
        let parent = dump.parent().filter(|p| !p.as_os_str().is_empty());
        if parent.is_some_and(|p| !p.is_dir()) {
            return Err(bad(format!(
                "--dump {}: the folder does not exist",
                dump.display()
            )));
        }
    }
    if a.repeat == 0 || a.repeat > MAX_REPEAT {
        return Err(bad(format!(
            "--repeat must lie in [1, {MAX_REPEAT}], got {}",
            a.repeat
        )));
    }
    Ok(())
}

/// The periodic box of `--periodic` (every dipole inside it), or `None` for open boundaries.
fn periodic_box(a: &BenchDipolesArgs, pos: &[DVec3]) -> anyhow::Result<Option<DVec3>> {
    Ok(match &a.periodic {
        Some(p) => {
            let l = DVec3::from_array(parse_point(p, "--periodic")?);
            if l.min_element() < MIN_BOX || l.max_element() > MAX_COORDINATE {
                return Err(bad(format!(
                    "--periodic: box lengths must lie in [{MIN_BOX:e}, {MAX_COORDINATE:e}] (metres or reduced units), got {:e},{:e},{:e}",
                    l.x, l.y, l.z
                )));
            }
            if let Some(i) = pos
                .iter()
                .position(|r| r.cmplt(DVec3::ZERO).any() || r.cmpge(l).any())
            {
                return Err(bad(format!(
                    "{}: dipole {} lies outside the periodic box [0, L)",
                    a.input.display(),
                    i + 1
                )));
            }
            Some(l)
        }
        None => None,
    })
}

/// The solver `--solver` takes for `n` dipoles with or without a periodic box.
fn solver_kind(
    solver: BenchSolver,
    periodic: Option<DVec3>,
    n: usize,
) -> anyhow::Result<BenchSolver> {
    Ok(match (solver, periodic) {
        (BenchSolver::Auto, None) if uses_p3m(SolverChoice::Auto, n) => BenchSolver::P3m,
        (BenchSolver::Auto, None) | (BenchSolver::Direct, None) => BenchSolver::Direct,
        (BenchSolver::Auto, Some(_)) if n < 500 => BenchSolver::Ewald,
        (BenchSolver::Auto, Some(_)) => BenchSolver::P3m,
        (k @ (BenchSolver::Ewald | BenchSolver::P3m), Some(_)) => k,
        (BenchSolver::Direct, Some(_)) => {
            return Err(bad(
                "--solver direct is open-boundary only; drop --periodic or use ewald or p3m",
            ))
        }
        (BenchSolver::Ewald, None) => return Err(bad("--solver ewald needs --periodic LX,LY,LZ")),
        (BenchSolver::P3m, None) => BenchSolver::P3m,
    })
}

/// A tuned solver with its a priori estimate and the tuner's own check.
struct Tuned {
    solver: DipoleSolver,
    estimated: f64,
    self_check: Option<f64>,
    self_check_field: Option<f64>,
}

/// The solver of `kind`, tuned to `accuracy` on the configuration where it has parameters.
fn tune(
    kind: BenchSolver,
    periodic: Option<DVec3>,
    prefactor: f64,
    pos: &[DVec3],
    mom: &[DVec3],
    accuracy: f64,
) -> Tuned {
    let (mut self_check, mut self_check_field) = (None, None);
    let (solver, estimated) = match (kind, periodic) {
        (BenchSolver::Ewald, Some(l)) => (
            DipoleSolver::Ewald(Ewald::with_exponent(prefactor, l, ewald_exponent(accuracy))),
            (-ewald_exponent(accuracy)).exp(),
        ),
        (BenchSolver::P3m, Some(l)) => {
            let (p, estimate, measured) = P3m::tuned_checked(prefactor, l, pos, mom, accuracy);
            self_check = Some(measured);
            (DipoleSolver::P3m(Box::new(p)), estimate)
        }
        (BenchSolver::P3m, None) => {
            let (p, estimate, check) = OpenP3m::tuned_checked(prefactor, pos, mom, accuracy);
            self_check = Some(check.force);
            self_check_field = Some(check.field);
            (DipoleSolver::OpenP3m(Box::new(p)), estimate)
        }
        _ => (DipoleSolver::Direct(DirectSum::new(prefactor)), 0.0),
    };
    Tuned {
        solver,
        estimated,
        self_check,
        self_check_field,
    }
}

/// Relative rms errors of force, torque and field, and the relative energy error, against the
/// reference of the boundary: the direct sum (open), Ewald (periodic, up to 20 000 dipoles), or
/// a P3M tuned 100 times tighter.
fn check_against_reference(
    periodic: Option<DVec3>,
    prefactor: f64,
    pos: &[DVec3],
    mom: &[DVec3],
    accuracy: f64,
    out: &DipoleOutput,
) -> (f64, f64, f64, f64) {
    let mut reference = match periodic {
        Some(l) if pos.len() <= 20_000 => {
            DipoleSolver::Ewald(Ewald::with_exponent(prefactor, l, 30.0))
        }
        Some(l) => DipoleSolver::P3m(Box::new(
            P3m::tuned(prefactor, l, pos, mom, accuracy / 100.0).0,
        )),
        None => DipoleSolver::Direct(DirectSum::new(prefactor)),
    };
    let mut r = DipoleOutput::default();
    reference.compute(pos, mom, &mut r);
    (
        rel_rms(&out.force, &r.force),
        rel_rms(&out.torque, &r.torque),
        rel_rms(&out.field, &r.field),
        (out.energy - r.energy).abs() / r.energy.abs(),
    )
}

/// `fx,fy,fz,tx,ty,tz,bx,by,bz` per dipole into `dump`.
fn write_dump(dump: &Path, out: &DipoleOutput) -> anyhow::Result<()> {
    let mut s = String::from("fx,fy,fz,tx,ty,tz,bx,by,bz\n");
    for i in 0..out.force.len() {
        let (f, t, b) = (out.force[i], out.torque[i], out.field[i]);
        s.push_str(&format!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            f.x, f.y, f.z, t.x, t.y, t.z, b.x, b.y, b.z
        ));
    }
    std::fs::write(dump, s).map_err(|e| bad(format!("--dump {}: {e}", dump.display())))
}

/// What the benchmark found, printed as a table or as one JSON object.
struct Report<'a> {
    n: usize,
    kind: BenchSolver,
    periodic: bool,
    median: f64,
    repeat: usize,
    tuning: f64,
    tuned: &'a Tuned,
    measured: Option<(f64, f64, f64, f64)>,
    energy: f64,
}

impl Report<'_> {
    /// Pair interactions per second of the direct sum (0 for the other solvers).
    fn pair_rate(&self) -> f64 {
        if self.kind == BenchSolver::Direct {
            (self.n * (self.n - 1)) as f64 / self.median
        } else {
            0.0
        }
    }

    fn boundary(&self) -> &'static str {
        if self.periodic {
            "periodic"
        } else {
            "open"
        }
    }

    fn json(&self) -> serde_json::Value {
        let solver = &self.tuned.solver;
        let named = |pairs: Vec<(String, f64)>| -> serde_json::Map<String, serde_json::Value> {
            pairs.into_iter().map(|(k, v)| (k, v.into())).collect()
        };
        let mut v = json!({
            "n": self.n,
            "solver": solver.name(),
            "boundary": self.boundary(),
            "parameters": named(solver.parameters()),
            "plan": solver.plan(),
            "stage_seconds": named(solver.stage_times()),
            "seconds_per_eval": self.median,
            "tuning_seconds": self.tuning,
            "estimated_rms_force_error": self.tuned.estimated,
            "energy": self.energy,
            "threads": rayon::current_num_threads(),
            "pair_interactions_per_second": self.pair_rate(),
        });
        if let Some((f, t, b, e)) = self.measured {
            v["measured_relative_energy_error"] = e.into();
            v["measured_rms_force_error"] = f.into();
            v["measured_rms_torque_error"] = t.into();
            v["measured_rms_field_error"] = b.into();
            v["check_reference"] = reference_name(self.periodic, self.n).into();
        }
        if let Some(sc) = self.tuned.self_check {
            v["tuning_self_check_rms_force_error"] = sc.into();
        }
        if let Some(sc) = self.tuned.self_check_field {
            v["tuning_self_check_rms_field_error"] = sc.into();
        }
        v
    }

    fn print(&self) {
        let (n, median, tuning, solver) = (self.n, self.median, self.tuning, &self.tuned.solver);
        println!("n                          {n}");
        println!(
            "solver                     {} ({})",
            solver.name(),
            self.boundary()
        );
        for (k, v) in solver.parameters() {
            println!("  {k:<24} {}", crate::output::number(v));
        }
        println!(
            "threads                    {}",
            rayon::current_num_threads()
        );
        println!(
            "seconds per evaluation     {median:.6e} (median of {})",
            self.repeat
        );
        for (k, v) in solver.stage_times() {
            println!("  {k:<24} {v:.3e} (last evaluation)");
        }
        println!("tuning seconds             {tuning:.3e}");
        println!("estimated rms force error  {:.3e}", self.tuned.estimated);
        if self.kind == BenchSolver::Direct {
            println!("pair interactions / s      {:.3e}", self.pair_rate());
        }
        if let Some(sc) = self.tuned.self_check {
            let against = if self.periodic {
                "a P3M tuned 30x tighter"
            } else {
                "the exact direct sum"
            };
            println!("tuning self-check error    {sc:.3e} (against {against})");
        }
        if let Some(sc) = self.tuned.self_check_field {
            println!("tuning self-check field    {sc:.3e}");
        }
        if let Some((f, t, b, e)) = self.measured {
            println!(
                "check reference            {}",
                reference_name(self.periodic, n)
            );
            println!("measured rms force error   {f:.3e}");
            println!("measured rms torque error  {t:.3e}");
            println!("measured rms field error   {b:.3e}");
            println!("measured energy error      {e:.3e} (relative)");
        }
        println!("energy                     {:.12e}", self.energy);
    }
}
