//! `magbeads run`: a dynamic simulation in physical time, with frames (ParaView), observables,
//! chain table, summary, pictures, progress, checkpoints and resume.

use crate::cli::RunArgs;
use crate::input::{bad, load_scenario, read_xyz_csv};
use crate::output::OutDir;
use crate::plot::{draw_scatter, Scatter};
use crate::vtk::{pvd, vtu, PointArray};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use magbeads_core::analysis::{chains, ChainStats, Observables};
use magbeads_core::dynamics::{Simulation, State};
use magbeads_core::scenario::{self, Scenario};
use magbeads_core::DVec3;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set by Ctrl-C: stop after the current step and write a checkpoint.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Everything needed to continue a run exactly where it stopped.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    magbeads_version: String,
    scenario_toml: String,
    state: State,
    /// Frames written so far: (time, file relative to the run folder).
    frames: Vec<(f64, String)>,
    /// Observables rows written so far (CSV lines).
    rows: Vec<String>,
    /// Index of the next frame.
    next_frame: usize,
    /// Wall-clock seconds spent before this checkpoint.
    wall_s: f64,
}

const CHECKPOINT: &str = "checkpoint.json";

fn default_out() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("run-{secs}"))
}

fn is_nonempty_dir(p: &Path) -> bool {
    std::fs::read_dir(p)
        .map(|mut d| d.next().is_some())
        .unwrap_or(false)
}

/// Initial positions from the scenario: a CSV file or random placement; all inside the channel.
fn initial_positions(s: &Scenario) -> anyhow::Result<Vec<DVec3>> {
    let pos = if s.run.positions_csv.is_empty() {
        s.random_positions()
            .map_err(|e| bad(format!("run.bead_density: {e}")))?
    } else {
        read_xyz_csv(Path::new(&s.run.positions_csv))?
    };
    let (walls, a, half_len) = (s.walls(), s.beads.radius_m, 0.5 * s.channel.length_m);
    if let Some(i) = pos
        .iter()
        .position(|p| walls.overlap(a, *p) > 0.0 || p.y.abs() > half_len)
    {
        return Err(bad(format!(
            "run.positions_csv: bead {} at {:?} m is not inside the channel",
            i + 1,
            pos[i].to_array()
        )));
    }
    if pos.is_empty() {
        return Err(bad(
            "run: no beads to simulate (bead_density or bead_count gives 0)",
        ));
    }
    Ok(pos)
}

