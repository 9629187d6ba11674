//! What a run with arriving cells writes about them: `cells.csv` (a row per cell: type,
//! diameter, arrival and departure, fate, stops, last position, contacts with beads, the
//! largest force on a bead, the largest stretch), `filter.png` (their paths by
//! fate) and the `cells` block of `summary.json` (per type: counts, capture fraction and its
//! Wilson interval; the planes; the array's health since the first arrival).

use crate::output::OutDir;
use crate::plot::{draw_panels, Panel, Series, Style};
use magbeads_core::dynamics::Simulation;
use magbeads_core::scenario::Scenario;
use magbeads_core::traffic::fate::{count_by_type, fate_of, CellFate};
use magbeads_core::traffic::health::{health, snapshot};
use serde_json::{json, Value};

/// The chain (at the end of the run) of each bead, by the bead's stable id.
fn chain_of_bead_id(sim: &Simulation) -> std::collections::HashMap<u32, usize> {
    let stats = magbeads_core::analysis::chains_of(sim);
    (stats.chains.iter().enumerate())
        .flat_map(|(c, ch)| ch.members.iter().map(move |&i| (sim.state.ids[i], c)))
        .collect()
}

/// How many chains (as they are at the end) hold beads of `beads` (stable ids).
fn chains_touched(beads: &[u32], chain_of_id: &std::collections::HashMap<u32, usize>) -> usize {
    let mut chains: Vec<usize> = beads
        .iter()
        .filter_map(|id| chain_of_id.get(id).copied())
        .collect();
    chains.sort_unstable();
    chains.dedup();
    chains.len()
}

/// Writes `cells.csv` of the cells that joined `sim` and returns the summary's `cells` block;
/// `None` (and no file) when the scenario has no inflow.
pub fn write_cells(out: &OutDir, sim: &Simulation, s: &Scenario) -> anyhow::Result<Option<Value>> {
    if !s.has_inflow() {
        return Ok(None);
    }
    let end = sim.state.time_s;
    let (u, hold) = (s.fluid.mean_velocity_m_per_s, s.run.capture_hold_s);
    let bodies = &sim.state.bodies;
    let fates: Vec<CellFate> = bodies.iter().map(|b| fate_of(b, u, hold, end)).collect();
    let chain_of_id = chain_of_bead_id(sim);
    let mut csv = String::from(
        "cell,type,diameter_m,arrival_s,departure_s,fate,stops,stopped_s,first_stop_y_m,last_x_m,last_y_m,last_z_m,bead_contacts,bead_contact_s,largest_bead_force_N,largest_stretch,bonds_at_end,bonds_formed,beads_touched,chains_touched\n",
    );
    for (b, f) in bodies.iter().zip(&fates) {
        let diameter = s
            .cell_type(&b.kind)
            .map_or(f64::NAN, |k| k.cell_shape().diameter_m());
        let last = b.track.last().copied().unwrap_or([f64::NAN; 4]);
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
        csv.push_str(&format!(
            "{},{},{diameter:e},{:e},{},{},{},{:e},{},{:e},{:e},{:e},{},{:e},{:e},{:e},{},{},{},{}\n",
            b.id,
            b.kind,
            b.joined_s,
            opt(b.left_s),
            f.fate.name(),
            f.stops.len(),
            f.stops.iter().fold(0.0, |sum, st| sum + st.duration_s),
            opt(f.stops.first().map(|st| st.at_m[1])),
            last[1],
            last[2],
            last[3],
            b.contact.episodes,
            b.contact.time_s,
            b.contact.largest_force_n,
            b.contact.largest_stretch,
            b.bonds,
            b.bonds_formed,
            b.contact.beads_touched.len(),
            chains_touched(&b.contact.beads_touched, &chain_of_id),
        ));
    }
    out.write("cells.csv", csv.as_bytes())?;
    let planes = sim.state.traffic_planes_y_m;
    let panel = paths_panel(sim, &fates, planes);
    out.write_png("filter.png", |p| draw_panels(p, &[panel], 1000, 420))?;
    let kinds: Vec<&str> = bodies.iter().map(|b| b.kind.as_str()).collect();
    let by_type = count_by_type(&kinds, &fates.iter().map(|f| f.fate).collect::<Vec<_>>());
    let health =
        (sim.state.array_at_first_arrival.as_ref()).map(|before| health(before, &snapshot(sim)));
    Ok(Some(json!({
        "arrived": bodies.len(),
        "array_health": health,
        "inflow_y_m": planes.map(|p| p[0]),
        "outflow_y_m": planes.map(|p| p[1]),
        "capture_hold_s": hold,
        "by_type": by_type,
    })))
}

/// The top view of every cell's path (y along the flow in mm, x across in µm), coloured by its
/// fate, with the inflow and outflow planes.
fn paths_panel(sim: &Simulation, fates: &[CellFate], planes: Option<[f64; 2]>) -> Panel {
    let mut series = Vec::new();
    let mut named = Vec::new();
    for (b, f) in sim.state.bodies.iter().zip(fates) {
        let label = if named.contains(&f.fate) {
            String::new()
        } else {
            named.push(f.fate);
            let n = fates.iter().filter(|g| g.fate == f.fate).count();
            format!("{} ({n})", f.fate.name())
        };
        series.push(Series {
            label,
            points: b.track.iter().map(|s| (s[2] * 1e3, s[1] * 1e6)).collect(),
            style: Style::Colour(f.fate.index() as usize),
            error_bars: Vec::new(),
        });
    }
    let half = 0.5 * sim.walls.half_width * 2.0 * 1e6;
    for (name, y) in ["inflow plane", "outflow plane"]
        .iter()
        .zip(planes.unwrap_or([f64::NAN; 2]))
    {
        if y.is_finite() {
            series.push(Series {
                label: name.to_string(),
                points: vec![(y * 1e3, -half), (y * 1e3, half)],
                style: Style::Reference,
                error_bars: Vec::new(),
            });
        }
    }
    Panel {
        title: format!(
            "Cells through the array: {} arrived (paths from above)",
            fates.len()
        ),
        x_label: "y along the flow (mm)".into(),
        y_label: "x across the channel (µm)".into(),
        series,
    }
}

/// For each particle of `sim`, the fate of its arriving cell so far, as of the last sample of
/// its track (0 in the array, 1 captured: held over the `capture_hold_s` before it); −1 for
/// the others.
pub fn fate_so_far(sim: &Simulation, s: &Scenario) -> Vec<i32> {
    let (u, hold) = (s.fluid.mean_velocity_m_per_s, s.run.capture_hold_s);
    let code: Vec<i32> = (sim.state.bodies.iter())
        .map(|b| {
            let seen = b.track.last().map_or(sim.state.time_s, |t| t[0]);
            fate_of(b, u, hold, seen).fate
        })
        .map(|fate| fate.index())
        .collect();
    sim.joined_body_of()
        .into_iter()
        .map(|b| if b < 0 { -1 } else { code[b as usize] })
        .collect()
}
