//! `inflow = [{ cell_type, rate_per_s }, …]` of a phase: cells that arrive at the inflow plane
//! as Poisson streams, and the checks of the streams and the planes.

use super::validate::{fail, non_negative, positive, show, Check};
use super::Scenario;
use serde::{Deserialize, Serialize};

/// One stream of arriving cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InflowSpec {
    /// The cell type (a name of `[[cell_types]]` or a preset: rbc, wbc, ctc).
    pub cell_type: String,
    /// Mean arrivals per second (a Poisson process from the scenario's seed), 1/s.
    pub rate_per_s: f64,
}

impl Scenario {
    /// The phases' inflows (known types that fit the channel, rates ≥ 0), the planes inside
    /// the channel with the inflow upstream of the outflow, the capture hold > 0.
    pub(super) fn validate_inflow(&self) -> Check {
        let r = &self.run;
        positive("run.capture_hold_s", r.capture_hold_s)?;
        for (i, p) in r.phases.iter().enumerate() {
            for (j, stream) in p.inflow.iter().enumerate() {
                let key = format!("run.phases[{i}].inflow[{j}]");
                non_negative(&format!("{key}.rate_per_s"), stream.rate_per_s)?;
                let Some(kind) = self.cell_type(&stream.cell_type) else {
                    return fail(
                        format!("{key}.cell_type"),
                        format!(
                            "unknown cell type {:?}; known: {}",
                            stream.cell_type,
                            self.cell_type_names().join(", ")
                        ),
                    );
                };
                self.check_fits_height(&kind, &format!("{key}.cell_type"))?;
            }
        }
        let half = 0.5 * self.channel.length_m;
        for (key, plane) in [
            ("run.inflow_y_m", r.inflow_y_m),
            ("run.outflow_y_m", r.outflow_y_m),
        ] {
            if let Some(y) = plane {
                if !(y.is_finite() && y.abs() < half) {
                    return fail(
                        key,
                        format!(
                            "must lie inside the channel, |y| < length_m/2 = {} m, got {}",
                            show(half),
                            show(y)
                        ),
                    );
                }
            }
        }
        if let (Some(a), Some(b)) = (r.inflow_y_m, r.outflow_y_m) {
            if a >= b {
                return fail(
                    "run.outflow_y_m",
                    format!(
                        "must lie downstream of run.inflow_y_m = {} m, got {}",
                        show(a),
                        show(b)
                    ),
                );
            }
        }
        Ok(())
    }

    /// Whether any phase has an inflow stream.
    pub fn has_inflow(&self) -> bool {
        self.run.phases.iter().any(|p| !p.inflow.is_empty())
    }

    /// Whether a cell of the run can bind to beads: a `[[cells]]` entry, or a cell type an
    /// inflow brings, with `adhesion`.
    pub fn has_adhesion(&self) -> bool {
        let arriving = (self.run.phases.iter().flat_map(|p| &p.inflow))
            .filter_map(|i| self.cell_type(&i.cell_type));
        (self.resolved_cells().into_iter().chain(arriving)).any(|c| c.adhesion.is_some())
    }
}