/// Runs the subcommand.
pub fn run(a: &RunArgs) -> anyhow::Result<()> {
    let out_path = a.out.clone().unwrap_or_else(default_out);
    let (s, checkpoint) = if a.resume {
        if a.scenario.scenario.is_some() || !a.scenario.set.is_empty() {
            return Err(bad("--resume continues with the scenario stored in the checkpoint: drop --scenario and --set"));
        }
        let file = out_path.join(CHECKPOINT);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            bad(format!(
                "{}: cannot read the checkpoint to resume: {e}",
                file.display()
            ))
        })?;
        let cp: Checkpoint = serde_json::from_str(&text).map_err(|e| {
            bad(format!(
                "{}: not a magbeads checkpoint: {e}",
                file.display()
            ))
        })?;
        let s = scenario::load(&cp.scenario_toml, &file.display().to_string(), &[])
            .map_err(|e| bad(e.to_string()))?;
        (s, Some(cp))
    } else {
        if is_nonempty_dir(&out_path) {
            return Err(bad(format!(
                "{} is not empty: continue a stopped run there with --resume, or choose another --out",
                out_path.display()
            )));
        }
        (load_scenario(&a.scenario)?, None)
    };
    let mut sim: Simulation;
    let (mut frames, mut rows, mut next_frame, wall_before) = match checkpoint {
        Some(cp) => {
            sim = s.simulation(Vec::new());
            sim.state = cp.state;
            (cp.frames, cp.rows, cp.next_frame, cp.wall_s)
        }
        None => {
            sim = s.simulation(initial_positions(&s)?);
            (Vec::new(), Vec::new(), 0, 0.0)
        }
    };
    let out = OutDir::create(&out_path)?;
    std::fs::create_dir_all(out.file("frames")).context("cannot create the frames folder")?;
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));

    let phase_ends: Vec<f64> = s
        .run
        .phases
        .iter()
        .scan(0.0, |t, p| {
            *t += p.duration_s;
            Some(*t)
        })
        .collect();
    let total = *phase_ends.last().expect("validated: at least one phase");
    let interval = s.run.output_interval_s;
    let frame_time = |k: usize| (k as f64 * interval).min(total);
    let eps = 1e-12 * total;

    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr_with_hz(4))
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} [{elapsed_precise}, ETA {eta}]")
            .expect("valid template"),
    );
    let start = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut steps_this_session = 0u64;
    let save = |sim: &Simulation,
                frames: &Vec<(f64, String)>,
                rows: &Vec<String>,
                next_frame: usize|
     -> anyhow::Result<()> {
        let cp = Checkpoint {
            magbeads_version: env!("CARGO_PKG_VERSION").into(),
            scenario_toml: s.to_toml(),
            state: sim.state.clone(),
            frames: frames.clone(),
            rows: rows.clone(),
            next_frame,
            wall_s: wall_before + start.elapsed().as_secs_f64(),
        };
        out.write(CHECKPOINT, serde_json::to_string(&cp)?.as_bytes())
    };
    let mut last: Option<(Observables, ChainStats)> = None;
    loop {
        let time = sim.state.time_s;
        let phase = phase_ends
            .iter()
            .position(|end| time < end - eps)
            .unwrap_or(phase_ends.len() - 1);
        sim.magnet.bias = DVec3::from_array(s.run.phases[phase].bias_t);
        let at_end = time >= total - eps;
        // A frame at each output time and at the end, never twice at the same time.
        if (time >= frame_time(next_frame) - eps || at_end)
            && frames.last().map(|f| f.0 < time - eps).unwrap_or(true)
        {
            sim.evaluate()
                .map_err(|e| anyhow::anyhow!("at t = {time:e} s: {e}"))?;
            let (obs, stats) = write_frame(&out, &sim, &s, &mut frames, &mut rows)?;
            last = Some((obs, stats));
            while frame_time(next_frame) <= time + eps && frame_time(next_frame) < total {
                next_frame += 1;
            }
        }
        if at_end {
            break;
        }
        let t_limit = frame_time(next_frame).min(phase_ends[phase]).min(total);
        sim.step(t_limit)
            .map_err(|e| anyhow::anyhow!("at t = {:e} s: {e}", sim.state.time_s))?;
        steps_this_session += 1;
        bar.set_position((1000.0 * sim.state.time_s / total) as u64);
        bar.set_message(format!(
            "t = {:.4} s, dt = {:.2e} s ({}), {} beads, {:.0} steps/s",
            sim.state.time_s,
            sim.state.dt_s,
            sim.limiter,
            sim.state.pos.len(),
            steps_this_session as f64 / start.elapsed().as_secs_f64().max(1e-9)
        ));
        let stop_requested = a.stop_after_steps.is_some_and(|n| steps_this_session >= n);
        if INTERRUPTED.load(Ordering::SeqCst) || stop_requested {
            save(&sim, &frames, &rows, next_frame)?;
            bar.abandon();
            eprintln!(
                "steps limited by: {:?}; rejected by: {:?}",
                sim.state.step_limiters, sim.state.step_rejections
            );
            eprintln!(
                "stopped at t = {:.6e} s after {} steps; checkpoint written: continue with `magbeads run --out {} --resume`",
                sim.state.time_s,
                sim.state.steps,
                out_path.display()
            );
            std::process::exit(130);
        }
        if last_checkpoint.elapsed() > Duration::from_secs_f64(s.run.checkpoint_interval_s) {
            save(&sim, &frames, &rows, next_frame)?;
            last_checkpoint = Instant::now();
        }
    }
    bar.finish_and_clear();
    save(&sim, &frames, &rows, next_frame)?;
    let (obs, stats) = match last {
        Some(l) => l,
        None => {
            sim.evaluate()?;
            let stats = chains(
                &sim.state.pos,
                sim.radius,
                sim.walls.half_height,
                &sim.pairs,
            );
            (Observables::of(&sim, &stats), stats)
        }
    };
    write_final(
        &out,
        &sim,
        &s,
        &obs,
        &stats,
        wall_before + start.elapsed().as_secs_f64(),
    )?;
    if !a.quiet {
        eprintln!(
            "done: t = {:.3} s in {} steps; {} chains (mean gap {:.2} µm, thickness {:.2}), {} beads, {} washed out; results in {}",
            obs.time_s,
            sim.state.steps,
            obs.chains,
            obs.mean_gap_m * 1e6,
            obs.mean_thickness,
            obs.beads,
            obs.washed_out,
            out_path.display()
        );
    }
    Ok(())
}

/// Analyses the current (evaluated) state, writes its VTU file, updates the collection and the
/// observables CSV.
fn write_frame(
    out: &OutDir,
    sim: &Simulation,
    s: &Scenario,
    frames: &mut Vec<(f64, String)>,
    rows: &mut Vec<String>,
) -> anyhow::Result<(Observables, ChainStats)> {
    let stats = chains(
        &sim.state.pos,
        sim.radius,
        0.5 * s.channel.height_m,
        &sim.pairs,
    );
    let obs = Observables::of(sim, &stats);
    let n = sim.state.pos.len();
    let mut chain_id = vec![-1i32; n];
    for (c, ch) in stats.chains.iter().enumerate() {
        for &i in &ch.members {
            chain_id[i] = c as i32;
        }
    }
    let v3 = |v: &[DVec3]| v.iter().map(|x| x.to_array()).collect::<Vec<_>>();
    let e = &sim.eval;
    let drag: Vec<DVec3> = (0..n)
        .map(|i| (sim.flow.velocity(sim.state.pos[i]) - e.velocity[i]) * sim.friction())
        .collect();
    let name = format!("frames/frame_{:06}.vtu", frames.len());
    let text = vtu(
        &v3(&sim.state.pos),
        &[
            PointArray::Scalar("radius_m", vec![sim.radius; n]),
            PointArray::Vector("moment_A_m2", v3(&sim.state.moment)),
            PointArray::Vector("force_N", v3(&e.force)),
            PointArray::Vector("drag_N", v3(&drag)),
            PointArray::Vector("velocity_m_per_s", v3(&e.velocity)),
            PointArray::Int("chain_id", chain_id),
            PointArray::Int("bead_id", sim.state.ids.iter().map(|&i| i as i32).collect()),
        ],
    );
    out.write(&name, text.as_bytes())?;
    frames.push((sim.state.time_s, name));
    out.write("beads.pvd", pvd(frames).as_bytes())?;
    rows.push(obs.csv_row());
    let mut csv = String::from(Observables::HEADER);
    csv.push('\n');
    for r in rows.iter() {
        csv.push_str(r);
        csv.push('\n');
    }
    out.write("observables.csv", csv.as_bytes())?;
    Ok((obs, stats))
}

