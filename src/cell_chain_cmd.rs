//! `magbeads cell-on-chain`: a red blood cell carried by the flow onto a chain of beads; the
//! force of the cell on each chain bead over time, against the drag and the gradient force.

use crate::cell_model::{cell_spec, law_name};
use crate::cli::{CellChainArgs, Format};
use crate::input::{bad, load_scenario, parse_point};
use crate::output::{name_of, OutDir};
use crate::plot::{draw_panels, Panel, Series, Style};
use crate::progress::Progress;
use crate::vtk::{pvd, vtu_with_lines, PointArray};
use magbeads_core::cell::model::{CellDrag, CellModel};
use magbeads_core::dynamics::{DynamicsError, StepLimit};
use magbeads_core::scenario::{CellSpec, FrameEncoding, Scenario};
use magbeads_core::study::cell_chain::{
    self, CellChainError, CellChainResult, CellChainSetup, CellSample,
};
use magbeads_core::DVec3;
use serde_json::json;

/// One millisecond of samples.
struct Bin<'a> {
    /// Centre of the millisecond, s.
    t: f64,
    /// Mean |F| on each bead, N.
    force: Vec<f64>,
    /// Mean of the summed force component along the flow, N.
    net_y: f64,
    /// Its last sample.
    last: &'a CellSample,
}

/// Per-millisecond means of the samples.
fn per_ms(samples: &[CellSample]) -> Vec<Bin<'_>> {
    let ms = |s: &CellSample| (s.time_s / 1e-3).floor();
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        if i == samples.len() || ms(&samples[i]) != ms(&samples[start]) {
            let bin = &samples[start..i];
            let last = &samples[i - 1];
            let mean = (0..last.force_n.len())
                .map(|b| bin.iter().map(|s| s.force_n[b].length()).sum::<f64>() / bin.len() as f64)
                .collect();
            let net_y = bin
                .iter()
                .map(|s| s.force_n.iter().map(|f| f.y).sum::<f64>())
                .sum::<f64>()
                / bin.len() as f64;
            out.push(Bin {
                t: (ms(last) + 0.5) * 1e-3,
                force: mean,
                net_y,
                last,
            });
            start = i;
        }
    }
    out
}

/// Runs the subcommand: the set-up from the options, the run with its frames, then the
/// statistics, the summary, the files and the printed result.
pub fn run(a: &CellChainArgs) -> anyhow::Result<()> {
    let (s, spec, setup) = setup_of(a)?;
    cell_chain::check(&s, &setup).map_err(refuse)?;
    let out = a.out.as_ref().map(|p| OutDir::create_new(p)).transpose()?;
    if let Some(o) = &out {
        std::fs::create_dir_all(o.file("frames"))
            .map_err(|e| bad(format!("--out: cannot create frames: {e}")))?;
    }
    let start = std::time::Instant::now();
    let n_chain = setup.chain_beads;
    let edges: Vec<(u32, u32)> = setup
        .cell
        .build_mesh()
        .edges
        .iter()
        .map(|&(i, j)| (i + n_chain as u32, j + n_chain as u32))
        .collect();
    let mut frames = Frames::new(out.as_ref(), n_chain, edges, s.run.frame_encoding);
    let mut shown = 0.0;
    let quiet = a.quiet || a.format == Format::Json;
    let progress = Progress::new(quiet, 1000, "{msg}", "cell-on-chain: ");
    let result = cell_chain::run(&s, &setup, |smp, pos| {
        if smp.time_s >= shown {
            shown = smp.time_s + 1e-3;
            progress.set(
                (1000.0 * smp.time_s / setup.duration_s) as u64,
                format!(
                    "t = {:.4} s, cell centre y − chain = {:+.2} µm, speed {:.0} µm/s, {} nodes touching",
                    smp.time_s,
                    (smp.centre_m.y - pos[0].y) * 1e6,
                    smp.cell_velocity_m_per_s.y * 1e6,
                    smp.contacts
                ),
            );
        }
        frames.write(smp, pos);
    });
    progress.finish();
    let frames = frames.finish()?;
    let r = result.map_err(refuse)?;
    let stats = Stats::of(&r, n_chain);
    let summary = summary_of(
        a,
        &s,
        &spec,
        &setup,
        &r,
        &stats,
        start.elapsed().as_secs_f64(),
    );
    if let Some(o) = &out {
        write_files(o, &r, &stats, &frames, &summary)?;
    }
    match a.format {
        Format::Json => println!("{summary}"),
        Format::Csv => print!("{}", force_csv(&stats.bins, stats.peak.len())),
        Format::Table => print_result(a, &s, &setup, &r, &stats),
    }
    Ok(())
}

