//! Semantic checks of a parsed scenario: every value in range, with the dotted key that is wrong.

use super::Scenario;

pub(super) type Check = Result<(), (String, String)>;

pub(super) fn fail(key: impl Into<String>, msg: impl Into<String>) -> Check {
    Err((key.into(), msg.into()))
}

/// A number as a user reads it: plain between 1e-4 and 1e6, in exponent form outside, and a
/// non-finite value quoted as the user wrote it (`nan`, `inf`).
pub fn show(v: f64) -> String {
    if !v.is_finite() {
        format!(
            "`{}`",
            if v.is_nan() {
                "nan"
            } else if v > 0.0 {
                "inf"
            } else {
                "-inf"
            }
        )
    } else if v == 0.0 || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub(super) fn positive(key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        fail(key, format!("must be a finite number > 0, got {}", show(v)))
    }
}

pub(super) fn non_negative(key: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        fail(
            key,
            format!("must be a finite number >= 0, got {}", show(v)),
        )
    }
}

pub(super) fn finite3(key: &str, v: &[f64; 3]) -> Check {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => fail(format!("{key}[{i}]"), "must be finite"),
        None => Ok(()),
    }
}

/// Largest magnitude of a pole density, polarisation or bias, T: an order of magnitude above
/// any permanent magnet or lab coil, far below where the field's arithmetic would overflow.
pub const MAX_FLUX_T: f64 = 100.0;

/// A flux density (a component or a pole density) within ±[`MAX_FLUX_T`].
fn flux(key: &str, v: f64) -> Check {
    if v.is_finite() && v.abs() <= MAX_FLUX_T {
        Ok(())
    } else {
        fail(
            key,
            format!(
                "must be a finite flux density within ±{MAX_FLUX_T} T, got {}",
                show(v)
            ),
        )
    }
}

/// Three flux-density components, each within ±[`MAX_FLUX_T`].
fn flux3(key: &str, v: &[f64; 3]) -> Check {
    for (i, x) in v.iter().enumerate() {
        flux(&format!("{key}[{i}]"), *x)?;
    }
    Ok(())
}

/// Largest susceptibility accepted: far above any soft-magnetic bead (the sphere's effective
/// χ saturates at 3 with demagnetisation).
pub const MAX_SUSCEPTIBILITY: f64 = 1e6;

/// Largest extent of the channel, m: far beyond any microfluidic chip.
pub const MAX_CHANNEL_M: f64 = 1.0;
/// Largest coordinate or size of a magnet's part, m.
pub const MAX_MAGNET_M: f64 = 10.0;

/// Three coordinates, each finite and within ±`limit` (m).
fn within3(key: &str, v: &[f64; 3], limit: f64) -> Check {
    finite3(key, v)?;
    match v.iter().position(|x| x.abs() > limit) {
        Some(i) => fail(
            format!("{key}[{i}]"),
            format!("must lie within ±{limit} m, got {}", show(v[i])),
        ),
        None => Ok(()),
    }
}

/// A susceptibility in [0, [`MAX_SUSCEPTIBILITY`]].
fn susceptibility(key: &str, v: f64) -> Check {
    non_negative(key, v)?;
    if v > MAX_SUSCEPTIBILITY {
        return fail(
            key,
            format!("must be at most {MAX_SUSCEPTIBILITY:e}, got {}", show(v)),
        );
    }
    Ok(())
}

/// Most entries of a list of study values (susceptibilities, biases).
const MAX_LIST: usize = 10_000;
/// Most early frames per phase (`run.early_frames`).
const MAX_EARLY_FRAMES: usize = 1_000;

/// A list of at most [`MAX_LIST`] entries.
fn short_list(key: &str, len: usize) -> Check {
    if len <= MAX_LIST {
        Ok(())
    } else {
        fail(
            key,
            format!("has {len} entries, more than the limit of {MAX_LIST}"),
        )
    }
}