/// Chain table, summary and pictures of the final frame.
fn write_final(
    out: &OutDir,
    sim: &Simulation,
    s: &Scenario,
    obs: &Observables,
    stats: &ChainStats,
    wall: f64,
) -> anyhow::Result<()> {
    let mut csv =
        String::from("chain,x_m,y_m,length_m,thickness,half_width_m,spans_height,beads\n");
    for (c, ch) in stats.chains.iter().enumerate() {
        csv.push_str(&format!(
            "{c},{:e},{:e},{:e},{},{:e},{},{}\n",
            ch.x_m,
            ch.y_m,
            ch.length_m,
            ch.thickness,
            ch.half_width_m,
            ch.spans_height,
            ch.members.len()
        ));
    }
    out.write("chains.csv", csv.as_bytes())?;
    let st = &sim.state;
    let flow = s.flow();
    let summary = json!({
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "seed": s.seed,
        "wall_time_s": wall,
        "steps": st.steps,
        "rejected_steps": st.rejected,
        "dt_min_s": st.dt_range_s[0],
        "dt_max_s": st.dt_range_s[1],
        "induction_iterations": st.induction_iterations,
        "cg_iterations": st.cg_iterations,
        "step_limiters": st.step_limiters,
        "step_rejections": st.step_rejections,
        "stage_times_s": sim.times,
        "dipole_solver": {
            "name": sim.solver_report.name,
            "parameters": sim.solver_report.parameters.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "estimated_rms_force_error": sim.solver_report.estimated_rms_force_error,
            "measured_rms_force_error": sim.solver_report.measured_rms_force_error,
            "spot_check": if sim.solver_report.name == "direct" { "exact direct sum: no approximation error" } else { "measured against the exact direct sum at each tuning" },
            "tunings": sim.solver_report.tunings,
        },
        "flow": {
            "particle_reynolds": flow.particle_reynolds(s.beads.radius_m),
            "channel_reynolds": flow.channel_reynolds(),
            "stokes_number": flow.stokes_number(s.beads.radius_m, s.beads.density_kg_per_m3),
        },
        "final": obs,
        "scenario_toml": s.to_toml(),
    });
    out.write(
        "summary.json",
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    let mut colour = vec![-1i64; st.pos.len()];
    for (c, ch) in stats.chains.iter().enumerate() {
        for &i in &ch.members {
            colour[i] = c as i64;
        }
    }
    let (w, h) = (
        0.5 * s.channel.width_m * 1e6,
        0.5 * s.channel.height_m * 1e6,
    );
    let ys: Vec<f64> = st.pos.iter().map(|p| p.y * 1e6).collect();
    let (y0, y1) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(*y), b.max(*y))
        });
    let (y0, y1) = if y0.is_finite() {
        (y0 - 10.0, y1 + 10.0)
    } else {
        (-50.0, 50.0)
    };
    let title = format!(
        "t = {:.3} s: {} chains, mean gap {:.1} µm",
        obs.time_s,
        obs.chains,
        obs.mean_gap_m * 1e6
    );
    let top = Scatter {
        title: format!("top view (x-y), {title}"),
        x_label: "y along the channel (µm)".into(),
        y_label: "x across (µm)".into(),
        x_range: (y0, y1),
        y_range: (-w, w),
        points: st
            .pos
            .iter()
            .zip(&colour)
            .map(|(p, c)| (p.y * 1e6, p.x * 1e6, *c))
            .collect(),
    };
    let side = Scatter {
        title: format!("side view (y-z), {title}"),
        x_label: "y along the channel (µm)".into(),
        y_label: "z height (µm)".into(),
        x_range: (y0, y1),
        y_range: (-h, h),
        points: st
            .pos
            .iter()
            .zip(&colour)
            .map(|(p, c)| (p.y * 1e6, p.z * 1e6, *c))
            .collect(),
    };
    let width = ((y1 - y0) / (2.0 * w) * 300.0).clamp(700.0, 2400.0) as u32;
    out.write_png("top_view.png", |p| draw_scatter(p, &top, width, 420))?;
    out.write_png("side_view.png", |p| draw_scatter(p, &side, width, 300))?;
    Ok(())
}