/// The scenario, its first cell and the set-up of the options, each checked with the option
/// named.
fn setup_of(a: &CellChainArgs) -> anyhow::Result<(Scenario, CellSpec, CellChainSetup)> {
    let s = load_scenario(&a.scenario)?;
    let spec = cell_spec(&a.cell, &s)?;
    let normal = match &a.normal {
        Some(text) => DVec3::from_array(parse_point(text, "--normal")?),
        None => DVec3::from_array(spec.normal),
    };
    let node_stiffness = a.node_stiffness.unwrap_or(spec.node_stiffness_n_per_m);
    let cell = CellModel {
        drag: a.drag.unwrap_or(spec.drag),
        node_stiffness_n_per_m: node_stiffness,
        ..spec.model()
    };
    let setup = CellChainSetup {
        cell,
        hold: a.chain,
        upstream_m: a.upstream_m,
        offset_x_m: a.offset_x_m,
        normal,
        duration_s: a.duration_s,
        sample_interval_s: a.sample_interval_s,
        ..CellChainSetup::default()
    };
    setup
        .check_options(&s)
        .map_err(|(field, msg)| bad(format!("--{}: {msg}", field.replace('_', "-"))))?;
    Ok((s, spec, setup))
}

/// The error of a failed set-up or run, as the command reports it: bad input (exit 2) where
/// the set-up cannot start.
fn refuse(e: CellChainError) -> anyhow::Error {
    match e {
        CellChainError::Overlap(_) | CellChainError::WashedOut => {
            bad(format!("cell-on-chain: {e}"))
        }
        CellChainError::Dynamics(DynamicsError::StepTooSmall {
            why: StepLimit::ObstacleApproach,
            ..
        }) => {
            anyhow::anyhow!(
                "cell-on-chain: {e}: the cell presses its nodes into the chain beyond \
                 dynamics.max_overlap at this node stiffness; raise --node-stiffness (0.5 N/m \
                 carries the per-node drag's push, docs/CELL.md) or dynamics.max_overlap"
            )
        }
        e => anyhow::anyhow!("cell-on-chain: {e}"),
    }
}

/// The VTK frames of the cell on the chain, one per ms, written as the run goes; the first
/// write error is kept and returned at the end.
struct Frames<'a> {
    out: Option<&'a OutDir>,
    n_chain: usize,
    edges: Vec<(u32, u32)>,
    encoding: FrameEncoding,
    written: Vec<(f64, String)>,
    next_s: f64,
    error: Option<anyhow::Error>,
}

impl<'a> Frames<'a> {
    fn new(
        out: Option<&'a OutDir>,
        n_chain: usize,
        edges: Vec<(u32, u32)>,
        encoding: FrameEncoding,
    ) -> Frames<'a> {
        Frames {
            out,
            n_chain,
            edges,
            encoding,
            written: Vec::new(),
            next_s: 0.0,
            error: None,
        }
    }

    /// Writes a frame of the particles at `pos` (m) when a millisecond has passed.
    fn write(&mut self, smp: &CellSample, pos: &[DVec3]) {
        let Some(o) = self.out else { return };
        if smp.time_s < self.next_s - 1e-12 || self.error.is_some() {
            return;
        }
        let name = format!("frames/cell_{:06}.vtu", self.written.len());
        let species: Vec<i32> = (0..pos.len())
            .map(|i| i32::from(i >= self.n_chain))
            .collect();
        let pts: Vec<[f64; 3]> = pos.iter().map(|p| p.to_array()).collect();
        let species = [PointArray::Int("species", species)];
        let text = vtu_with_lines(&pts, &species, &self.edges, self.encoding);
        if let Err(e) = o.write(&name, text.as_bytes()) {
            self.error = Some(e);
        }
        self.written.push((smp.time_s, name));
        self.next_s += 1e-3;
    }

    /// The frames written (time, file), or the first write error.
    fn finish(self) -> anyhow::Result<Vec<(f64, String)>> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.written),
        }
    }
}

/// What the run gives per bead and in all: 1 ms means, peaks, contact time, the cell's friction.
struct Stats<'a> {
    bins: Vec<Bin<'a>>,
    peak: Vec<f64>,
    mean: Vec<f64>,
    contact_time: f64,
    peak_max: f64,
    peak_net_y: f64,
    peak_balance_y: f64,
    mean_max: f64,
    cell_friction: f64,
}

