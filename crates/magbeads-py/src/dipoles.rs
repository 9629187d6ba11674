//! `magbeads.dipoles`: field, force, torque and energy of point dipoles, open or periodic, by
//! the direct sum or P3M tuned to an accuracy and checked.

use crate::arrays::{vectors, vectors_out};
use crate::interrupt::interruptible;
use magbeads_core::constants::MU0_OVER_4PI;
use magbeads_core::dipole::auto::P3M_MIN_BEADS;
use magbeads_core::dipole::{
    DipoleOutput, DipoleSolver, DirectSum, OpenP3m, P3m, P3mPlan, PlanBoundary,
};
use magbeads_core::DVec3;
use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

/// What one dipolar evaluation gave: the arrays asked for (the others are `None`), the solver
/// used, its parameters and its accuracy: the a priori estimate and the relative rms errors
/// measured against a reference when it was tuned (0 for the exact direct sum).
///
/// Example:
///     >>> r = magbeads.dipoles([[0, 0, 0], [0, 0, 3e-6]], [[0, 0, 1e-12], [0, 0, 1e-12]])
///     >>> r.solver, r.force.shape, r.plan is None
///     ('direct', (2, 3), True)
#[pyclass(module = "magbeads", frozen)]
pub struct DipoleResult {
    /// The dipoles' field at each dipole (the others' field), T, shape (N, 3).
    #[pyo3(get)]
    field: Option<Py<PyArray2<f64>>>,
    /// Force on each dipole, N, shape (N, 3).
    #[pyo3(get)]
    force: Option<Py<PyArray2<f64>>>,
    /// Torque m × B on each dipole, N·m, shape (N, 3).
    #[pyo3(get)]
    torque: Option<Py<PyArray2<f64>>>,
    /// Interaction energy of all pairs, J.
    #[pyo3(get)]
    energy: Option<f64>,
    /// The solver used: "direct", "p3m-open" or "p3m" (periodic).
    #[pyo3(get)]
    solver: String,
    /// Its parameters (mesh, cut-off, splitting, order) as a dict.
    #[pyo3(get)]
    parameters: Py<PyDict>,
    /// The P3M plan as a dict (`boundary`, `mesh`, `order`, `alpha_per_m`, `r_cut_m`,
    /// `taper_nodes`, `real_kernel`), to pass as `plan=` to another call; `None` for the direct
    /// sum.
    #[pyo3(get)]
    plan: Option<PyObject>,
    /// A priori relative rms force error of the tuning (0 for the direct sum, NaN for a
    /// given plan).
    #[pyo3(get)]
    estimated_force_error: f64,
    /// Relative rms force error measured when tuning: open P3M against the direct sum,
    /// periodic P3M against a P3M 30× tighter (0 for the direct sum).
    #[pyo3(get)]
    measured_force_error: f64,
    /// Relative rms field error measured likewise (open P3M only; `None` where not measured).
    #[pyo3(get)]
    measured_field_error: Option<f64>,
    /// Wall seconds spent tuning and checking the solver (with a given plan: checking it).
    #[pyo3(get)]
    tuning_s: f64,
    /// Wall seconds of the evaluation itself (the median of `repeat` evaluations).
    #[pyo3(get)]
    evaluation_s: f64,
    /// P3M: wall seconds of each stage of the last evaluation (assignment, FFTs, k-space
    /// products, interpolation, real space), as `magbeads bench dipoles` prints them; empty
    /// for the direct sum.
    #[pyo3(get)]
    stage_s: Py<PyDict>,
}

#[pymethods]
impl DipoleResult {
    fn __repr__(&self) -> String {
        format!(
            "DipoleResult(solver={:?}, measured_force_error={:e}, tuning_s={:.3}, evaluation_s={:.3})",
            self.solver, self.measured_force_error, self.tuning_s, self.evaluation_s
        )
    }
}

/// Which solver a call asked for.
#[derive(Clone, Copy, PartialEq)]
enum Choice {
    Auto,
    Direct,
    P3m,
    /// P3M with a given plan, not tuned.
    Plan(P3mPlan),
}

/// The quantities a call returns.
#[derive(Clone, Copy, Default)]
struct Want {
    field: bool,
    force: bool,
    torque: bool,
    energy: bool,
}

