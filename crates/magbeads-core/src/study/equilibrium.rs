//! Single-bead equilibrium (paper, "Single particle equilibrium position"): a bead on the channel
//! axis (x = z = 0) feels the gradient force F_g = (m·∇)B of the magnet plus bias and the Stokes
//! drag F_d of the flow. y0 is the first point downstream of y = 0 where F_d + F_g,y = 0; a bead
//! with no such point inside the channel is washed out. The drift time is that of an overdamped
//! bead released at y = 0 until it reaches `drift_fraction`·y0: t = ∫ dy / (u + F_g,y/ζ).

use crate::field::{FieldError, Magnet};
use crate::fluid::Flow;
use crate::moment::MomentLaw;
use crate::scenario::Scenario;
use glam::DVec3;

/// Tolerance of the refined y0, m.
pub const Y0_TOLERANCE_M: f64 = 1e-10;

/// Largest bias searched for the smallest holding bias (`magbeads equilibrium`), T.
pub const MAX_HOLDING_BIAS_T: f64 = 10.0;

/// A bead on the channel axis in a given magnet, bias and flow.
#[derive(Clone, Debug)]
pub struct AxialBead {
    /// Magnet including the bias.
    pub magnet: Magnet,
    /// Moment law of the bead.
    pub law: MomentLaw,
    /// Flow.
    pub flow: Flow,
    /// Bead radius, m.
    pub radius: f64,
    /// Downstream end of the channel (y of the open end), m.
    pub y_end: f64,
}

/// Sampled forces along the axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceCurve {
    /// Positions y, m.
    pub y_m: Vec<f64>,
    /// Gradient force along y, N.
    pub gradient_force_n: Vec<f64>,
    /// Drag on a bead at rest, N.
    pub drag_n: Vec<f64>,
}

/// Outcome for one (χ, bias) pair.
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumResult {
    /// Susceptibility.
    pub chi: f64,
    /// Bias along +z, T.
    pub bias_t: f64,
    /// Equilibrium position, m; `None` when washed out.
    pub y0_m: Option<f64>,
    /// Overdamped drift time from y = 0 to drift_fraction·y0, s; `None` when washed out.
    pub drift_time_s: Option<f64>,
    /// The sampled curves.
    pub curve: ForceCurve,
}

impl AxialBead {
    /// The scenario's bead with susceptibility `chi` and bias `bias_t` (T, along +z).
    pub fn from_scenario(s: &Scenario, chi: f64, bias_t: f64) -> AxialBead {
        let mut bias = DVec3::from_array(s.magnet.bias_t);
        bias.z = bias_t;
        AxialBead {
            magnet: s.magnet().with_bias(bias),
            law: s.moment_law_with_chi(chi),
            flow: s.flow(),
            radius: s.beads.radius_m.mean_m(),
            y_end: 0.5 * s.channel.length_m,
        }
    }

    /// Gradient force along y at (0, y, 0), N.
    pub fn gradient_force(&self, y: f64) -> Result<f64, FieldError> {
        let r = DVec3::new(0.0, y, 0.0);
        let f = self.magnet.field(r)?;
        Ok(f.gradient_force(self.law.moment(f.b)).y)
    }

    /// Drag along y on a bead at rest at (0, y, 0), N.
    pub fn drag(&self, y: f64) -> f64 {
        self.flow
            .drag(DVec3::new(0.0, y, 0.0), self.radius, DVec3::ZERO)
            .y
    }

    /// Net force F_d + F_g,y at (0, y, 0), N.
    pub fn net_force(&self, y: f64) -> Result<f64, FieldError> {
        Ok(self.drag(y) + self.gradient_force(y)?)
    }

    /// Overdamped velocity along y at (0, y, 0), m/s.
    pub fn velocity(&self, y: f64) -> Result<f64, FieldError> {
        Ok(self.net_force(y)? / self.flow.friction(self.radius))
    }

    /// Samples the curves on [0, y_end] with spacing ≤ `step` (m).
    pub fn curve(&self, step: f64) -> Result<ForceCurve, FieldError> {
        let n = (self.y_end / step).ceil() as usize;
        let mut c = ForceCurve::default();
        for i in 0..=n {
            let y = self.y_end * i as f64 / n as f64;
            c.y_m.push(y);
            c.gradient_force_n.push(self.gradient_force(y)?);
            c.drag_n.push(self.drag(y));
        }
        Ok(c)
    }

    /// First zero of the net force downstream of y = 0 within the channel, refined by bisection
    /// to [`Y0_TOLERANCE_M`]; `None` if the bead is washed out.
    pub fn equilibrium(&self, curve: &ForceCurve) -> Result<Option<f64>, FieldError> {
        let net: Vec<f64> = curve
            .drag_n
            .iter()
            .zip(&curve.gradient_force_n)
            .map(|(d, g)| d + g)
            .collect();
        let Some(i) = net.iter().position(|&f| f <= 0.0) else {
            return Ok(None);
        };
        if i == 0 {
            return Ok(Some(0.0));
        }
        let (mut lo, mut hi) = (curve.y_m[i - 1], curve.y_m[i]);
        while hi - lo > Y0_TOLERANCE_M {
            let mid = 0.5 * (lo + hi);
            if self.net_force(mid)? > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Some(0.5 * (lo + hi)))
    }

