//! The `"brinkman"` drag model: chains that span the channel's height are posts in the
//! depth-averaged flow of the slit ([`Brinkman`]).
//!
//! Each evaluation:
//! 1. Chains are the clusters of beads linked as the analysis links them (centres within
//!    1.05·(a_i + a_j), [`CHAIN_LINK_RADII`]); a chain that spans the height as the analysis
//!    counts it ([`spans_height`]: within a tenth of a radius of both walls) is a post. Its axis is the beads' mean (x, y), its radius the bead radius plus the beads' rms
//!    distance from the axis, its velocity the beads' mean in-plane displacement over the last
//!    step attempt.
//! 2. The posts' drags per unit height D_j solve D_j = 4πηc_j·(U_j − V_j), where the stream a
//!    post meets is U_j = Ū∞(x_j) − Σ_{k≠j} G(x_j − x_k)·D_k: the duct's depth-averaged flow
//!    less the other posts' disturbances, each post a point force (a dense solve).
//! 3. A bead of post j sees φ(x, z)·U_j, with φ = u(x, z)/Ū∞(x) the flow profile across the
//!    height, and gets the friction 4πηc_j·H/Σφ (Σ over the post's beads): held in the stream
//!    the post's beads together feel its drag H·D_j, the ones at the walls the least.
//! 4. Every other particle (free beads, chains that do not span the height, cell nodes) keeps
//!    its species' friction and sees the duct's flow plus φ times the posts' disturbance at its
//!    centre, at least a post radius from each axis.

use super::brinkman::Brinkman;
use super::{DragInput, DragModel, Hydrodynamics};
use crate::chain_links::{spans_height, CHAIN_LINK_RADII};
use crate::union_find;
use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Marks a particle that belongs to no post.
const NO_POST: u32 = u32::MAX;

/// Particles above this count share the disturbance sum among threads.
const PARALLEL_ABOVE: usize = 256;

/// A chain that spans the channel's height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Post {
    /// Axis in the (x, y) plane, m.
    pub centre: DVec2,
    /// Radius, m.
    pub radius: f64,
    /// In-plane velocity over the last step, m/s.
    pub velocity: DVec2,
    /// Its dimensionless drag c(λR) ([`Brinkman::post_coefficient`]).
    pub coefficient: f64,
    /// Drag per unit height, N/m (force of the fluid on the post).
    pub drag_per_length: DVec2,
    /// The depth-averaged stream it meets, m/s.
    pub incident: DVec2,
    /// Its beads: a range of [`PostDrag::members`].
    first: usize,
    count: usize,
    /// Σφ over its beads.
    profile_sum: f64,
}

/// The `"brinkman"` model with its workspace.
#[derive(Clone, Debug)]
pub struct PostDrag {
    /// The slit's depth-averaged flow.
    pub slit: Brinkman,
    posts: Vec<Post>,
    members: Vec<usize>,
    post_of: Vec<u32>,
    parent: Vec<usize>,
    /// The duct's velocity (m/s) and profile factor at each particle.
    duct: Vec<(f64, f64)>,
}

impl PostDrag {
    /// The model for the slit `slit`.
    pub fn new(slit: Brinkman) -> PostDrag {
        PostDrag {
            slit,
            posts: Vec::new(),
            members: Vec::new(),
            post_of: Vec::new(),
            parent: Vec::new(),
            duct: Vec::new(),
        }
    }

    /// The posts of the last evaluation.
    pub fn posts(&self) -> &[Post] {
        &self.posts
    }

    /// The beads (particle indices) of `post`.
    pub fn beads_of(&self, post: &Post) -> &[usize] {
        &self.members[post.first..post.first + post.count]
    }