impl Want {
    /// The `want` argument: names among field, force, torque, energy.
    fn parse(names: Vec<String>) -> PyResult<Want> {
        let mut w = Want::default();
        for n in &names {
            match n.as_str() {
                "field" => w.field = true,
                "force" => w.force = true,
                "torque" => w.torque = true,
                "energy" => w.energy = true,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "want: `{other}` is not one of field, force, torque, energy"
                    )))
                }
            }
        }
        if names.is_empty() {
            return Err(PyValueError::new_err(
                "want: ask for at least one of field, force, torque, energy",
            ));
        }
        Ok(w)
    }

    /// Whether only the field is wanted (the cheaper field-only sum then serves).
    fn only_field(self) -> bool {
        self.field && !self.force && !self.torque && !self.energy
    }
}

/// A tuned solver with its estimate, its measured errors and the time the tuning took.
struct Tuned {
    solver: DipoleSolver,
    estimated: f64,
    force_error: f64,
    field_error: Option<f64>,
    seconds: f64,
}

/// The solver of `choice` for `pos` and `mom`, tuned to `accuracy` where it has parameters;
/// open P3M judged on the field too where `judge_field` (the field, the torque m × B or the
/// energy −½Σ m·B is wanted), else on the force alone.
fn tune(
    choice: Choice,
    lengths: Option<DVec3>,
    pos: &[DVec3],
    mom: &[DVec3],
    accuracy: f64,
    judge_field: bool,
) -> Tuned {
    let start = Instant::now();
    if let Choice::Plan(plan) = choice {
        return planned(&plan, lengths, pos, mom, accuracy, start);
    }
    let p3m = match choice {
        Choice::Direct => false,
        Choice::P3m => pos.len() >= 2,
        Choice::Auto => lengths.is_some() || pos.len() >= P3M_MIN_BEADS,
        Choice::Plan(_) => unreachable!("handled above"),
    };
    let (solver, estimated, force_error, field_error) = match (p3m, lengths) {
        (true, Some(l)) => {
            let (p, estimate, measured) = P3m::tuned_checked(MU0_OVER_4PI, l, pos, mom, accuracy);
            (DipoleSolver::P3m(Box::new(p)), estimate, measured, None)
        }
        (true, None) => {
            let (p, estimate, check) =
                OpenP3m::tuned_checked_judging(MU0_OVER_4PI, pos, mom, accuracy, judge_field);
            (
                DipoleSolver::OpenP3m(Box::new(p)),
                estimate,
                check.force,
                Some(check.field),
            )
        }
        (false, _) => (
            DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI)),
            0.0,
            0.0,
            Some(0.0),
        ),
    };
    Tuned {
        solver,
        estimated,
        force_error,
        field_error,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// The solver of a given `plan` (checked against the boundary by the caller), with its errors
/// measured as the tuner measures them; `start` is when the call began.
fn planned(
    plan: &P3mPlan,
    lengths: Option<DVec3>,
    pos: &[DVec3],
    mom: &[DVec3],
    accuracy: f64,
    start: Instant,
) -> Tuned {
    let (solver, force_error, field_error) = match lengths {
        Some(l) => {
            let mut p = P3m::from_plan(MU0_OVER_4PI, l, plan);
            let error = p.measured_error(pos, mom, accuracy);
            (DipoleSolver::P3m(Box::new(p)), error, None)
        }
        None => {
            let mut p = OpenP3m::from_plan(MU0_OVER_4PI, pos, plan);
            let check = p.self_check(pos, mom);
            (
                DipoleSolver::OpenP3m(Box::new(p)),
                check.force,
                Some(check.field),
            )
        }
    };
    Tuned {
        solver,
        estimated: f64::NAN,
        force_error,
        field_error,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// The `plan` argument (a dict as [`DipoleResult`]'s `plan`) for the boundary of `lengths`.
fn plan_argument(
    py: Python<'_>,
    plan: &Bound<'_, PyAny>,
    lengths: Option<DVec3>,
) -> PyResult<P3mPlan> {
    let text: String = py
        .import("json")?
        .call_method1("dumps", (plan,))
        .map_err(|e| PyValueError::new_err(format!("plan: not a JSON-like dict ({e})")))?
        .extract()?;
    let plan: P3mPlan =
        serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("plan: {e}")))?;
    plan.check()
        .map_err(|e| PyValueError::new_err(format!("plan: {e}")))?;
    match (plan.boundary, lengths) {
        (PlanBoundary::Open, Some(_)) => Err(PyValueError::new_err(
            "plan: an open-boundary plan, but box= makes the call periodic",
        )),
        (PlanBoundary::Periodic, None) => Err(PyValueError::new_err(
            "plan: a periodic plan, but the call has no box=",
        )),
        _ => Ok(plan),
    }
}

/// The plan as the dict [`DipoleResult`] returns.
fn plan_dict(py: Python<'_>, plan: Option<P3mPlan>) -> PyResult<Option<PyObject>> {
    let Some(plan) = plan else {
        return Ok(None);
    };
    let text = serde_json::to_string(&plan).expect("a plan serialises");
    Ok(Some(
        py.import("json")?.call_method1("loads", (text,))?.unbind(),
    ))
}

/// The solver named by the `solver` argument (no plan given).
fn choice_of(solver: &str, lengths: Option<DVec3>) -> PyResult<Choice> {
    Ok(match solver {
        "auto" => Choice::Auto,
        "direct" if lengths.is_some() => {
            return Err(PyValueError::new_err(
                "solver: \"direct\" is open-boundary only; drop box= or use \"p3m\"",
            ))
        }
        "direct" => Choice::Direct,
        "p3m" => Choice::P3m,
        other => {
            return Err(PyValueError::new_err(format!(
                "solver: `{other}` is not one of \"auto\", \"direct\", \"p3m\""
            )))
        }
    })
}

/// The periodic box of the `box` argument, checked.
fn box_lengths(b: Option<(f64, f64, f64)>) -> PyResult<Option<DVec3>> {
    match b {
        None => Ok(None),
        Some((x, y, z)) if [x, y, z].iter().all(|v| v.is_finite() && *v > 0.0) => {
            Ok(Some(DVec3::new(x, y, z)))
        }
        Some(b) => Err(PyValueError::new_err(format!(
            "box: wanted three positive finite lengths (m), got {b:?}"
        ))),
    }
}

/// Field, force, torque and energy of point dipoles at `positions` (m, shape (N, 3)) with
/// `moments` (A·m², shape (N, 3)), in SI units (µ0/4π included).
///
/// Boundaries: open by default; `box=(Lx, Ly, Lz)` (m) makes them periodic with conducting
/// (tin-foil) surroundings, positions wrapped into [0, L).
/// Solvers: `"direct"` (exact O(N²) sum, open only), `"p3m"` (P3M tuned to `accuracy`: the
/// target rms force error relative to the rms force, then measured against a reference: the
/// direct sum for open boundaries, all particles up to 20 000, else a sample of 400), or
/// `"auto"` (direct below 20 000 dipoles, P3M above, P3M whenever periodic).
/// Open P3M must meet `accuracy` in the force and, where the field, the torque or the energy
/// is wanted, in the field too (relative to its rms), which usually costs a finer plan:
/// `want=["force"]` tunes faster. `want` picks what is returned; asking for the field alone
/// uses a cheaper sum. `repeat` evaluates that many times and reports the median time (for
/// benchmarks; the results are those of the last). `plan` (a result's `plan`, or the `plan`
/// of `magbeads bench dipoles --format json`) builds that P3M solver without tuning: for many
/// evaluations of similar configurations, or to time two front ends on one solver; its errors
/// are still measured against the same reference as a tuning's (`accuracy` only sets the
/// periodic reference: 30× tighter), and `estimated_force_error` is NaN.
///
/// Example:
///     >>> import numpy as np
///     >>> pos = np.array([[0, 0, 0], [0, 0, 3e-6]])
///     >>> mom = np.array([[0, 0, 1e-12], [0, 0, 1e-12]])
///     >>> r = magbeads.dipoles(pos, mom)
///     >>> bool(r.force[1, 2] < 0)   # aligned along their axis: they attract
///     True
#[pyfunction]
#[pyo3(signature = (positions, moments, *, r#box = None, solver = "auto", accuracy = 1e-4,
    want = vec!["field".to_string(), "force".to_string(), "torque".to_string(), "energy".to_string()],
    repeat = 1, plan = None))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of a Python function
