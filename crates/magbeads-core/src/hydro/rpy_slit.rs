//! `rpy-slit`: beads coupled by their mobility between the channel's two plates,
//! v = u + M·F (docs/HYDRODYNAMICS.md).
//!
//! - Self: the friction of bead i is 6πηa·K∥ with K = K_low + K_high − 1 from the one-plate
//!   factors of Swan & Brady (2007) ([`super::rpy::slit_drag_factors`]); the normal direction's
//!   smaller mobility 1/K⊥ enters as a correction of the flow, explicit in the force.
//! - Pairs: the one-plate Rotne–Prager–Blake grand mobilities of the two plates, weighted by
//!   the particles' heights and scaled to the slit's self-mobility, a positive definite whole
//!   ([`super::rpy::slit_pair_mobility`]), for beads closer than the cut-off
//!   ([`RpySlit::cutoff_m`], two channel heights: beyond a few heights the one-plate images
//!   fall off as 1/r³, the slit's own far field as 1/r²). Unequal radii take the pair's mean.
//! - Explicit in the other beads' forces of the same state (the Ermak–McCammon form of
//!   v = u + M·F), implicit in each bead's own friction with the near field's Jacobian as the
//!   free-draining model is: the coupling of a pair's internal forces is smaller than the self
//!   term (M_ij < M_ii), so the stiff contact modes stay damped.
//! - Cell nodes feel the undisturbed flow with their own friction, as in the free-draining
//!   model; neither rotation nor stresslets are coupled.
//! - No lubrication: a bead touching a plate has K∥ ≈ 2 and K⊥ ≈ 4 (finite; distances are
//!   clamped to contact), a sphere touching both plates stays finite.

use super::rpy::{held_by_mobility, slit_pair_mobility, slit_weights, SlitWeights};
use super::{DragInput, DragModel, Hydrodynamics};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// The `rpy-slit` drag model of a channel.
#[derive(Clone, Debug)]
pub struct RpySlit {
    /// Viscosity, Pa·s.
    viscosity: f64,
    /// Half the channel's height, m.
    half_height: f64,
    /// Pairs farther apart than this are not coupled, m.
    pub cutoff_m: f64,
    /// Per particle: the normal mobility's excess over the parallel one, m/(N·s) (scratch of
    /// the last `apply`, zero for cell nodes).
    normal_excess: Vec<f64>,
    /// The beads ordered along the channel (scratch).
    order: Vec<usize>,
    /// Each particle's factors in the grand mobility (scratch of the last `apply`).
    weights: Vec<SlitWeights>,
}

impl RpySlit {
    /// The model for fluid of viscosity `viscosity` (Pa·s) in a channel of height `height_m`
    /// (m), pairs coupled out to two heights.
    pub fn new(viscosity: f64, height_m: f64) -> Self {
        Self {
            viscosity,
            half_height: 0.5 * height_m,
            cutoff_m: 2.0 * height_m,
            normal_excess: Vec::new(),
            order: Vec::new(),
            weights: Vec::new(),
        }
    }

    /// The pair mobility of particles `i` and `j` of `input`, m/(N·s).
    fn pair(&self, input: &DragInput<'_>, i: usize, j: usize) -> DMat3 {
        let a = 0.5 * (input.radius[i] + input.radius[j]);
        slit_pair_mobility(
            input.pos[i],
            self.weights[i],
            input.pos[j],
            self.weights[j],
            a,
            self.half_height,
            self.viscosity,
        )
    }

    /// Orders the beads of `input` along y, for the window of the cut-off.
    fn order_beads(&mut self, input: &DragInput<'_>) {
        self.order.clear();
        self.order
            .extend((0..input.pos.len()).filter(|&i| input.bead[i]));
        let pos = input.pos;
        self.order.sort_by(|&i, &j| pos[i].y.total_cmp(&pos[j].y));
    }
}