    /// Groups the beads into chains (union–find over the close pairs), sorted by chain.
    fn chains(&mut self, input: &DragInput<'_>) {
        let n = input.pos.len();
        let is_bead = |i: usize| input.bead[i];
        self.parent.clear();
        self.parent.extend(0..n);
        for &(i, j) in input.pairs {
            let (i, j) = (i as usize, j as usize);
            let link = 0.5 * CHAIN_LINK_RADII * (input.radius[i] + input.radius[j]);
            if is_bead(i) && is_bead(j) && input.pos[i].distance_squared(input.pos[j]) < link * link
            {
                union_find::union(&mut self.parent, i, j);
            }
        }
        for i in 0..n {
            union_find::find(&mut self.parent, i);
        }
        self.members.clear();
        self.members.extend((0..n).filter(|&i| is_bead(i)));
        let parent = &self.parent;
        self.members.sort_by_key(|&i| (parent[i], i));
    }

    /// The chains that span the height become posts (members regrouped to the front).
    fn find_posts(&mut self, input: &DragInput<'_>) {
        self.chains(input);
        let n = input.pos.len();
        let half = 0.5 * self.slit.height;
        let moved = input.last_delta.len() == n && input.last_dt_s > 0.0;
        self.posts.clear();
        self.post_of.clear();
        self.post_of.resize(n, NO_POST);
        let mut kept = 0;
        let mut start = 0;
        while start < self.members.len() {
            let root = self.parent[self.members[start]];
            let end = start
                + self.members[start..]
                    .iter()
                    .take_while(|&&i| self.parent[i] == root)
                    .count();
            let beads = &self.members[start..end];
            if spans_height(beads, input.pos, input.radius, half) {
                let post = self.post_of_beads(input, beads, kept, moved);
                for &i in beads {
                    self.post_of[i] = self.posts.len() as u32;
                }
                self.members.copy_within(start..end, kept);
                kept += end - start;
                self.posts.push(post);
            }
            start = end;
        }
        self.members.truncate(kept);
    }

    /// The post of `beads`, whose members will start at `first`.
    fn post_of_beads(
        &self,
        input: &DragInput<'_>,
        beads: &[usize],
        first: usize,
        moved: bool,
    ) -> Post {
        let count = beads.len() as f64;
        let plane = |v: DVec3| DVec2::new(v.x, v.y);
        let centre = beads.iter().map(|&i| plane(input.pos[i])).sum::<DVec2>() / count;
        let spread = beads
            .iter()
            .map(|&i| plane(input.pos[i]).distance_squared(centre))
            .sum::<f64>()
            / count;
        let bead_radius = beads.iter().map(|&i| input.radius[i]).fold(0.0, f64::max);
        let velocity = if moved {
            beads
                .iter()
                .map(|&i| plane(input.last_delta[i]))
                .sum::<DVec2>()
                / (count * input.last_dt_s)
        } else {
            DVec2::ZERO
        };
        let radius = bead_radius + spread.sqrt();
        Post {
            centre,
            radius,
            velocity,
            coefficient: self.slit.post_coefficient(radius),
            drag_per_length: DVec2::ZERO,
            incident: DVec2::ZERO,
            first,
            count: beads.len(),
            profile_sum: 0.0,
        }
    }

    /// The offset from post `k` to `p`, at least the post's radius long.
    fn offset(post: &Post, p: DVec2) -> DVec2 {
        let r = p - post.centre;
        let d = r.length();
        if d >= post.radius {
            r
        } else if d > 0.0 {
            r * (post.radius / d)
        } else {
            DVec2::new(post.radius, 0.0)
        }
    }

    /// Solves the posts' drags together (step 2) and the streams they meet.
    fn solve_drags(&mut self, input: &DragInput<'_>) {
        let p = self.posts.len();
        if p == 0 {
            return;
        }
        let eta = self.slit.viscosity;
        let far = |post: &Post| DVec2::new(0.0, input.flow.depth_averaged_velocity(post.centre.x));
        let mut matrix = DMatrix::<f64>::identity(2 * p, 2 * p);
        let mut rhs = DVector::<f64>::zeros(2 * p);
        for (j, pj) in self.posts.iter().enumerate() {
            let c = 4.0 * PI * eta * pj.coefficient;
            let b = c * (far(pj) - pj.velocity);
            rhs[2 * j] = b.x;
            rhs[2 * j + 1] = b.y;
            for (k, pk) in self.posts.iter().enumerate().filter(|(k, _)| *k != j) {
                let g = self.slit.green(Self::offset(pk, pj.centre)) * c;
                for (a, col) in [g.col(0), g.col(1)].into_iter().enumerate() {
                    matrix[(2 * j, 2 * k + a)] = col.x;
                    matrix[(2 * j + 1, 2 * k + a)] = col.y;
                }
            }
        }
        // A singular system (posts on top of each other) falls back to each post alone.
        let solution = matrix.lu().solve(&rhs).unwrap_or(rhs);
        for (j, post) in self.posts.iter_mut().enumerate() {
            post.drag_per_length = DVec2::new(solution[2 * j], solution[2 * j + 1]);
            let c = 4.0 * PI * eta * post.coefficient;
            post.incident = post.velocity + post.drag_per_length / c;
        }
    }