pub fn dipoles(
    py: Python<'_>,
    positions: &Bound<'_, PyAny>,
    moments: &Bound<'_, PyAny>,
    r#box: Option<(f64, f64, f64)>,
    solver: &str,
    accuracy: f64,
    want: Vec<String>,
    repeat: usize,
    plan: Option<&Bound<'_, PyAny>>,
) -> PyResult<DipoleResult> {
    if !(1..=100).contains(&repeat) {
        return Err(PyValueError::new_err(format!(
            "repeat: 1 to 100 evaluations, got {repeat}"
        )));
    }
    let mut pos = vectors(positions, "positions", false)?;
    let mom = vectors(moments, "moments", false)?;
    if mom.len() != pos.len() {
        return Err(PyValueError::new_err(format!(
            "moments: wanted shape ({}, 3) like positions, got ({}, 3)",
            pos.len(),
            mom.len()
        )));
    }
    let lengths = box_lengths(r#box)?;
    let choice = match (solver, plan) {
        ("direct", Some(_)) => {
            return Err(PyValueError::new_err(
                "plan: a P3M plan, but solver=\"direct\"; use \"p3m\" or \"auto\"",
            ))
        }
        ("auto" | "p3m", Some(p)) => Choice::Plan(plan_argument(py, p, lengths)?),
        (s, _) => choice_of(s, lengths)?,
    };
    if !(accuracy > 0.0 && accuracy < 1.0) {
        return Err(PyValueError::new_err(format!(
            "accuracy: wanted a relative error in (0, 1), got {accuracy}"
        )));
    }
    let want = Want::parse(want)?;
    if let Some(l) = lengths {
        for p in &mut pos {
            *p = DVec3::new(
                p.x.rem_euclid(l.x),
                p.y.rem_euclid(l.y),
                p.z.rem_euclid(l.z),
            );
        }
    }
    let (tuned, out, evaluation_s) = interruptible(py, move || {
        let judge_field = want.field || want.torque || want.energy;
        let mut tuned = tune(choice, lengths, &pos, &mom, accuracy, judge_field);
        let (out, median) = evaluate(&mut tuned.solver, &pos, &mom, want, repeat);
        (tuned, out, median)
    })?;
    result_of(py, tuned, out, want, evaluation_s)
}

/// What `want` asks of `solver` for `pos` and `mom`, evaluated `repeat` times: the last
/// output and the median wall seconds.
fn evaluate(
    solver: &mut DipoleSolver,
    pos: &[DVec3],
    mom: &[DVec3],
    want: Want,
    repeat: usize,
) -> (DipoleOutput, f64) {
    let mut out = DipoleOutput::default();
    let mut seconds = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let start = Instant::now();
        if want.only_field() {
            solver.field(pos, mom, &mut out.field);
        } else {
            solver.compute(pos, mom, &mut out);
        }
        seconds.push(start.elapsed().as_secs_f64());
    }
    seconds.sort_by(f64::total_cmp);
    (out, seconds[repeat / 2])
}

