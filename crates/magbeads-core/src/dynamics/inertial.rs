//! The inertial integrator: Newton's equations m dv/dt = F(x) + ζ(u(x) − v) for every bead,
//! advanced by leapfrog (velocity Verlet) with a fixed step, Stokes drag taken implicitly
//! (trapezoidal in v, so it is stable for any step), contacts as explicit springs. The state
//! holds x_n and v_{n−½}:
//! v_{n+½} = [v_{n−½}(1 − dtζ/2m) + dt/m (F_n + ζ u_n)] / (1 + dtζ/2m), x_{n+1} = x_n + dt v_{n+½}.
//! Optional Yade-style local damping reduces each component of F_n by λ|F_n| against the
//! velocity. The step must resolve the contact oscillation (dt ≪ √(m/k) ≈ 9 ns for the default
//! bead and spring), so this integrator is for comparison with the overdamped one on short runs.

use super::{DynamicsError, Simulation, StepLimit};
use std::time::Instant;

impl Simulation {
    /// The fixed step of the inertial integrator, s: `inertial_dt_s`, or a tenth of the
    /// shortest contact oscillation time √(m/k) over the species.
    pub fn inertial_dt(&self) -> f64 {
        let set = &self.settings;
        if set.inertial_dt_s > 0.0 {
            set.inertial_dt_s
        } else {
            self.species
                .iter()
                .map(|s| 0.1 * (s.mass_kg / s.contact_stiffness_n_per_m).sqrt())
                .fold(f64::INFINITY, f64::min)
        }
    }

    /// One step of the inertial integrator of at most `t_limit − time` (s).
    pub(super) fn step_inertial(&mut self, t_limit: f64) -> Result<(), DynamicsError> {
        let n = self.state.pos.len();
        if self.state.velocity.len() != n {
            // Start from the fluid's velocity plus the overdamped drift of the forces.
            self.state.velocity.clear();
            self.evaluate()?;
            self.state.velocity.extend_from_slice(&self.eval.velocity);
        } else {
            self.evaluate()?;
        }
        let t0 = Instant::now();
        let dt_full = self.inertial_dt();
        let remaining = t_limit - self.state.time_s;
        let (dt, truncated) = if dt_full < remaining {
            (dt_full, false)
        } else {
            (remaining, true)
        };
        let lambda = self.settings.local_damping;
        let s = &mut self.state;
        self.delta.clear();
        for i in 0..n {
            let (m, zeta) = (self.columns.mass[i], self.columns.friction[i]);
            let damp = dt * zeta / (2.0 * m);
            let mut f = self.eval.force[i];
            if lambda > 0.0 {
                let v = s.velocity[i];
                for c in 0..3 {
                    if v[c] != 0.0 {
                        f[c] -= lambda * f[c].abs() * v[c].signum();
                    }
                }
            }
            let u = self.eval.fluid[i];
            let v = (s.velocity[i] * (1.0 - damp) + dt / m * (f + zeta * u)) / (1.0 + damp);
            s.velocity[i] = v;
            s.pos[i] += dt * v;
            self.delta.push(dt * v);
        }
        super::friction::advance(&self.contacts, &self.delta, &mut s.tangential_springs);
        s.time_s = if truncated { t_limit } else { s.time_s + dt };
        s.dt_s = dt_full;
        s.steps += 1;
        s.dt_range_s = [s.dt_range_s[0].min(dt), s.dt_range_s[1].max(dt)];
        self.limiter = StepLimit::InertialStep;
        *s.step_limiters
            .entry(self.limiter.name().into())
            .or_default() += 1;
        self.remove_washed_out();
        self.times.integrate_s += t0.elapsed().as_secs_f64();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::dynamics::Integrator;
    use crate::scenario::{PhaseSpec, Scenario};
    use glam::DVec3;

    /// A uniform field along z (no sheets), uniform flow, the inertial integrator.
    fn inertial(bias: f64, flow: f64) -> Scenario {
        let mut s = Scenario::default();
        s.magnet.sheets.clear();
        s.fluid.mean_velocity_m_per_s = flow;
        s.run.phases = vec![PhaseSpec {
            duration_s: 1.0,
            bias_t: [0.0, 0.0, bias],
            output_interval_s: None,
            inflow: Vec::new(),
        }];
        s.dynamics.integrator = Integrator::Inertial;
        s
    }

    #[test]
    fn a_bead_at_rest_relaxes_to_the_flow_with_the_stokes_time() {
        let s = inertial(0.0, 460e-6);
        let mut sim = s.simulation(vec![DVec3::ZERO]);
        sim.state.velocity = vec![DVec3::ZERO];
        let tau = sim.species[0].mass_kg / sim.species[0].friction_n_s_per_m;
        let dt = sim.inertial_dt();
        assert!(dt < 0.2 * tau, "dt {dt:e} vs τ {tau:e}");
        while sim.state.time_s < 2.0 * tau {
            sim.step(2.0 * tau).unwrap();
        }
        // v(t) = u (1 − e^{−t/τ}); the trapezoidal drag is second order in dt/τ.
        let expected = 460e-6 * (1.0 - (-2.0f64).exp());
        let v = sim.state.velocity[0].y;
        assert!(
            (v - expected).abs() < 1e-3 * expected,
            "{v:e} vs {expected:e}"
        );
        // Leapfrog starts from v = 0 half a step back: the position lags by about u·dt/2.
        let y = sim.state.pos[0].y;
        let y_expected = 460e-6 * (2.0 * tau - tau * (1.0 - (-2.0f64).exp()));
        assert!(
            (y - y_expected).abs() < 460e-6 * dt,
            "{y:e} vs {y_expected:e}"
        );
    }

    /// Two beads 0.2 µm apart along z, run to `t` (s) with the scenario `s`.
    fn pair_after(s: &Scenario, t: f64) -> crate::dynamics::Simulation {
        let mut sim = s.simulation(vec![
            DVec3::new(0.0, 0.0, -1.1e-6),
            DVec3::new(0.0, 0.0, 1.1e-6),
        ]);
        while sim.state.time_s < t {
            sim.step(t).unwrap();
        }
        sim
    }

    #[test]
    fn two_beads_along_the_field_collide_and_settle_at_contact() {
        let s = inertial(0.5, 0.0);
        let t_end = 3e-6;
        let sim = pair_after(&s, t_end);
        let d = (sim.state.pos[1] - sim.state.pos[0]).length();
        assert!((d - 2e-6).abs() < 0.01e-6, "distance {d:e}");
        assert!(sim.state.velocity.iter().all(|v| v.length() < 1e-3));
        assert!((sim.state.pos[0] + sim.state.pos[1]).length() < 1e-12);
        // The overdamped integrator brings the same pair to the same contact.
        let mut over = s.clone();
        over.dynamics.integrator = Integrator::Overdamped;
        let od = pair_after(&over, t_end);
        let d_od = (od.state.pos[1] - od.state.pos[0]).length();
        assert!((d - d_od).abs() < 1e-3 * 2e-6, "{d:e} vs {d_od:e}");
    }

    #[test]
    fn local_damping_removes_energy_faster() {
        let run = |lambda: f64| {
            let mut s = inertial(0.5, 0.0);
            s.dynamics.local_damping = lambda;
            pair_after(&s, 0.3e-6).state.velocity[0].length()
        };
        assert!(run(0.7) < run(0.0));
    }
}