    /// The posts' disturbance of the depth-averaged flow at `p`.
    fn disturbance(&self, p: DVec2) -> DVec2 {
        self.posts.iter().fold(DVec2::ZERO, |u, post| {
            u - self.slit.green(Self::offset(post, p)) * post.drag_per_length
        })
    }
}

/// The duct's velocity u(x, z) at `p` (m/s) and, if `profile`, its profile across the height
/// u/Ū∞(x) (0 where the duct has no flow, or not asked for).
fn duct_and_profile(flow: &crate::fluid::Flow, p: DVec3, profile: bool) -> (f64, f64) {
    let u = flow.velocity(p).y;
    if !profile {
        return (u, 0.0);
    }
    let mean = flow.depth_averaged_velocity(p.x);
    (u, if mean > 0.0 { u / mean } else { 0.0 })
}

impl PostDrag {
    /// The duct's velocity and (where there are posts) profile at every particle, in parallel
    /// for many.
    fn sample_duct(&mut self, input: &DragInput<'_>) {
        let (flow, profile) = (input.flow, !self.posts.is_empty());
        if input.pos.len() > PARALLEL_ABOVE {
            input
                .pos
                .par_iter()
                .map(|p| duct_and_profile(flow, *p, profile))
                .collect_into_vec(&mut self.duct);
        } else {
            self.duct.clear();
            self.duct.extend(
                input
                    .pos
                    .iter()
                    .map(|p| duct_and_profile(flow, *p, profile)),
            );
        }
        for post in &mut self.posts {
            let beads = &self.members[post.first..post.first + post.count];
            post.profile_sum = beads.iter().map(|&i| self.duct[i].1).sum();
        }
    }

    /// The fluid velocity particle `i` at `p` sees (step 3 or 4).
    fn velocity_of(&self, i: usize, p: DVec3) -> DVec3 {
        let (u, phi) = self.duct[i];
        match self.post_of[i] {
            NO_POST if self.posts.is_empty() => DVec3::new(0.0, u, 0.0),
            NO_POST => {
                let d = self.disturbance(DVec2::new(p.x, p.y));
                DVec3::new(0.0, u, 0.0) + phi * DVec3::new(d.x, d.y, 0.0)
            }
            j => {
                let w = self.posts[j as usize].incident;
                phi * DVec3::new(w.x, w.y, 0.0)
            }
        }
    }
}