impl<'a> Stats<'a> {
    fn of(r: &'a CellChainResult, beads: usize) -> Stats<'a> {
        let bins = per_ms(&r.samples);
        let peak: Vec<f64> = (0..beads)
            .map(|b| bins.iter().map(|x| x.force[b]).fold(0.0, f64::max))
            .collect();
        let touching: Vec<&Bin> = bins.iter().filter(|x| x.last.contacts > 0).collect();
        let mean: Vec<f64> = (0..beads)
            .map(|b| {
                if touching.is_empty() {
                    0.0
                } else {
                    touching.iter().map(|x| x.force[b]).sum::<f64>() / touching.len() as f64
                }
            })
            .collect();
        let contact_time = r
            .samples
            .windows(2)
            .filter(|w| w[0].contacts > 0)
            .map(|w| w[1].time_s - w[0].time_s)
            .fold(0.0, |t, d| t + d);
        let peak_max = peak.iter().cloned().fold(0.0, f64::max);
        // The net push along the flow on the whole chain (1 ms means): at most the cell's drag
        // in a quasi-static balance; the magnitudes per bead add the squeeze across it.
        let peak_net_y = bins.iter().map(|b| b.net_y).fold(0.0, f64::max);
        let peak_balance_y = r
            .samples
            .iter()
            .map(|x| x.drag_balance_n.y)
            .fold(0.0, f64::max);
        let mean_max = mean.iter().cloned().fold(0.0, f64::max);
        let cell_friction = r.node_friction_n_s_per_m * (r.final_positions_m.len() - beads) as f64;
        Stats {
            bins,
            peak,
            mean,
            contact_time,
            peak_max,
            peak_net_y,
            peak_balance_y,
            mean_max,
            cell_friction,
        }
    }
}

/// The summary of the run, as `summary.json` and `--format json` give it.
fn summary_of(
    a: &CellChainArgs,
    s: &Scenario,
    spec: &CellSpec,
    setup: &CellChainSetup,
    r: &CellChainResult,
    st: &Stats<'_>,
    wall_s: f64,
) -> serde_json::Value {
    let Stats {
        peak,
        mean,
        contact_time,
        peak_max,
        peak_net_y,
        peak_balance_y,
        mean_max,
        cell_friction,
        ..
    } = st;
    let (contact_time, peak_max, peak_net_y, peak_balance_y, mean_max, cell_friction) = (
        *contact_time,
        *peak_max,
        *peak_net_y,
        *peak_balance_y,
        *mean_max,
        *cell_friction,
    );
    json!({
        "status": "complete",
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "seed": s.seed,
        "chain": name_of(&a.chain),
        "drag": match setup.cell.drag { CellDrag::Spheroid => "spheroid", CellDrag::PerNode => "per-node" },
        "law": law_name(spec.law),
        "constants": {
            "ks_N_per_m2": setup.cell.ks_n_per_m2,
            "k1_N_per_m": setup.cell.k1_n_per_m,
            "area_stiffness_N_per_m": setup.cell.area_stiffness_n_per_m,
            "volume_stiffness_N_per_m2": setup.cell.volume_stiffness_n_per_m2,
            "bending_stiffness_J": setup.cell.bending_stiffness_j,
            "local_area_stiffness_N_per_m": setup.cell.local_area_stiffness_n_per_m,
            "spacing_m": setup.cell.spacing_m,
            "mesh": name_of(&setup.cell.mesh),
            "node_stiffness_N_per_m": setup.cell.node_stiffness_n_per_m,
            "normal": setup.normal.to_array(),
        },
        "chain_y_m": r.chain_y_m,
        "bead_drag_N": r.bead_drag_n,
        "peak_gradient_force_N": r.peak_gradient_n,
        "node_friction_N_s_per_m": r.node_friction_n_s_per_m,
        "cell_friction_N_s_per_m": cell_friction,
        "peak_force_per_bead_N": peak,
        "mean_force_per_bead_N": mean,
        "peak_force_N": peak_max,
        "peak_net_force_along_flow_N": peak_net_y,
        "peak_drag_balance_along_flow_N": peak_balance_y,
        "cell_drag_at_rest_N": cell_friction * s.fluid.mean_velocity_m_per_s,
        "peak_force_over_drag": peak_max / r.bead_drag_n,
        "mean_force_over_drag": mean_max / r.bead_drag_n,
        "passed": r.passed,
        "contact_time_s": crate::output::tidy(contact_time),
        "simulated_s": r.samples.last().map(|x| x.time_s),
        "largest_chain_shift_m": r.samples.iter().map(|x| x.chain_shift_m).fold(0.0, f64::max),
        "beads_off_chain": r.beads_off_chain,
        "wall_time_s": wall_s,
        "scenario_toml": s.to_toml(),
    })
}

/// `force.csv`, `cell.pvd`, `force.png` and `summary.json` into `o`.
fn write_files(
    o: &OutDir,
    r: &CellChainResult,
    st: &Stats<'_>,
    frames: &[(f64, String)],
    summary: &serde_json::Value,
) -> anyhow::Result<()> {
    o.write("force.csv", force_csv(&st.bins, st.peak.len()).as_bytes())?;
    o.write("cell.pvd", pvd(frames).as_bytes())?;
    let panel = force_panel(r, &st.bins);
    o.write_png("force.png", |p| draw_panels(p, &[panel], 1000, 500))?;
    o.write(
        "summary.json",
        serde_json::to_string_pretty(summary)?.as_bytes(),
    )?;
    Ok(())
}

/// The binned forces on each of the `beads` chain beads and the cell's state as CSV.
fn force_csv(bins: &[Bin<'_>], beads: usize) -> String {
    let mut csv = String::from("time_s");
    for b in 0..beads {
        csv.push_str(&format!(",force_bead{b}_N"));
    }
    csv.push_str(",net_force_along_flow_N,cell_x_m,cell_y_m,cell_z_m,axial_m,transverse_m,contacts,chain_shift_m\n");
    for b in bins {
        csv.push_str(&format!("{:e}", b.t));
        for v in &b.force {
            csv.push_str(&format!(",{v:e}"));
        }
        let (last, c) = (b.last, b.last.centre_m);
        csv.push_str(&format!(
            ",{:e},{:e},{:e},{:e},{:e},{:e},{},{:e}\n",
            b.net_y,
            c.x,
            c.y,
            c.z,
            last.axial_m,
            last.transverse_m,
            last.contacts,
            last.chain_shift_m
        ));
    }
    csv
}

/// The force plot: largest force per bead and net push against the bead's drag and peak
/// gradient force.
fn force_panel(r: &CellChainResult, bins: &[Bin<'_>]) -> Panel {
    let log = |v: f64| v.max(1e-30).log10();
    let t_end = bins.last().map_or(1e-3, |x| x.t);
    Panel {
        title: "force of the cell on the chain beads (1 ms means)".into(),
        x_label: "time (ms)".into(),
        y_label: "log10 force (N)".into(),
        series: vec![
            Series {
                label: "largest per bead".into(),
                points: bins
                    .iter()
                    .filter(|x| x.force.iter().any(|f| *f > 0.0))
                    .map(|x| (x.t * 1e3, log(x.force.iter().cloned().fold(0.0, f64::max))))
                    .collect(),
                style: Style::Palette,
                error_bars: Vec::new(),
            },
            Series {
                label: "net push along the flow, whole chain".into(),
                points: bins
                    .iter()
                    .filter(|x| x.net_y > 0.0)
                    .map(|x| (x.t * 1e3, log(x.net_y)))
                    .collect(),
                style: Style::Palette,
                error_bars: Vec::new(),
            },
            Series {
                label: format!("bead drag {:.2e} N", r.bead_drag_n),
                points: vec![(0.0, log(r.bead_drag_n)), (t_end * 1e3, log(r.bead_drag_n))],
                style: Style::Reference,
                error_bars: Vec::new(),
            },
            Series {
                label: format!("peak gradient force {:.2e} N", r.peak_gradient_n),
                points: vec![
                    (0.0, log(r.peak_gradient_n)),
                    (t_end * 1e3, log(r.peak_gradient_n)),
                ],
                style: Style::Reference,
                error_bars: Vec::new(),
            },
        ],
    }
}

/// The result as lines of text.
fn print_result(
    a: &CellChainArgs,
    s: &Scenario,
    setup: &CellChainSetup,
    r: &CellChainResult,
    st: &Stats<'_>,
) {
    let beads = st.peak.len();
    let (peak_max, peak_net_y, contact_time, cell_friction) = (
        st.peak_max,
        st.peak_net_y,
        st.contact_time,
        st.cell_friction,
    );
    println!(
        "chain of {beads} beads at y = {:.4} mm ({}); cell drag {}: {:.3e} N·s/m per node, {:.3e} N·s/m in all",
        r.chain_y_m * 1e3,
        name_of(&a.chain),
        name_of(&setup.cell.drag),
        r.node_friction_n_s_per_m,
        cell_friction
    );
    println!(
        "largest force on one chain bead {:.3e} N (1 ms mean) = {:.2e} × the bead drag {:.3e} N; peak gradient force {:.3e} N",
        peak_max,
        peak_max / r.bead_drag_n,
        r.bead_drag_n,
        r.peak_gradient_n
    );
    println!(
        "largest net push of the cell on the whole chain along the flow {:.3e} N (the cell's drag when held: {:.3e} N)",
        peak_net_y,
        cell_friction * s.fluid.mean_velocity_m_per_s
    );
    let touched = r.samples.iter().any(|x| x.contacts > 0);
    match (touched, r.samples.last()) {
        (false, Some(last)) => println!(
            "the cell did not reach the chain within the simulated {} s: release it closer (--upstream-m) or run longer (--duration-s)",
            crate::output::tidy(last.time_s)
        ),
        _ => println!(
            "in contact for {} s; the cell {} the chain",
            crate::output::tidy(contact_time),
            if r.passed { "passed" } else { "did not pass" }
        ),
    }
}
