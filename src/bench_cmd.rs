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
fn reference_name(periodic: Option<DVec3>, n: usize) -> &'static str {
    match periodic {
        None => "exact direct sum",
        Some(_) if n <= 20_000 => "Ewald sum to ~1e-13",
        Some(_) => "P3M tuned 100x tighter (Ewald too slow above 20000 dipoles)",
    }
}

/// Exponent of the Ewald truncation errors for a relative accuracy target.
fn ewald_exponent(accuracy: f64) -> f64 {
    (-accuracy.ln() + 2.0).max(4.0)
}

/// Runs the subcommand.
pub fn run(a: &BenchDipolesArgs) -> anyhow::Result<()> {
    let (pos, mom) = read_dipoles(&a.input)?;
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
    let prefactor = match a.units {
        Units::Si => MU0_OVER_4PI,
        Units::Reduced => 1.0,
    };
    let periodic = match &a.periodic {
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
    };
    let solver_kind = match (a.solver, periodic) {
        (BenchSolver::Auto, None) if uses_p3m(SolverChoice::Auto, pos.len()) => BenchSolver::P3m,
        (BenchSolver::Auto, None) | (BenchSolver::Direct, None) => BenchSolver::Direct,
        (BenchSolver::Auto, Some(_)) if pos.len() < 500 => BenchSolver::Ewald,
        (BenchSolver::Auto, Some(_)) => BenchSolver::P3m,
        (k @ (BenchSolver::Ewald | BenchSolver::P3m), Some(_)) => k,
        (BenchSolver::Direct, Some(_)) => {
            return Err(bad(
                "--solver direct is open-boundary only; drop --periodic or use ewald or p3m",
            ))
        }
        (BenchSolver::Ewald, None) => return Err(bad("--solver ewald needs --periodic LX,LY,LZ")),
        (BenchSolver::P3m, None) => BenchSolver::P3m,
    };
    let tune_start = Instant::now();
    let mut self_check = None;
    let mut self_check_field: Option<f64> = None;
    let (mut solver, estimated) = match (solver_kind, periodic) {
        (BenchSolver::Ewald, Some(l)) => (
            DipoleSolver::Ewald(Ewald::with_exponent(
                prefactor,
                l,
                ewald_exponent(a.accuracy),
            )),
            (-ewald_exponent(a.accuracy)).exp(),
        ),
        (BenchSolver::P3m, Some(l)) => {
            let (p, estimate, measured) = P3m::tuned_checked(prefactor, l, &pos, &mom, a.accuracy);
            self_check = Some(measured);
            (DipoleSolver::P3m(Box::new(p)), estimate)
        }
        (BenchSolver::P3m, None) => {
            let (p, estimate, check) = OpenP3m::tuned_checked(prefactor, &pos, &mom, a.accuracy);
            self_check = Some(check.force);
            self_check_field = Some(check.field);
            (DipoleSolver::OpenP3m(Box::new(p)), estimate)
        }
        _ => (DipoleSolver::Direct(DirectSum::new(prefactor)), 0.0),
    };
    let tuning = tune_start.elapsed().as_secs_f64();
    let worst_check = self_check.map(|f| f.max(self_check_field.unwrap_or(0.0)));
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
        solver.compute(&pos, &mom, &mut out);
        times.push(t.elapsed().as_secs_f64());
    }
    if !(out.energy.is_finite() && out.force.iter().chain(&out.torque).all(|v| v.is_finite())) {
        return Err(anyhow::anyhow!(
            "the {} sum gave non-finite forces or energy for {}: check the units and the box",
            solver.name(),
            a.input.display()
        ));
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let measured = if a.check {
        let mut reference = match periodic {
            Some(l) if pos.len() <= 20_000 => {
                DipoleSolver::Ewald(Ewald::with_exponent(prefactor, l, 30.0))
            }
            Some(l) => DipoleSolver::P3m(Box::new(
                P3m::tuned(prefactor, l, &pos, &mom, a.accuracy / 100.0).0,
            )),
            None => DipoleSolver::Direct(DirectSum::new(prefactor)),
        };
        let mut r = DipoleOutput::default();
        reference.compute(&pos, &mom, &mut r);
        Some((
            rel_rms(&out.force, &r.force),
            rel_rms(&out.torque, &r.torque),
            rel_rms(&out.field, &r.field),
            (out.energy - r.energy).abs() / r.energy.abs(),
        ))
    } else {
        None
    };
    if let Some(dump) = &a.dump {
        let mut s = String::from("fx,fy,fz,tx,ty,tz,bx,by,bz\n");
        for i in 0..pos.len() {
            let (f, t, b) = (out.force[i], out.torque[i], out.field[i]);
            s.push_str(&format!(
                "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                f.x, f.y, f.z, t.x, t.y, t.z, b.x, b.y, b.z
            ));
        }
        std::fs::write(dump, s).map_err(|e| bad(format!("--dump {}: {e}", dump.display())))?;
    }
    let params: serde_json::Map<String, serde_json::Value> = solver
        .parameters()
        .into_iter()
        .map(|(k, v)| (k, v.into()))
        .collect();
    let stages: serde_json::Map<String, serde_json::Value> = solver
        .stage_times()
        .into_iter()
        .map(|(k, v)| (k, v.into()))
        .collect();
    let n = pos.len();
    match a.format {
        Format::Json => {
            let mut v = json!({
                "n": n,
                "solver": solver.name(),
                "boundary": if periodic.is_some() { "periodic" } else { "open" },
                "parameters": params,
                "stage_seconds": stages,
                "seconds_per_eval": median,
                "tuning_seconds": tuning,
                "estimated_rms_force_error": estimated,
                "energy": out.energy,
                "threads": rayon::current_num_threads(),
                "pair_interactions_per_second": if solver_kind == BenchSolver::Direct { (n * (n - 1)) as f64 / median } else { 0.0 },
            });
            if let Some((f, t, b, e)) = measured {
                v["measured_relative_energy_error"] = e.into();
                v["measured_rms_force_error"] = f.into();
                v["measured_rms_torque_error"] = t.into();
                v["measured_rms_field_error"] = b.into();
                v["check_reference"] = reference_name(periodic, n).into();
            }
            if let Some(sc) = self_check {
                v["tuning_self_check_rms_force_error"] = sc.into();
            }
            if let Some(sc) = self_check_field {
                v["tuning_self_check_rms_field_error"] = sc.into();
            }
            println!("{v}");
        }
        _ => {
            println!("n                          {n}");
            println!(
                "solver                     {} ({})",
                solver.name(),
                if periodic.is_some() {
                    "periodic"
                } else {
                    "open"
                }
            );
            for (k, v) in solver.parameters() {
                println!("  {k:<24} {v:.6e}");
            }
            println!(
                "threads                    {}",
                rayon::current_num_threads()
            );
            println!(
                "seconds per evaluation     {median:.6e} (median of {})",
                a.repeat
            );
            for (k, v) in solver.stage_times() {
                println!("  {k:<24} {v:.3e} (last evaluation)");
            }
            println!("tuning seconds             {tuning:.3e}");
            println!("estimated rms force error  {estimated:.3e}");
            if solver_kind == BenchSolver::Direct {
                println!(
                    "pair interactions / s      {:.3e}",
                    (n * (n - 1)) as f64 / median
                );
            }
            if let Some(sc) = self_check {
                let against = if periodic.is_some() {
                    "a P3M tuned 30x tighter"
                } else {
                    "the exact direct sum"
                };
                println!("tuning self-check error    {sc:.3e} (against {against})");
            }
            if let Some(sc) = self_check_field {
                println!("tuning self-check field    {sc:.3e}");
            }
            if let Some((f, t, b, e)) = measured {
                println!("check reference            {}", reference_name(periodic, n));
                println!("measured rms force error   {f:.3e}");
                println!("measured rms torque error  {t:.3e}");
                println!("measured rms field error   {b:.3e}");
                println!("measured energy error      {e:.3e} (relative)");
            }
            println!("energy                     {:.12e}", out.energy);
        }
    }
    Ok(())
}