impl DragModel for RpySlit {
    fn name(&self) -> &'static str {
        Hydrodynamics::RpySlit.name()
    }

    fn apply(&mut self, input: &DragInput<'_>, fluid: &mut Vec<DVec3>, friction: &mut [f64]) {
        fluid.clear();
        fluid.extend(input.pos.iter().map(|p| input.flow.velocity(*p)));
        self.normal_excess.clear();
        self.normal_excess.resize(input.pos.len(), 0.0);
        self.weights.clear();
        let b = self.half_height;
        self.weights.extend(
            input
                .pos
                .iter()
                .zip(input.radius)
                .map(|(p, &a)| slit_weights(p.z, a, b)),
        );
        for i in (0..input.pos.len()).filter(|&i| input.bead[i]) {
            let (parallel, normal) = self.weights[i].drag;
            self.normal_excess[i] = (1.0 / normal - 1.0 / parallel) / friction[i];
            friction[i] *= parallel;
        }
    }

    fn couple(
        &mut self,
        input: &DragInput<'_>,
        force: &[DVec3],
        _friction: &[f64],
        fluid: &mut [DVec3],
    ) {
        self.order_beads(input);
        let (order, cutoff, pos, n) = (&self.order, self.cutoff_m, input.pos, input.pos.len());
        // Each pair once (M_ji = M_ijᵀ), ordered along y; one accumulator per rayon job.
        let jobs = 4 * rayon::current_num_threads();
        let driven = (0..order.len())
            .into_par_iter()
            .with_min_len(order.len().div_ceil(jobs).max(1))
            .fold(
                || vec![DVec3::ZERO; n],
                |mut acc, k| {
                    let i = order[k];
                    let reach = pos[i].y + cutoff;
                    for &j in order[k + 1..].iter().take_while(|&&j| pos[j].y <= reach) {
                        if (pos[i] - pos[j]).length_squared() < cutoff * cutoff {
                            let m = self.pair(input, i, j);
                            acc[i] += m * force[j];
                            acc[j] += m.transpose() * force[i];
                        }
                    }
                    acc
                },
            )
            .reduce_with(|mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += *y);
                a
            });
        if let Some(driven) = driven {
            for &i in order {
                fluid[i] += driven[i] + DVec3::Z * (self.normal_excess[i] * force[i].z);
            }
        }
    }

    fn held_drag(&mut self, input: &DragInput<'_>, friction: &mut [f64]) -> Vec<DVec3> {
        let mut fluid = Vec::new();
        self.apply(input, &mut fluid, friction);
        let cutoff2 = self.cutoff_m * self.cutoff_m;
        let block = |i: usize, j: usize| {
            if i == j {
                let parallel = 1.0 / friction[i];
                DMat3::from_diagonal(DVec3::new(
                    parallel,
                    parallel,
                    parallel + self.normal_excess[i],
                ))
            } else if input.bead[i]
                && input.bead[j]
                && (input.pos[i] - input.pos[j]).length_squared() < cutoff2
            {
                self.pair(input, i, j)
            } else {
                DMat3::ZERO
            }
        };
        held_by_mobility(input.pos.len(), block, &fluid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::{Flow, FlowProfile};
    use crate::hydro::rpy::slit_drag_factors;

    /// Still fluid of 0.015 Pa·s in the 50 × 20 µm duct.
    fn still() -> Flow {
        Flow::new(0.015, 1055.0, 0.0, FlowProfile::Uniform, 25e-6, 10e-6)
    }

    fn input<'a>(
        pos: &'a [DVec3],
        bead: &'a [bool],
        radius: &'a [f64],
        flow: &'a Flow,
    ) -> DragInput<'a> {
        DragInput {
            pos,
            bead,
            radius,
            pairs: &[],
            last_delta: &[],
            last_dt_s: 0.0,
            flow,
        }
    }

    #[test]
    fn the_coupled_flow_is_the_mobility_times_the_forces() {
        // Two beads 5 µm apart across the flow, a third beyond the cut-off, a cell node: bead
        // 0's flow is M_01·F_1 plus its normal correction; the far bead and the node get none.
        let flow = still();
        let pos = [
            DVec3::new(0.0, 0.0, -4e-6),
            DVec3::new(3e-6, 4e-6, 2e-6),
            DVec3::new(0.0, 100e-6, 0.0),
            DVec3::new(1e-6, 1e-6, 5e-6),
        ];
        let (bead, radius) = ([true, true, true, false], [1e-6; 4]);
        let input = input(&pos, &bead, &radius, &flow);
        let mut model = RpySlit::new(0.015, 20e-6);
        let zeta0 = 6.0 * std::f64::consts::PI * 0.015 * 1e-6;
        let mut friction = [zeta0; 4];
        let mut fluid = Vec::new();
        model.apply(&input, &mut fluid, &mut friction);
        let force = [
            DVec3::new(1e-12, 2e-12, -3e-12),
            DVec3::new(-2e-12, 1e-12, 4e-12),
            DVec3::new(5e-12, 0.0, 0.0),
            DVec3::new(0.0, 7e-12, 0.0),
        ];
        model.couple(&input, &force, &friction, &mut fluid);
        let (p, n) = slit_drag_factors(6.0, 14.0);
        assert!((friction[0] / zeta0 - p).abs() < 1e-12 && p > 1.0);
        let w = |p: DVec3| slit_weights(p.z, 1e-6, 10e-6);
        let expected = slit_pair_mobility(pos[0], w(pos[0]), pos[1], w(pos[1]), 1e-6, 10e-6, 0.015)
            * force[1]
            + DVec3::Z * force[0].z * (1.0 / n - 1.0 / p) / zeta0;
        assert!((fluid[0] - expected).length() < 1e-12 * expected.length());
        assert_eq!(fluid[2], DVec3::ZERO);
        assert_eq!(fluid[3], DVec3::ZERO);
        assert_eq!(friction[3], zeta0);
    }

    #[test]
    fn held_beads_feel_the_drag_that_moving_them_would_need() {
        // The model's two uses are one matrix: beads held in a flow u feel F = M⁻¹u
        // (held_drag); in still fluid the forces −F applied to them (couple) move them at −u.
        let flow = Flow::new(0.015, 1055.0, 460e-6, FlowProfile::Poiseuille, 25e-6, 10e-6);
        let pos: Vec<DVec3> = (0..4)
            .map(|k| DVec3::new(0.3e-6 * k as f64, 0.0, -9e-6 + 2.1e-6 * k as f64))
            .collect();
        let (bead, radius) = (vec![true; 4], vec![1e-6; 4]);
        let zeta0 = 6.0 * std::f64::consts::PI * 0.015 * 1e-6;
        let mut model = RpySlit::new(0.015, 20e-6);
        let mut friction = vec![zeta0; 4];
        let drag = model.held_drag(&input(&pos, &bead, &radius, &flow), &mut friction);
        let calm = still();
        let calm_input = input(&pos, &bead, &radius, &calm);
        let mut friction = vec![zeta0; 4];
        let mut fluid = Vec::new();
        model.apply(&calm_input, &mut fluid, &mut friction);
        let pushed: Vec<DVec3> = drag.iter().map(|d| -*d).collect();
        model.couple(&calm_input, &pushed, &friction, &mut fluid);
        for i in 0..4 {
            let v = fluid[i] + pushed[i] / friction[i];
            let u = flow.velocity(pos[i]);
            assert!((v + u).length() < 1e-9 * u.length(), "{i}: {v} vs {u}");
        }
    }
}