    /// Time for an overdamped bead released at y = 0 to reach `y_target` (m), s.
    pub fn drift_time(&self, y_target: f64) -> Result<f64, FieldError> {
        let inv = |y: f64| self.velocity(y).map(|v| 1.0 / v);
        let (a, b) = (0.0, y_target);
        let (fa, fb, fm) = (inv(a)?, inv(b)?, inv(0.5 * (a + b))?);
        let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
        adaptive_simpson(&inv, a, b, fa, fm, fb, whole, 1e-10 * whole.abs(), 40)
    }
}

/// Adaptive Simpson quadrature of `f` on [a, b] given f(a), f(mid), f(b) and the coarse estimate.
#[allow(clippy::too_many_arguments)]
fn adaptive_simpson(
    f: &dyn Fn(f64) -> Result<f64, FieldError>,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: f64,
    tol: f64,
    depth: u32,
) -> Result<f64, FieldError> {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm)?, f(rm)?);
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * tol {
        return Ok(left + right + delta / 15.0);
    }
    Ok(
        adaptive_simpson(f, a, m, fa, flm, fm, left, 0.5 * tol, depth - 1)?
            + adaptive_simpson(f, m, b, fm, frm, fb, right, 0.5 * tol, depth - 1)?,
    )
}

/// Runs the study for one (χ, bias) pair of scenario `s`.
pub fn solve(s: &Scenario, chi: f64, bias_t: f64) -> Result<EquilibriumResult, FieldError> {
    let bead = AxialBead::from_scenario(s, chi, bias_t);
    let curve = bead.curve(s.equilibrium.step_m)?;
    let y0 = bead.equilibrium(&curve)?;
    let drift = match y0 {
        Some(y) if y > 0.0 => Some(bead.drift_time(s.equilibrium.drift_fraction * y)?),
        Some(_) => Some(0.0),
        None => None,
    };
    Ok(EquilibriumResult {
        chi,
        bias_t,
        y0_m: y0,
        drift_time_s: drift,
        curve,
    })
}