impl Scenario {
    /// Checks every value, table by table; on failure returns the dotted key and what is wrong
    /// with it.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.version != 1 {
            return fail(
                "version",
                format!(
                    "unsupported format version {} (this magbeads reads 1)",
                    self.version
                ),
            );
        }
        self.validate_channel()?;
        self.validate_beads()?;
        self.validate_magnet()?;
        self.validate_fluid()?;
        self.validate_equilibrium()?;
        self.validate_run()?;
        self.validate_dynamics()?;
        self.validate_dipoles()?;
        self.validate_induction()?;
        self.validate_cell_types()?;
        self.validate_inflow()?;
        self.validate_cells()
    }

    /// `[channel]`: positive extents below the limit.
    fn validate_channel(&self) -> Check {
        let c = &self.channel;
        positive("channel.width_m", c.width_m)?;
        positive("channel.length_m", c.length_m)?;
        positive("channel.height_m", c.height_m)?;
        for (key, v) in [
            ("channel.width_m", c.width_m),
            ("channel.length_m", c.length_m),
            ("channel.height_m", c.height_m),
        ] {
            if v > MAX_CHANNEL_M {
                return fail(
                    key,
                    format!("must be at most {MAX_CHANNEL_M} m, got {}", show(v)),
                );
            }
        }
        Ok(())
    }

    /// `[beads]`: radius or its distribution, material, and a bead that fits the channel.
    fn validate_beads(&self) -> Check {
        let c = &self.channel;
        let b = &self.beads;
        match b.radius_m {
            super::BeadRadius::Fixed(a) => positive("beads.radius_m", a)?,
            super::BeadRadius::LogNormal { mean_m, cv } => {
                positive("beads.radius_m.mean_m", mean_m)?;
                if !(cv.is_finite() && (0.0..=super::MAX_RADIUS_CV).contains(&cv)) {
                    return fail(
                        "beads.radius_m.cv",
                        format!(
                            "must be between 0 and {} (a log-normal coefficient of variation), got {}",
                            super::MAX_RADIUS_CV,
                            show(cv)
                        ),
                    );
                }
            }
        }
        susceptibility("beads.susceptibility", b.susceptibility)?;
        positive("beads.saturation_T", b.saturation_t)?;
        positive("beads.density_kg_per_m3", b.density_kg_per_m3)?;
        // The largest bead a draw can give must fit.
        let diameter = 2.0 * b.radius_m.max_m();
        for (key, extent) in [
            ("channel.width_m", c.width_m),
            ("channel.height_m", c.height_m),
            ("channel.length_m", c.length_m),
        ] {
            if extent <= diameter {
                return fail(key, format!("the channel ({extent} m) must be larger than a bead (diameter {diameter} m)"));
            }
        }
        Ok(())
    }

    /// `[magnet]`: bias, sheets (one zero extent each) and cuboids within the limits.
    fn validate_magnet(&self) -> Check {
        let m = &self.magnet;
        flux3("magnet.bias_T", &m.bias_t)?;
        for (i, s) in m.sheets.iter().enumerate() {
            let key = format!("magnet.sheets[{i}]");
            within3(&format!("{key}.center_m"), &s.center_m, MAX_MAGNET_M)?;
            within3(&format!("{key}.size_m"), &s.size_m, MAX_MAGNET_M)?;
            let zeros = s.size_m.iter().filter(|v| **v == 0.0).count();
            if zeros != 1 || s.size_m.iter().any(|v| *v < 0.0) {
                return fail(
                    format!("{key}.size_m"),
                    format!("a sheet needs exactly one zero extent (its normal) and two positive ones, got {:?}", s.size_m),
                );
            }
            flux(&format!("{key}.pole_density_T"), s.pole_density_t)?;
        }
        for (i, cub) in m.cuboids.iter().enumerate() {
            let key = format!("magnet.cuboids[{i}]");
            within3(&format!("{key}.center_m"), &cub.center_m, MAX_MAGNET_M)?;
            within3(&format!("{key}.size_m"), &cub.size_m, MAX_MAGNET_M)?;
            flux3(&format!("{key}.polarization_T"), &cub.polarization_t)?;
            for (k, v) in cub.size_m.iter().enumerate() {
                positive(&format!("{key}.size_m[{k}]"), *v)?;
            }
        }
        Ok(())
    }

    /// `[fluid]`: viscosity, density, a finite mean velocity, and a hydrodynamic model with the
    /// duct's profile (a plug flow beside no-slip walls has no meaning in a model of the walls).
    fn validate_fluid(&self) -> Check {
        let f = &self.fluid;
        positive("fluid.viscosity_Pa_s", f.viscosity_pa_s)?;
        positive("fluid.density_kg_per_m3", f.density_kg_per_m3)?;
        if !f.mean_velocity_m_per_s.is_finite() {
            return fail("fluid.mean_velocity_m_per_s", "must be finite");
        }
        if f.hydrodynamics != crate::hydro::Hydrodynamics::FreeDraining
            && f.profile != crate::fluid::FlowProfile::Poiseuille
        {
            return fail(
                "fluid.hydrodynamics",
                format!(
                    "\"{}\" models the no-slip walls and needs fluid.profile = \"poiseuille\" (a plug \
                     flow slips along them); set the profile, or use \"free-draining\"",
                    f.hydrodynamics.name()
                ),
            );
        }
        Ok(())
    }

    /// `[equilibrium]`: short lists of χ and bias, a step and a drift fraction that make sense.
    fn validate_equilibrium(&self) -> Check {
        let c = &self.channel;
        let e = &self.equilibrium;
        short_list("equilibrium.susceptibilities", e.susceptibilities.len())?;
        short_list("equilibrium.bias_T", e.bias_t.len())?;
        for (i, chi) in e.susceptibilities.iter().enumerate() {
            susceptibility(&format!("equilibrium.susceptibilities[{i}]"), *chi)?;
        }
        for (i, v) in e.bias_t.iter().enumerate() {
            flux(&format!("equilibrium.bias_T[{i}]"), *v)?;
        }
        positive("equilibrium.step_m", e.step_m)?;
        if e.step_m > 0.05 * c.length_m {
            return fail(
                "equilibrium.step_m",
                format!(
                    "must be at most 5 % of channel.length_m ({} m)",
                    0.05 * c.length_m
                ),
            );
        }
        if !(e.drift_fraction > 0.0 && e.drift_fraction < 1.0) {
            return fail(
                "equilibrium.drift_fraction",
                format!(
                    "must lie strictly between 0 and 1, got {}",
                    e.drift_fraction
                ),
            );
        }
        Ok(())
    }

    /// `[run]`: density, a wrapping box inside the channel, cadences and phases.
    fn validate_run(&self) -> Check {
        let (c, b) = (&self.channel, &self.beads);
        let r = &self.run;
        if !(r.bead_density >= 0.0 && r.bead_density < 0.5) {
            return fail(
                "run.bead_density",
                format!("must lie in [0, 0.5), got {}", show(r.bead_density)),
            );
        }
        if r.box_y_m[0] >= r.box_y_m[1] || r.box_y_m.iter().any(|y| !y.is_finite()) {
            return fail(
                "run.box_y_m",
                format!(
                    "needs finite [low, high] with low < high, got {:?}",
                    r.box_y_m
                ),
            );
        }
        if r.box_y_m[0] < -0.5 * c.length_m || r.box_y_m[1] > 0.5 * c.length_m {
            return fail(
                "run.box_y_m",
                "the wrapping box must lie inside the channel",
            );
        }
        if r.box_y_m[1] - r.box_y_m[0] <= 2.0 * b.radius_m.max_m() {
            return fail("run.box_y_m", "the wrapping box must be longer than a bead");
        }
        positive("run.output_interval_s", r.output_interval_s)?;
        positive("run.early_frames_from_s", r.early_frames_from_s)?;
        if r.early_frames > MAX_EARLY_FRAMES {
            return fail(
                "run.early_frames",
                format!("at most {MAX_EARLY_FRAMES} per phase"),
            );
        }
        positive("run.checkpoint_interval_s", r.checkpoint_interval_s)?;
        if r.phases.is_empty() {
            return fail("run.phases", "a run needs at least one phase");
        }
        for (i, p) in r.phases.iter().enumerate() {
            positive(&format!("run.phases[{i}].duration_s"), p.duration_s)?;
            flux3(&format!("run.phases[{i}].bias_T"), &p.bias_t)?;
            if let Some(dt) = p.output_interval_s {
                positive(&format!("run.phases[{i}].output_interval_s"), dt)?;
            }
        }
        Ok(())
    }

    /// `[dynamics]`: step control, contact model, friction and the inertial integrator.
    fn validate_dynamics(&self) -> Check {
        let d = &self.dynamics;
        positive(
            "dynamics.max_relative_displacement",
            d.max_relative_displacement,
        )?;
        if !(d.max_gap_closure > 0.0 && d.max_gap_closure < 1.0) {
            return fail("dynamics.max_gap_closure", "must lie in (0, 1)");
        }
        if !(d.max_sliding > 0.0 && d.max_sliding <= 0.5) {
            return fail("dynamics.max_sliding", "must lie in (0, 0.5] (rad)");
        }
        positive("dynamics.max_deviation", d.max_deviation)?;
        positive("dynamics.max_displacement_m", d.max_displacement_m)?;
        positive("dynamics.dt_min_s", d.dt_min_s)?;
        positive("dynamics.dt_initial_s", d.dt_initial_s)?;
        positive("dynamics.dt_max_s", d.dt_max_s)?;
        if !(d.dt_min_s <= d.dt_initial_s && d.dt_initial_s <= d.dt_max_s) {
            return fail(
                "dynamics.dt_initial_s",
                "need dt_min_s <= dt_initial_s <= dt_max_s",
            );
        }
        positive(
            "dynamics.contact_stiffness_N_per_m",
            d.contact_stiffness_n_per_m,
        )?;
        positive("dynamics.max_overlap", d.max_overlap)?;
        if d.near_cutoff.is_nan() || d.near_cutoff < 2.0 {
            return fail(
                "dynamics.near_cutoff",
                format!(
                    "must be at least 2 radii (contact), got {}",
                    show(d.near_cutoff)
                ),
            );
        }
        if d.watch_cutoff.is_nan() || d.watch_cutoff < d.near_cutoff {
            return fail(
                "dynamics.watch_cutoff",
                "must be at least dynamics.near_cutoff",
            );
        }
        if !(d.friction_coefficient >= 0.0 && d.friction_coefficient.is_finite()) {
            return fail(
                "dynamics.friction_coefficient",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    d.friction_coefficient
                ),
            );
        }
        if !(d.inertial_dt_s >= 0.0 && d.inertial_dt_s.is_finite()) {
            return fail(
                "dynamics.inertial_dt_s",
                "must be a finite number >= 0 (0: automatic)",
            );
        }
        if !(0.0..1.0).contains(&d.local_damping) {
            return fail("dynamics.local_damping", "must lie in [0, 1)");
        }
        self.validate_stepping()
    }

    /// `dynamics.stepping = "multi-rate"` only where it is built: overdamped, free-draining,
    /// frictionless.
    fn validate_stepping(&self) -> Check {
        use crate::dynamics::{Integrator, Stepping};
        let d = &self.dynamics;
        if d.stepping != Stepping::MultiRate {
            return Ok(());
        }
        let refusal = if d.integrator == Integrator::Inertial {
            Some("serves the overdamped integrator, not integrator = \"inertial\"")
        } else if d.friction_coefficient != 0.0 {
            Some("does not carry frictional contacts yet (dynamics.friction_coefficient > 0)")
        } else if self.fluid.hydrodynamics != crate::hydro::Hydrodynamics::FreeDraining {
            Some("needs fluid.hydrodynamics = \"free-draining\" (its clusters feel no flow of the others)")
        } else {
            None
        };
        match refusal {
            Some(why) => fail(
                "dynamics.stepping",
                format!("\"multi-rate\" {why}; use \"global\""),
            ),
            None => Ok(()),
        }
    }

    /// `[dipoles]`: the accuracy P3M can reach, a positive retune fraction.
    fn validate_dipoles(&self) -> Check {
        let dp = &self.dipoles;
        if !(dp.accuracy >= 1e-6 && dp.accuracy < 0.1) {
            return fail(
                "dipoles.accuracy",
                format!(
                    "must lie in [1e-6, 0.1) (open-boundary P3M reaches about 1e-6), got {}",
                    show(dp.accuracy)
                ),
            );
        }
        positive("dipoles.retune", dp.retune)?;
        Ok(())
    }

    /// `[induction]`: tolerance above round-off, iterations, relaxation.
    fn validate_induction(&self) -> Check {
        let ind = &self.induction;
        if !(ind.tolerance >= 1e-13 && ind.tolerance < 1.0) {
            return fail(
                "induction.tolerance",
                format!(
                    "must lie in [1e-13, 1): below 1e-13 the relative change of the moments cannot fall under round-off, got {}",
                    show(ind.tolerance)
                ),
            );
        }
        if ind.max_iterations == 0 {
            return fail("induction.max_iterations", "must be at least 1");
        }
        if !(ind.relaxation > 0.0 && ind.relaxation <= 1.0) {
            return fail(
                "induction.relaxation",
                format!("must lie in (0, 1], got {}", show(ind.relaxation)),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::Scenario;

    fn key_of(edit: impl FnOnce(&mut Scenario)) -> String {
        let mut s = Scenario::default();
        edit(&mut s);
        s.validate().unwrap_err().0
    }

    #[test]
    fn each_bad_value_names_its_key() {
        assert!(Scenario::default().validate().is_ok());
        assert_eq!(
            key_of(|s| s.beads.radius_m = crate::scenario::BeadRadius::Fixed(-1e-6)),
            "beads.radius_m"
        );
        assert_eq!(
            key_of(|s| s.beads.susceptibility = -0.1),
            "beads.susceptibility"
        );
        assert_eq!(
            key_of(|s| s.beads.radius_m = crate::scenario::BeadRadius::Fixed(30e-6)),
            "channel.width_m"
        );
        assert_eq!(key_of(|s| s.channel.height_m = 1.5e-6), "channel.height_m");
        assert_eq!(
            key_of(|s| s.magnet.sheets[1].size_m = [1e-3, 0.0, 0.0]),
            "magnet.sheets[1].size_m"
        );
        assert_eq!(
            key_of(|s| s.magnet.bias_t[2] = f64::NAN),
            "magnet.bias_T[2]"
        );
        assert_eq!(
            key_of(|s| s.fluid.viscosity_pa_s = 0.0),
            "fluid.viscosity_Pa_s"
        );
        assert_eq!(
            key_of(|s| s.fluid.hydrodynamics = crate::hydro::Hydrodynamics::Brinkman),
            "fluid.hydrodynamics"
        );
        assert_eq!(
            key_of(|s| s.equilibrium.drift_fraction = 1.0),
            "equilibrium.drift_fraction"
        );
        assert_eq!(key_of(|s| s.version = 2), "version");
        assert_eq!(
            key_of(|s| s.magnet.sheets[0].pole_density_t = 1e300),
            "magnet.sheets[0].pole_density_T"
        );
        assert_eq!(
            key_of(|s| s.run.phases[1].bias_t[2] = -101.0),
            "run.phases[1].bias_T[2]"
        );
        assert_eq!(
            key_of(|s| s.equilibrium.bias_t = vec![0.5; 1_000_000]),
            "equilibrium.bias_T"
        );
        assert_eq!(
            key_of(|s| s.induction.tolerance = 1e-300),
            "induction.tolerance"
        );
    }
}
