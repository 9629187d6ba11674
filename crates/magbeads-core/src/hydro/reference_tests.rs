//! Independent checks of the `"brinkman"` model's pieces against a boundary solution of the
//! same depth-averaged equation: the method of fundamental solutions, with line forces on a
//! circle inside each post and the no-slip condition at collocation points on its surface
//! (a dense least-squares fit, written here apart from the model).
//!
//! - One post: the total force of the fitted sources equals Tsay & Weinbaum's closed-form drag
//!   (an exact solution derived in another way than the fundamental solution the fit uses).
//! - Two and four posts at the array's spacings: the model (`PostDrag` on columns of beads)
//!   against the resolved posts.

use super::brinkman::Brinkman;
use super::posts::PostDrag;
use super::{DragInput, DragModel};
use crate::fluid::{Flow, FlowProfile};
use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Drags per unit height (N/m) of held posts of radius `radius` (m) at `centres` (m) in a
/// uniform depth-averaged stream `stream` (m/s), resolved with `sources` line forces per post.
fn resolved_drags(
    slit: &Brinkman,
    centres: &[DVec2],
    radius: f64,
    stream: DVec2,
    sources: usize,
) -> Vec<DVec2> {
    let ring = |c: DVec2, r: f64, k: usize| {
        let t = 2.0 * PI * (k as f64 + 0.5) / sources as f64;
        c + r * DVec2::new(t.cos(), t.sin())
    };
    let points: Vec<DVec2> = centres
        .iter()
        .flat_map(|&c| (0..2 * sources).map(move |k| (c, k)))
        .map(|(c, k)| {
            let t = 2.0 * PI * k as f64 / (2 * sources) as f64;
            c + radius * DVec2::new(t.cos(), t.sin())
        })
        .collect();
    let forces: Vec<DVec2> = centres
        .iter()
        .flat_map(|&c| (0..sources).map(move |k| ring(c, 0.6 * radius, k)))
        .collect();
    let (rows, cols) = (2 * points.len(), 2 * forces.len());
    let mut a = DMatrix::<f64>::zeros(rows, cols);
    for (m, p) in points.iter().enumerate() {
        for (n, s) in forces.iter().enumerate() {
            let g = slit.green(*p - *s);
            a[(2 * m, 2 * n)] = g.col(0).x;
            a[(2 * m + 1, 2 * n)] = g.col(0).y;
            a[(2 * m, 2 * n + 1)] = g.col(1).x;
            a[(2 * m + 1, 2 * n + 1)] = g.col(1).y;
        }
    }
    // The disturbance cancels the stream on every surface: the posts are held.
    let b = DVector::from_iterator(rows, points.iter().flat_map(|_| [-stream.x, -stream.y]));
    let q = a.svd(true, true).solve(&b, 1e-14).expect("least squares");
    centres
        .iter()
        .enumerate()
        .map(|(j, _)| {
            // Force on the fluid is Σq; the drag on the post is its opposite.
            -(0..sources)
                .map(|k| DVec2::new(q[2 * (j * sources + k)], q[2 * (j * sources + k) + 1]))
                .sum::<DVec2>()
        })
        .collect()
}

/// The model's drags per unit height of the same held posts: `PostDrag` on a column of ten
/// 1 µm beads across the 20 µm slit at each centre, in a plug stream `stream_y` (m/s) along y.
fn model_drags(centres: &[DVec2], stream_y: f64) -> Vec<DVec2> {
    let flow = Flow::new(0.015, 1055.0, stream_y, FlowProfile::Uniform, 1.0, 10e-6);
    let pos: Vec<DVec3> = centres
        .iter()
        .flat_map(|c| (0..10).map(move |k| DVec3::new(c.x, c.y, -9e-6 + 2e-6 * k as f64)))
        .collect();
    let n = pos.len();
    let pairs: Vec<(u32, u32)> = (1..n as u32)
        .filter(|k| k % 10 != 0)
        .map(|k| (k - 1, k))
        .collect();
    let input = DragInput {
        pos: &pos,
        bead: &vec![true; n],
        radius: &vec![1e-6; n],
        pairs: &pairs,
        last_delta: &[],
        last_dt_s: 0.0,
        flow: &flow,
    };
    let mut model = PostDrag::new(Brinkman::new(0.015, 20e-6));
    let (mut fluid, mut friction) = (Vec::new(), vec![flow.friction(1e-6); n]);
    model.apply(&input, &mut fluid, &mut friction);
    assert_eq!(model.posts().len(), centres.len());
    model.posts().iter().map(|p| p.drag_per_length).collect()
}

#[test]
fn one_resolved_post_has_tsay_and_weinbaums_drag() {
    for (height, radius) in [(20e-6, 1e-6), (20e-6, 3e-6), (10e-6, 4e-6)] {
        let slit = Brinkman::new(0.015, height);
        let stream = DVec2::new(0.0, 1e-3);
        let resolved = resolved_drags(&slit, &[DVec2::ZERO], radius, stream, 24)[0];
        let closed = slit.post_drag_per_length(radius, stream);
        assert!(
            (resolved - closed).length() < 1e-4 * closed.length(),
            "H={height:e} R={radius:e}: {resolved} vs {closed}"
        );
    }
}

#[test]
fn the_point_force_interaction_of_posts_matches_resolved_posts() {
    // Posts of 1 µm radius in a 20 µm slit, 10 and 20 µm apart across and along the stream,
    // and a 2 × 2 patch: the interaction changes each drag by 2 to 7 %, and the model's point
    // forces give the resolved posts' drags within 0.5 % (measured: 0.35 %, 0.03 %, 0.02 %).
    let slit = Brinkman::new(0.015, 20e-6);
    let stream = DVec2::new(0.0, 1e-3);
    let single = slit.post_drag_per_length(1e-6, stream).y;
    let layouts: [&[DVec2]; 3] = [
        &[DVec2::new(-5e-6, 0.0), DVec2::new(5e-6, 0.0)],
        &[DVec2::new(0.0, -10e-6), DVec2::new(0.0, 10e-6)],
        &[
            DVec2::new(-10e-6, -10e-6),
            DVec2::new(10e-6, -10e-6),
            DVec2::new(-10e-6, 10e-6),
            DVec2::new(10e-6, 10e-6),
        ],
    ];
    for centres in layouts {
        let resolved = resolved_drags(&slit, centres, 1e-6, stream, 16);
        let model = model_drags(centres, stream.y);
        let change = (resolved[0].y / single - 1.0).abs();
        assert!(change > 0.02, "{centres:?}: interaction {change}");
        for (r, m) in resolved.iter().zip(&model) {
            assert!(
                (*r - *m).length() < 0.005 * r.length(),
                "{centres:?}: {r} vs {m}"
            );
        }
    }
}