/// Smallest bias (T, along +z, in [0, `max_bias`]) that holds a bead of susceptibility `chi`,
/// to 1e-6 T; `None` if even `max_bias` does not.
pub fn holding_bias(s: &Scenario, chi: f64, max_bias: f64) -> Result<Option<f64>, FieldError> {
    let holds = |b: f64| -> Result<bool, FieldError> {
        let bead = AxialBead::from_scenario(s, chi, b);
        Ok(bead
            .equilibrium(&bead.curve(s.equilibrium.step_m)?)?
            .is_some())
    };
    if holds(0.0)? {
        return Ok(Some(0.0));
    }
    if !holds(max_bias)? {
        return Ok(None);
    }
    let (mut lo, mut hi) = (0.0, max_bias);
    while hi - lo > 1e-6 {
        let mid = 0.5 * (lo + hi);
        if holds(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// B_z (T) on the channel axis at y (m) of the canonical magnet, written here from the
    /// solid angle Ω of a rectangle seen from a point at height d (not from the field module):
    /// each sheet contributes σΩ/4π, both along +z, Ω = Σ ±atan(XY / (d√(X² + Y² + d²))) over the
    /// corners. Plus the bias.
    fn axis_field(y: f64, bias: f64) -> f64 {
        let (half, d, sigma) = (5e-3, 2.01e-3, 1.6);
        let mut omega = 0.0;
        for (xs, sx) in [(half, 1.0), (-half, -1.0)] {
            for (ys, sy) in [(half - y, 1.0), (-half - y, -1.0)] {
                let r = (xs * xs + ys * ys + d * d).sqrt();
                omega += sx * sy * (xs * ys / (d * r)).atan();
            }
        }
        2.0 * sigma * omega / (4.0 * std::f64::consts::PI) + bias
    }

    #[test]
    fn y0_agrees_with_a_field_written_independently_from_solid_angles() {
        // The clip law m = V·min(χB, Js)/µ0 along z, the gradient force m·dB_z/dy (central
        // differences of the solid-angle field), the plug-flow drag 6πηa·u, and bisection.
        let s = Scenario::default();
        let (a, eta, u, js) = (1e-6, 0.015, 460e-6, 1.0);
        let v = 4.0 / 3.0 * std::f64::consts::PI * a * a * a;
        let drag = 6.0 * std::f64::consts::PI * eta * a * u;
        for (chi, bias) in [(0.4, 0.0), (0.4, 0.5), (0.8, 1.0), (0.2, 0.25)] {
            let net = |y: f64| {
                let b = axis_field(y, bias);
                let m = v * (chi * b).min(js) / crate::constants::MU0;
                let h = 1e-7;
                m * (axis_field(y + h, bias) - axis_field(y - h, bias)) / (2.0 * h) + drag
            };
            // The first sign change downstream of the centre, on a 10 µm scan, then bisection.
            let mut y = 0.0;
            while net(y + 10e-6) > 0.0 {
                y += 10e-6;
                assert!(y < 5e-3, "washed out in the independent model");
            }
            let (mut lo, mut hi) = (y, y + 10e-6);
            while hi - lo > 1e-12 {
                let mid = 0.5 * (lo + hi);
                if net(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let y0 = solve(&s, chi, bias).unwrap().y0_m.expect("held");
            println!(
                "χ {chi}, bias {bias} T: y0 {:.4} mm (independent {:.4} mm)",
                y0 * 1e3,
                lo * 1e3
            );
            assert!(
                (y0 - lo).abs() < 1e-6 * lo,
                "χ {chi}, bias {bias} T: study {y0:e} m vs independent {lo:e} m"
            );
        }
    }

    #[test]
    fn y0_agrees_with_an_independent_secant_root_find() {
        let s = Scenario::default();
        for (chi, bias) in [(0.4, 0.0), (0.8, 0.5), (0.2, 1.0)] {
            let r = solve(&s, chi, bias).unwrap();
            let y0 = r.y0_m.expect("held");
            // Independent: recompute F_g from the raw field and moment law, find the root with a
            // secant/regula-falsi iteration started from the channel's two ends of a coarse scan.
            let bead = AxialBead::from_scenario(&s, chi, bias);
            let net = |y: f64| {
                let f = bead.magnet.field(DVec3::new(0.0, y, 0.0)).unwrap();
                let m = bead.law.moment(f.b);
                6.0 * std::f64::consts::PI * 0.015 * 1e-6 * 460e-6 + m.z * f.grad.col(1).z
            };
            let ys: Vec<f64> = (0..=250).map(|k| k as f64 * 20e-6).collect();
            let k = ys.iter().position(|&y| net(y) <= 0.0).unwrap();
            let (mut a, mut b) = (ys[k - 1], ys[k]);
            let (mut fa, mut fb) = (net(a), net(b));
            for _ in 0..200 {
                let c = b - fb * (b - a) / (fb - fa);
                let fc = net(c);
                if fc.abs() < 1e-24 {
                    a = c;
                    b = c;
                    break;
                }
                if fc.signum() == fa.signum() {
                    a = c;
                    fa = fc;
                } else {
                    b = c;
                    fb = fc;
                }
                if (b - a).abs() < 1e-12 {
                    break;
                }
            }
            let root = if fa.abs() < fb.abs() { a } else { b };
            assert!(
                (y0 - root).abs() < 1e-9,
                "chi {chi} bias {bias}: {y0} vs {root}"
            );
        }
    }

    #[test]
    fn weak_beads_wash_out_and_bias_holds_them() {
        let s = Scenario::default();
        let weak = solve(&s, 0.01, 0.0).unwrap();
        assert!(weak.y0_m.is_none() && weak.drift_time_s.is_none());
        let hb = holding_bias(&s, 0.2, 5.0).unwrap().unwrap();
        assert!(solve(&s, 0.2, hb + 1e-3).unwrap().y0_m.is_some());
        assert!(solve(&s, 0.2, (hb - 1e-3).max(0.0)).unwrap().y0_m.is_none() || hb == 0.0);
    }

    #[test]
    fn y0_moves_downstream_with_weaker_beads() {
        let s = Scenario::default();
        let y = |chi| solve(&s, chi, 0.5).unwrap().y0_m.unwrap();
        assert!(y(0.8) < y(0.4) && y(0.4) < y(0.3));
    }

    #[test]
    fn drift_time_matches_an_explicit_time_integration() {
        // Independent of the quadrature: RK4 of dy/dt = v(y) with small steps.
        let s = Scenario::default();
        let r = solve(&s, 0.4, 0.0).unwrap();
        let bead = AxialBead::from_scenario(&s, 0.4, 0.0);
        let target = 0.95 * r.y0_m.unwrap();
        let v = |y: f64| bead.velocity(y).unwrap();
        let (mut y, mut t, dt) = (0.0f64, 0.0f64, 2e-3);
        while y < target {
            let k1 = v(y);
            let k2 = v(y + 0.5 * dt * k1);
            let k3 = v(y + 0.5 * dt * k2);
            let k4 = v(y + dt * k3);
            let dy = dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if y + dy >= target {
                t += dt * (target - y) / dy;
                break;
            }
            y += dy;
            t += dt;
        }
        let rel = (t - r.drift_time_s.unwrap()).abs() / t;
        assert!(
            rel < 1e-4,
            "RK4 {t} vs quadrature {}",
            r.drift_time_s.unwrap()
        );
    }
}