/// `pairs` as a Python dict.
fn dict_of(py: Python<'_>, pairs: Vec<(String, f64)>) -> PyResult<Py<PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in pairs {
        d.set_item(k, v)?;
    }
    Ok(d.unbind())
}

/// The result of an evaluation `out` by `tuned` that took `evaluation_s`, with the arrays
/// `want` asks for.
fn result_of(
    py: Python<'_>,
    tuned: Tuned,
    out: DipoleOutput,
    want: Want,
    evaluation_s: f64,
) -> PyResult<DipoleResult> {
    let array = |on: bool, v: &[DVec3]| on.then(|| vectors_out(py, v).unbind());
    Ok(DipoleResult {
        field: array(want.field, &out.field),
        force: array(want.force, &out.force),
        torque: array(want.torque, &out.torque),
        energy: want.energy.then_some(out.energy),
        solver: tuned.solver.name().to_string(),
        parameters: dict_of(py, tuned.solver.parameters())?,
        plan: plan_dict(py, tuned.solver.plan())?,
        estimated_force_error: tuned.estimated,
        measured_force_error: tuned.force_error,
        measured_field_error: tuned.field_error,
        tuning_s: tuned.seconds,
        evaluation_s,
        stage_s: dict_of(py, tuned.solver.stage_times())?,
    })
}