impl DragModel for PostDrag {
    fn name(&self) -> &'static str {
        Hydrodynamics::Brinkman.name()
    }

    fn apply(&mut self, input: &DragInput<'_>, fluid: &mut Vec<DVec3>, friction: &mut [f64]) {
        self.find_posts(input);
        self.solve_drags(input);
        self.sample_duct(input);
        fluid.clear();
        let this = &*self;
        if input.pos.len() > PARALLEL_ABOVE && !self.posts.is_empty() {
            input
                .pos
                .par_iter()
                .enumerate()
                .map(|(i, p)| this.velocity_of(i, *p))
                .collect_into_vec(fluid);
        } else {
            fluid.extend(
                input
                    .pos
                    .iter()
                    .enumerate()
                    .map(|(i, p)| this.velocity_of(i, *p)),
            );
        }
        let (eta, height) = (self.slit.viscosity, self.slit.height);
        for post in self.posts.iter().filter(|p| p.profile_sum > 0.0) {
            let zeta = 4.0 * PI * eta * post.coefficient * height / post.profile_sum;
            for &i in &self.members[post.first..post.first + post.count] {
                friction[i] = zeta;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::{Flow, FlowProfile};

    /// The default chip's duct flow.
    fn duct() -> Flow {
        Flow::new(0.015, 1055.0, 460e-6, FlowProfile::Poiseuille, 25e-6, 10e-6)
    }

    /// Beads of 1 µm at `pos` with their last displacements `delta` over `dt` (s): the fluid
    /// velocity and friction of each, and the model.
    fn drag_at(pos: &[DVec3], delta: &[DVec3], dt: f64) -> (Vec<DVec3>, Vec<f64>, PostDrag) {
        let flow = duct();
        let n = pos.len();
        let pairs: Vec<(u32, u32)> = (0..n as u32)
            .flat_map(|i| (i + 1..n as u32).map(move |j| (i, j)))
            .filter(|&(i, j)| pos[i as usize].distance(pos[j as usize]) < 10e-6)
            .collect();
        let input = DragInput {
            pos,
            bead: &vec![true; n],
            radius: &vec![1e-6; n],
            pairs: &pairs,
            last_delta: delta,
            last_dt_s: dt,
            flow: &flow,
        };
        let mut model = PostDrag::new(Brinkman::new(0.015, 20e-6));
        let mut fluid = Vec::new();
        let mut friction = vec![flow.friction(1e-6); n];
        model.apply(&input, &mut fluid, &mut friction);
        (fluid, friction, model)
    }

    /// A column of touching beads at (x, y) from the floor up, `count` of them.
    fn column(x: f64, y: f64, count: usize) -> Vec<DVec3> {
        (0..count)
            .map(|k| DVec3::new(x, y, -9e-6 + 2e-6 * k as f64))
            .collect()
    }

    #[test]
    fn a_chain_short_of_a_wall_is_no_post_and_sees_the_undisturbed_flow() {
        let pos = column(3e-6, 1e-5, 8);
        let (fluid, friction, model) = drag_at(&pos, &[], 0.0);
        assert!(model.posts().is_empty());
        let flow = duct();
        for (p, u) in pos.iter().zip(&fluid) {
            assert_eq!(*u, flow.velocity(*p));
        }
        assert!(friction.iter().all(|z| *z == flow.friction(1e-6)));
    }

    #[test]
    fn a_free_bead_is_slowed_behind_a_post_and_sped_up_beside_it() {
        let flow = duct();
        for (free, faster) in [
            (DVec3::new(0.0, 12e-6, 0.0), false),
            (DVec3::new(0.0, -12e-6, 0.0), false),
            (DVec3::new(12e-6, 0.0, 0.0), true),
        ] {
            let mut pos = column(0.0, 0.0, 10);
            pos.push(free);
            let (fluid, friction, model) = drag_at(&pos, &[], 0.0);
            assert_eq!(model.posts().len(), 1);
            assert_eq!(model.beads_of(&model.posts()[0]).len(), 10);
            let undisturbed = flow.velocity(free).y;
            let u = fluid[10].y;
            assert_eq!(friction[10], flow.friction(1e-6));
            assert!((u > undisturbed) == faster, "{free}: {u} vs {undisturbed}");
            assert!(
                (u / undisturbed - 1.0).abs() > 0.01,
                "{free}: {u} vs {undisturbed}"
            );
        }
    }

    #[test]
    fn a_post_carried_with_the_stream_feels_no_drag() {
        let pos = column(0.0, 0.0, 10);
        let (dt, u) = (1e-3, duct().depth_averaged_velocity(0.0));
        let delta = vec![DVec3::new(0.0, u * dt, 0.0); 10];
        let (_, _, model) = drag_at(&pos, &delta, dt);
        let post = model.posts()[0];
        assert!((post.velocity.y - u).abs() < 1e-12 * u);
        assert!(post.drag_per_length.length() < 1e-12 * 4.0 * PI * 0.015 * u);
    }
}
