//! The real-space cluster list of open P3M in a moving system: N dipoles (default 1e5,
//! uniform at volume fraction 0.03, nearly aligned moments, plan tuned on the force to 1e-4),
//! evaluated on the configuration as it is and after each of six small moves of every
//! particle (up to 0.002 r_c per component), with list skins of 0, 0.05 and 0.1 r_c.
//!
//!     cargo run --release -p magbeads-core --example list_skin [N]
use magbeads_core::dipole::{DipoleOutput, OpenP3m};
use magbeads_core::DVec3;
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// Seconds of one evaluation and of its real-space stage.
fn timed(s: &mut OpenP3m, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) -> (f64, f64) {
    let t = Instant::now();
    s.compute(pos, mom, out);
    (t.elapsed().as_secs_f64(), s.times().real_space_s)
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(100_000, |s| s.parse().expect("N: a number of dipoles"));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut unit = || DVec3::new(rng.gen(), rng.gen(), rng.gen());
    let side = (n as f64 / 0.03 * 4.19).cbrt();
    let mut pos: Vec<DVec3> = (0..n).map(|_| unit() * side).collect();
    let mom: Vec<DVec3> = (0..n).map(|_| DVec3::Z + unit() * 0.02).collect();
    let start = Instant::now();
    let (mut solver, _, check) = OpenP3m::tuned_checked_judging(1.0, &pos, &mom, 1e-4, false);
    let rc = solver.params.r_cut;
    println!(
        "{n} dipoles: tuning {:.1} s, force error {:.1e}, {:?}",
        start.elapsed().as_secs_f64(),
        check.force,
        solver.params
    );
    println!("| skin / r_c | static s (real space) | moving s (real space) |");
    println!("|---|---|---|");
    let mut out = DipoleOutput::default();
    let step = 0.002 * rc;
    for fraction in [0.0, 0.05, 0.1] {
        solver.set_list_skin(fraction * rc);
        timed(&mut solver, &pos, &mom, &mut out);
        let (st, sr) = timed(&mut solver, &pos, &mom, &mut out);
        let (mut mt, mut mr) = (0.0, 0.0);
        for _ in 0..6 {
            for p in pos.iter_mut() {
                *p += unit() * (2.0 * step) - DVec3::splat(step);
            }
            let (t, r) = timed(&mut solver, &pos, &mom, &mut out);
            (mt, mr) = (mt + t / 6.0, mr + r / 6.0);
        }
        println!("| {fraction} | {st:.3} ({sr:.3}) | {mt:.3} ({mr:.3}) |");
    }
}
