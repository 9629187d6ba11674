//! What a run with arriving cells writes about them: `cells.csv` (a row per cell: type,
//! diameter, arrival and departure, fate, stops, last position) and the `cells` block of
//! `summary.json` (per type: counts, capture fraction and its Wilson interval; the planes).

use crate::output::OutDir;
use magbeads_core::dynamics::Simulation;
use magbeads_core::scenario::Scenario;
use magbeads_core::traffic::fate::{count_by_type, fate_of, CellFate};
use serde_json::{json, Value};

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
    let mut csv = String::from(
        "cell,type,diameter_m,arrival_s,departure_s,fate,stops,stopped_s,first_stop_y_m,last_x_m,last_y_m,last_z_m\n",
    );
    for (b, f) in bodies.iter().zip(&fates) {
        let diameter = s
            .cell_type(&b.kind)
            .map_or(f64::NAN, |k| k.cell_shape().diameter_m());
        let last = b.track.last().copied().unwrap_or([f64::NAN; 4]);
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
        csv.push_str(&format!(
            "{},{},{diameter:e},{:e},{},{},{},{:e},{},{:e},{:e},{:e}\n",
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
        ));
    }
    out.write("cells.csv", csv.as_bytes())?;
    let kinds: Vec<&str> = bodies.iter().map(|b| b.kind.as_str()).collect();
    let by_type = count_by_type(&kinds, &fates.iter().map(|f| f.fate).collect::<Vec<_>>());
    let planes = sim.state.traffic_planes_y_m;
    Ok(Some(json!({
        "arrived": bodies.len(),
        "inflow_y_m": planes.map(|p| p[0]),
        "outflow_y_m": planes.map(|p| p[1]),
        "capture_hold_s": hold,
        "by_type": by_type,
    })))
}
