//! Tests of the dynamics against closed forms, conservation laws and the equilibrium study.

use super::*;
use crate::scenario::Scenario;

/// A scenario with a uniform field along z (no sheets), no flow.
fn uniform_field(bias: f64) -> Scenario {
    let mut s = Scenario::default();
    s.magnet.sheets.clear();
    s.fluid.mean_velocity_m_per_s = 0.0;
    s.run.phases = vec![crate::scenario::PhaseSpec {
        duration_s: 1.0,
        bias_t: [0.0, 0.0, bias],
        output_interval_s: None,
        inflow: Vec::new(),
    }];
    s
}

fn run_until(sim: &mut Simulation, t: f64) {
    while sim.state.time_s < t {
        sim.step(t).unwrap();
    }
}

#[test]
fn two_beads_along_the_field_attract_and_touch() {
    let s = uniform_field(0.5);
    let mut sim = s.simulation(vec![
        DVec3::new(0.0, 0.0, -2.5e-6),
        DVec3::new(0.0, 0.0, 2.5e-6),
    ]);
    run_until(&mut sim, 0.01);
    let d = (sim.state.pos[1] - sim.state.pos[0]).length();
    assert!((d - 2e-6).abs() < 0.01e-6, "distance {d}");
    assert!(sim.max_overlap() < 0.01e-6);
    // Symmetric: the centre of mass stays put.
    assert!((sim.state.pos[0] + sim.state.pos[1]).length() < 1e-12);
}

#[test]
fn two_beads_side_by_side_repel() {
    let s = uniform_field(0.5);
    let mut sim = s.simulation(vec![
        DVec3::new(-1.5e-6, 0.0, 0.0),
        DVec3::new(1.5e-6, 0.0, 0.0),
    ]);
    run_until(&mut sim, 0.01);
    let d = (sim.state.pos[1] - sim.state.pos[0]).length();
    assert!(d > 4e-6, "distance {d}");
}

#[test]
fn a_row_along_z_becomes_a_chain_spanning_the_channel() {
    let s = uniform_field(1.0);
    let pos: Vec<DVec3> = (0..10)
        .map(|k| {
            DVec3::new(
                0.3e-6 * ((k % 3) as f64 - 1.0),
                0.0,
                -9e-6 + 2e-6 * k as f64,
            )
        })
        .collect();
    let mut sim = s.simulation(pos);
    run_until(&mut sim, 0.05);
    sim.evaluate().unwrap();
    let stats = crate::analysis::chains_of(&sim);
    assert_eq!(stats.chains.len(), 1);
    assert!(stats.chains[0].spans_height);
    assert!(
        sim.state.pos.iter().all(|p| p.x.abs() < 0.05e-6),
        "straightened: {:?}",
        sim.state.pos
    );
}

#[test]
fn pair_forces_obey_newtons_third_law_and_no_bead_passes_a_wall() {
    let mut s = uniform_field(0.8);
    s.run.bead_count = 60;
    s.run.box_y_m = [-10e-6, 10e-6];
    let pos = s.random_positions().unwrap();
    let mut sim = s.simulation(pos);
    for _ in 0..200 {
        sim.step(1.0).unwrap();
        let a = sim.radius_of(0);
        for p in &sim.state.pos {
            assert!(
                p.x.abs() + a <= 25e-6 + 0.01 * a && p.z.abs() + a <= 10e-6 + 0.01 * a,
                "{p}"
            );
        }
    }
    sim.evaluate().unwrap();
    // Without walls and gradient the internal forces (dipolar + contact) sum to zero.
    let walls = sim
        .state
        .pos
        .iter()
        .map(|p| sim.walls.force(100.0, 1e-6, *p).0)
        .sum::<DVec3>();
    let total: DVec3 = sim.eval.force.iter().sum::<DVec3>() - walls;
    let scale: f64 = sim.eval.force.iter().map(|f| f.length()).sum();
    assert!(total.length() < 1e-9 * scale, "{total} vs {scale}");
}

#[test]
fn a_single_bead_drifts_like_the_equilibrium_study_says() {
    let s = Scenario::default();
    let study = crate::study::equilibrium::solve(&s, 0.4, 0.0).unwrap();
    let target = 0.95 * study.y0_m.unwrap();
    let mut sim = s.simulation(vec![DVec3::ZERO]);
    let (mut t_prev, mut y_prev) = (0.0, 0.0);
    while sim.state.pos[0].y < target {
        t_prev = sim.state.time_s;
        y_prev = sim.state.pos[0].y;
        sim.step(100.0).unwrap();
    }
    let (t, y) = (sim.state.time_s, sim.state.pos[0].y);
    let crossing = t_prev + (target - y_prev) / (y - y_prev) * (t - t_prev);
    let expected = study.drift_time_s.unwrap();
    assert!(
        (crossing - expected).abs() < 0.01 * expected,
        "{crossing} vs {expected}"
    );
}

#[test]
fn determinism_and_resume_equal_an_uninterrupted_run() {
    resume_equals_an_uninterrupted_run(Stepping::Global);
}

#[test]
fn a_resumed_multi_rate_run_equals_the_uninterrupted_one() {
    resume_equals_an_uninterrupted_run(Stepping::MultiRate);
}

/// Runs 40 beads for 0.2 ms with `stepping`, whole and stopped and resumed at 0.1 ms.
fn resume_equals_an_uninterrupted_run(stepping: Stepping) {
    let mut s = Scenario::default();
    s.dynamics.stepping = stepping;
    s.run.bead_count = 40;
    s.run.box_y_m = [-10e-6, 10e-6];
    let make = || s.simulation(s.random_positions().unwrap());
    let mut whole = make();
    run_until(&mut whole, 2e-4);
    let mut first = make();
    run_until(&mut first, 1e-4);
    let saved = serde_json::to_string(&first.state).unwrap();
    let mut resumed = make();
    resumed.state = serde_json::from_str(&saved).unwrap();
    run_until(&mut resumed, 2e-4);
    let mut again = make();
    run_until(&mut again, 1e-4);
    run_until(&mut again, 2e-4);
    assert_eq!(again.state, resumed.state);
    // An uninterrupted run that does not stop at 1e-4 s takes other steps: compare physically.
    // Chain formation amplifies differences (against steps of 2 ns both runs differ by
    // ~0.9 µm at 2e-4 s); the two step sequences must agree to a fifth of a radius.
    let dev = whole
        .state
        .pos
        .iter()
        .zip(&resumed.state.pos)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    println!("two step sequences differ by up to {dev:.3e} m");
    assert!(dev < 0.2e-6, "{dev}");
    if stepping == Stepping::MultiRate {
        assert!(whole.state.multi_rate_steps > 0 && whole.state.inner_steps > 0);
    }
}

/// Three loose columns of beads in the canonical chip: they chain up and drift downstream.
fn three_columns() -> (Scenario, Vec<DVec3>) {
    let s = Scenario::default();
    let mut seed = 17u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.6e-6
    };
    let mut pos = Vec::new();
    for x in [-15e-6, 0.0, 15e-6] {
        for k in 0..8 {
            pos.push(DVec3::new(
                x + jitter(),
                2e-6 + jitter(),
                -8.05e-6 + 2.3e-6 * k as f64,
            ));
        }
    }
    (s, pos)
}

fn chain_summary(sim: &mut Simulation) -> crate::analysis::ChainStats {
    sim.evaluate().unwrap();
    crate::analysis::chains_of(sim)
}

#[test]
fn default_step_control_matches_tiny_fixed_steps() {
    let t_end = 0.1;
    let (s, pos) = three_columns();
    let mut adaptive = s.simulation(pos.clone());
    run_until(&mut adaptive, t_end);
    let mut fixed_s = s.clone();
    let d = &mut fixed_s.dynamics;
    (d.dt_initial_s, d.dt_min_s, d.dt_max_s) = (5e-7, 5e-7, 5e-7);
    (
        d.max_relative_displacement,
        d.max_deviation,
        d.max_displacement_m,
        d.max_overlap,
    ) = (1e9, 1e9, 1e9, 1e9);
    let mut fixed = fixed_s.simulation(pos);
    run_until(&mut fixed, t_end);
    assert_eq!(fixed.state.rejected, 0);
    assert!(
        adaptive.state.steps * 20 < fixed.state.steps,
        "{} vs {}",
        adaptive.state.steps,
        fixed.state.steps
    );
    let (a, f) = (chain_summary(&mut adaptive), chain_summary(&mut fixed));
    assert_eq!(a.chains.len(), 3);
    assert_eq!(f.chains.len(), 3);
    let key = |c: &crate::analysis::Chain| c.x_m;
    let (mut ca, mut cf) = (a.chains.clone(), f.chains.clone());
    ca.sort_by(|p, q| key(p).total_cmp(&key(q)));
    cf.sort_by(|p, q| key(p).total_cmp(&key(q)));
    for (p, q) in ca.iter().zip(&cf) {
        let d = ((p.x_m - q.x_m).powi(2) + (p.y_m - q.y_m).powi(2)).sqrt();
        println!(
            "chain at x = {:.3e} m: adaptive vs fixed differ by {d:.3e} m",
            q.x_m
        );
        assert!(d < 1e-6, "chain positions differ by {d} m");
    }
    assert!(
        ca[0].y_m > 2e-6 + 20e-6,
        "the chains drifted downstream: {}",
        ca[0].y_m
    );
    println!(
        "mean gap adaptive {:.4e} m, fixed {:.4e} m; steps {} vs {}",
        a.mean_gap_m, f.mean_gap_m, adaptive.state.steps, fixed.state.steps
    );
    assert!(
        (a.mean_gap_m - f.mean_gap_m).abs() < 0.05 * f.mean_gap_m,
        "{} vs {}",
        a.mean_gap_m,
        f.mean_gap_m
    );
}

#[test]
fn p3m_and_direct_runs_end_with_the_same_chains() {
    use crate::dipole::SolverChoice;
    let (s, pos) = three_columns();
    let run = |choice: SolverChoice| {
        let mut sc = s.clone();
        sc.dipoles.solver = choice;
        let mut sim = sc.simulation(pos.clone());
        run_until(&mut sim, 0.02);
        let stats = chain_summary(&mut sim);
        (stats, sim.dipoles.report.clone())
    };
    let (d, dr) = run(SolverChoice::Direct);
    let (p, pr) = run(SolverChoice::P3m);
    assert_eq!(dr.name, "direct");
    assert_eq!(pr.name, "p3m-open");
    assert!(pr.measured_rms_force_error < 1e-4, "{pr:?}");
    println!(
        "chains {} vs {}, gap {:.4e} vs {:.4e}",
        d.chains.len(),
        p.chains.len(),
        d.mean_gap_m,
        p.mean_gap_m
    );
    assert_eq!(d.chains.len(), p.chains.len());
    assert!((d.mean_gap_m - p.mean_gap_m).abs() < 0.02 * d.mean_gap_m);
}

/// One heavy bead on the channel floor in a uniform flow along y, no field, friction `mu`:
/// its speed along y (m/s), the expected sliding speed u − µW/ζ, and the flow speed.
fn bead_on_the_floor(mu: f64) -> (f64, f64, f64) {
    let mut s = uniform_field(0.0);
    let u = 4.6e-4;
    s.fluid.mean_velocity_m_per_s = u;
    s.beads.density_kg_per_m3 = 1e7;
    s.dynamics.gravity = true;
    s.dynamics.friction_coefficient = mu;
    let (a, h) = (s.beads.radius_m.mean_m(), 0.5 * s.channel.height_m);
    let mut sim = s.simulation(vec![DVec3::new(0.0, 0.0, -h + a)]);
    run_until(&mut sim, 0.01);
    let y0 = sim.state.pos[0].y;
    run_until(&mut sim, 0.02);
    let v = (sim.state.pos[0].y - y0) / 0.01;
    let bead = &sim.species[0];
    (
        v,
        u - mu * bead.weight_n.length() / bead.friction_n_s_per_m,
        u,
    )
}

#[test]
fn coulomb_friction_lets_a_pressed_bead_slide_at_u_minus_mu_w_over_zeta_or_holds_it() {
    // Weight W ≈ 4.1e-10 N against a drag ζu ≈ 1.3e-10 N: µ = 0.1 slides, µ = 0.5 sticks.
    let (v, _, u) = bead_on_the_floor(0.0);
    assert!((v - u).abs() < 1e-3 * u, "frictionless: {v} vs {u}");
    let (v, expected, u) = bead_on_the_floor(0.1);
    println!("µ = 0.1: slides at {v:.5e} m/s, expected {expected:.5e}, flow {u:e}");
    assert!(expected > 0.2 * u && expected < 0.9 * u, "{expected}");
    assert!((v - expected).abs() < 0.01 * expected, "{v} vs {expected}");
    let (v, expected, u) = bead_on_the_floor(0.5);
    assert!(expected < 0.0);
    assert!(v.abs() < 1e-6 * u, "a sticking bead creeps at {v} m/s");
}

#[test]
fn friction_between_beads_is_equal_and_opposite_and_tangential() {
    // Two beads touching along z in a 0.1 T bias: they attract, pressed by the dipolar force.
    let mut s = uniform_field(0.1);
    s.dynamics.friction_coefficient = 0.3;
    let pos = vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 1.999e-6)];
    let mut sim = s.simulation(pos.clone());
    sim.evaluate().unwrap();
    let frictionless = sim.eval.force.clone();
    // A spring of 1e-12 m along x (bead 0 displaced relative to bead 1), well below the cap.
    sim.state.tangential_springs = vec![super::friction::Spring {
        key: (0, 1),
        s: DVec3::new(1e-12, 0.0, 3e-13),
    }];
    sim.evaluate().unwrap();
    let k = sim.settings.contact_stiffness_n_per_m;
    let d0 = sim.eval.force[0] - frictionless[0];
    let d1 = sim.eval.force[1] - frictionless[1];
    // The normal part of the spring is projected out; the rest acts against it on bead 0.
    assert!(
        (d0 - DVec3::new(-k * 1e-12, 0.0, 0.0)).length() < 1e-6 * k * 1e-12,
        "{d0}"
    );
    assert!((d0 + d1).length() < 1e-9 * d0.length());
    // A spring far beyond the cap slides: the force is µ times the contact's normal force.
    sim.state.tangential_springs[0].s = DVec3::new(0.0, 1e-6, 0.0);
    sim.evaluate().unwrap();
    let normal = k * (2e-6 - 1.999e-6);
    let slide = sim.eval.force[0] - frictionless[0];
    assert!(
        (slide.length() - 0.3 * normal).abs() < 1e-6 * normal,
        "{slide} vs {normal}"
    );
    assert!(slide.y < 0.0 && slide.x.abs() < 1e-9 * normal);
}

/// The golden runs: the default scenario, and a small one with friction, gravity, the inertial
/// integrator off and a bias step; 100 steps each.
fn golden_runs() -> Vec<(&'static str, Scenario)> {
    let mut rough = Scenario::default();
    rough.run.bead_count = 60;
    rough.run.box_y_m = [-15e-6, 15e-6];
    rough.dynamics.friction_coefficient = 0.3;
    rough.dynamics.gravity = true;
    rough.magnet.bias_t = [0.0, 0.0, 0.3];
    vec![
        ("default", Scenario::default()),
        ("friction_gravity", rough),
    ]
}

/// State after 100 steps as CSV: a header line of time, step and counters, then one row per
/// bead (id, position in m, moment in A·m²), in full precision.
fn golden_text(s: &Scenario) -> String {
    let mut sim = s.simulation(s.random_positions().unwrap());
    for _ in 0..100 {
        sim.step(f64::INFINITY).unwrap();
    }
    let st = &sim.state;
    let mut out = format!(
        "time_s={:?},dt_s={:?},steps={},rejected={},induction_iterations={}\nid,x,y,z,mx,my,mz\n",
        st.time_s, st.dt_s, st.steps, st.rejected, st.induction_iterations
    );
    for i in 0..st.pos.len() {
        let (p, m) = (st.pos[i], st.moment[i]);
        out.push_str(&format!(
            "{},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            st.ids[i], p.x, p.y, p.z, m.x, m.y, m.z
        ));
    }
    out
}

/// The golden files were written by the code before the force terms and particle species were
/// introduced; the model must reproduce them to 1e-12 relative (positions to 1e-12 of the
/// channel height, moments to 1e-12 of the largest moment). `MAGBEADS_WRITE_GOLDEN=1` rewrites
/// them and then fails, so that a rewrite never passes as a check (`git diff` shows whether the
/// files changed at all: they hold every digit).
#[test]
fn the_first_100_steps_match_the_golden_files() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let rewrite = std::env::var("MAGBEADS_WRITE_GOLDEN").is_ok_and(|v| v == "1");
    for (name, s) in golden_runs() {
        let path = dir.join(format!("golden_{name}_100_steps.csv"));
        let text = golden_text(&s);
        if rewrite {
            std::fs::write(&path, &text).unwrap();
            continue;
        }
        let want = std::fs::read_to_string(&path).expect("golden file");
        let (mut got_lines, mut want_lines) = (text.lines(), want.lines());
        let numbers = |l: &str| -> Vec<f64> {
            l.split([',', '='])
                .filter_map(|t| t.parse::<f64>().ok())
                .collect()
        };
        let (g, w) = (
            numbers(got_lines.next().unwrap()),
            numbers(want_lines.next().unwrap()),
        );
        assert_eq!(g.len(), w.len());
        for (a, b) in g.iter().zip(&w) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs(),
                "{name}: header {g:?} vs {w:?}"
            );
        }
        let rows = |l: std::str::Lines| -> Vec<Vec<f64>> { l.skip(1).map(numbers).collect() };
        let (g, w) = (rows(got_lines), rows(want_lines));
        assert_eq!(g.len(), w.len(), "{name}: bead count");
        let m_max = w
            .iter()
            .map(|r| r[4].abs().max(r[5].abs()).max(r[6].abs()))
            .fold(0.0, f64::max);
        let h = s.channel.height_m;
        for (a, b) in g.iter().zip(&w) {
            assert_eq!(a[0], b[0], "{name}: ids");
            for k in 1..4 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-12 * h,
                    "{name}: bead {} position {a:?} vs {b:?}",
                    b[0]
                );
            }
            for k in 4..7 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-12 * m_max,
                    "{name}: bead {} moment {a:?} vs {b:?}",
                    b[0]
                );
            }
        }
    }
    assert!(
        !rewrite,
        "MAGBEADS_WRITE_GOLDEN=1: the golden files were rewritten, not checked"
    );
}

/// A non-magnetic species of radius 0.25 µm, friction 2e-9 N·s/m and weight 1e-12 N along −z.
fn small_heavy_species(k: f64) -> super::species::Species {
    super::species::Species {
        weight_n: DVec3::new(0.0, 0.0, -1e-12),
        ..small_species(k)
    }
}

/// A non-magnetic, weightless species of radius 0.25 µm and friction 2e-9 N·s/m.
fn small_species(k: f64) -> super::species::Species {
    super::species::Species {
        name: "node".into(),
        radius_m: 0.25e-6,
        law: crate::moment::MomentLaw::non_magnetic(),
        friction_n_s_per_m: 2e-9,
        mass_kg: 1e-16,
        weight_n: DVec3::ZERO,
        contact_stiffness_n_per_m: k,
        touches_own_kind: true,
        bead: false,
        adhesion: None,
    }
}

#[test]
fn a_second_species_drifts_with_its_own_friction_and_carries_no_moment() {
    let s = uniform_field(0.5);
    let mut sim = s.simulation(vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 6e-6)]);
    sim.species.push(small_heavy_species(100.0));
    sim.state.species_of[1] = 1;
    sim.evaluate().unwrap();
    // Far from the bead and the walls: only its weight, so v = W/ζ exactly (no flow).
    let v = sim.eval.velocity[1];
    assert_eq!(v, DVec3::new(0.0, 0.0, -1e-12 / 2e-9));
    assert_eq!(sim.state.moment[1], DVec3::ZERO);
    assert!(sim.state.moment[0].z > 0.0);
    assert_eq!(sim.radius_of(1), 0.25e-6);
}

#[test]
fn particles_of_two_species_touch_at_the_sum_of_their_radii() {
    // A small heavy particle settles onto a bead that rests on the bottom wall: at rest the
    // contact spring (harmonic-mean stiffness 2·100·20/120 N/m) carries its weight, and the
    // wall carries both.
    let mut s = uniform_field(0.0);
    s.induction.enabled = false;
    let h = 0.5 * s.channel.height_m;
    let mut sim = s.simulation(vec![
        DVec3::new(0.0, 0.0, -h + 1e-6),
        DVec3::new(0.0, 0.0, -h + 2.6e-6),
    ]);
    sim.species.push(small_heavy_species(20.0));
    sim.state.species_of[1] = 1;
    run_until(&mut sim, 0.05);
    let d = (sim.state.pos[1] - sim.state.pos[0]).length();
    let k = super::species::pair_stiffness(100.0, 20.0);
    let overlap = 1.25e-6 - d;
    assert!(
        (overlap - 1e-12 / k).abs() < 1e-3 * 1e-12 / k,
        "overlap {overlap:e} vs W/k = {:e}",
        1e-12 / k
    );
    // The bead is pressed into the wall by the particle's weight: overlap W/k_bead.
    let wall_overlap = sim.walls.overlap(1e-6, sim.state.pos[0]);
    assert!(
        (wall_overlap - 1e-12 / 100.0).abs() < 1e-3 * 1e-14,
        "{wall_overlap:e}"
    );
    assert!(sim.state.pos[1].x.abs() < 1e-12 && sim.state.pos[1].y.abs() < 1e-12);
}

/// Two weightless non-magnetic particles 0.8 µm apart on z, bonded at rest length 0.5 µm.
fn bonded_pair(s: &Scenario, k1: f64, ks: f64) -> Simulation {
    let mut sim = s.simulation(vec![
        DVec3::new(0.0, 0.0, -0.4e-6),
        DVec3::new(0.0, 0.0, 0.4e-6),
    ]);
    sim.species = vec![small_species(100.0)];
    sim.terms.push(Box::new(super::forces::Bonds {
        list: vec![super::forces::Bond {
            a: 0,
            b: 1,
            rest_m: 0.5e-6,
            k1_n_per_m: k1,
            ks_n_per_m2: ks,
        }],
    }));
    sim
}

#[test]
fn a_stretched_bond_relaxes_to_its_rest_length_about_a_fixed_centre() {
    // Released in still fluid: overdamped, ζ dδ/dt = −2(k₁δ + k_sδ|δ|).
    let mut s = uniform_field(0.0);
    s.fluid.mean_velocity_m_per_s = 0.0;
    let (k1, ks) = (1e-6, 300.0);
    let mut sim = bonded_pair(&s, k1, ks);
    // Time constant of the linear part: ζ/(2k₁) = 1 ms; run 20 of them.
    run_until(&mut sim, 0.02);
    let d = (sim.state.pos[1] - sim.state.pos[0]).length();
    assert!((d - 0.5e-6).abs() < 1e-3 * 0.5e-6, "length {d:e}");
    assert!((sim.state.pos[0] + sim.state.pos[1]).length() < 1e-15);
    // On the way the stretch follows the closed form of the quadratic-plus-linear decay:
    // t(δ) = ζ/(2k₁)·ln[(δ₀/δ)·(k₁ + k_sδ)/(k₁ + k_sδ₀)].
    let mut sim = bonded_pair(&s, k1, ks);
    // The step control watches approaching pairs, not the stretch of a bond, so the steps are
    // capped here well below the fastest decay time ζ/(2k_sδ₀) = 11 µs (first order in dt).
    sim.settings.dt_max_s = 1e-7;
    let (d0, d1, zeta) = (0.3e-6, 0.01e-6, 2e-9);
    let t = zeta / (2.0 * k1) * ((d0 / d1) * (k1 + ks * d1) / (k1 + ks * d0)).ln();
    run_until(&mut sim, t);
    let delta = (sim.state.pos[1] - sim.state.pos[0]).length() - 0.5e-6;
    assert!(
        (delta - d1).abs() < 0.03 * d1,
        "stretch {delta:e} at t = {t:e} s, closed form {d1:e}"
    );
}

#[test]
fn the_bead_species_by_hand() {
    // ρ = 1800 kg/m³, a = 1 µm: m = 1800 · 4.18879e-18 = 7.53982e-15 kg; buoyant weight with
    // blood of 1055 kg/m³: 745 · 4.18879e-18 · 9.80665 = 3.06031e-14 N; ζ = 6π · 0.015 · 1e-6 =
    // 2.82743e-7 N·s/m.
    let mut s = Scenario::default();
    s.dynamics.gravity = true;
    let b = s.bead_species();
    assert!((b.mass_kg - 7.53982e-15).abs() < 1e-19, "{:e}", b.mass_kg);
    assert!(
        (b.weight_n.z + 3.06031e-14).abs() < 1e-18,
        "{:e}",
        b.weight_n.z
    );
    assert!(b.weight_n.x == 0.0 && b.weight_n.y == 0.0);
    assert!((b.friction_n_s_per_m - 2.82743e-7).abs() < 1e-11);
    s.dynamics.gravity = false;
    assert_eq!(s.bead_species().weight_n, DVec3::ZERO);
}

#[test]
fn washed_out_beads_are_removed_in_order_and_counted() {
    let s = uniform_field(0.0);
    let h = 0.5 * s.channel.length_m;
    let mut sim = s.simulation(vec![
        DVec3::new(0.0, -h - 1e-6, 0.0),
        DVec3::new(1e-6, 0.0, 0.0),
        DVec3::new(2e-6, h + 3e-6, 0.0),
        DVec3::new(3e-6, h, 0.0),
    ]);
    sim.state.species_of = vec![0, 0, 0, 0];
    sim.remove_washed_out();
    assert_eq!(sim.state.ids, vec![1, 3]);
    assert_eq!(sim.state.washed_out, 2);
    assert_eq!(
        sim.state.pos,
        vec![DVec3::new(1e-6, 0.0, 0.0), DVec3::new(3e-6, h, 0.0)]
    );
    assert_eq!(sim.state.species_of.len(), 2);
    assert_eq!(sim.state.moment.len(), 2);
}

#[test]
fn observables_of_two_free_beads_by_hand() {
    // No field, plug flow of 460 µm/s: two beads far apart move with the fluid; no chain, so
    // no gap, thickness or chain position.
    let mut s = uniform_field(0.0);
    s.fluid.mean_velocity_m_per_s = 460e-6;
    let mut sim = s.simulation(vec![DVec3::ZERO, DVec3::new(0.0, 40e-6, 0.0)]);
    sim.evaluate().unwrap();
    let stats = crate::analysis::chains_of(&sim);
    let o = crate::analysis::Observables::of(&sim, &stats);
    assert_eq!((o.beads, o.washed_out, o.chains, o.singles), (2, 0, 0, 2));
    assert!((o.mean_speed_m_per_s - 460e-6).abs() < 1e-18);
    assert_eq!(o.mean_gap_m, None);
    assert_eq!(o.mean_thickness, None);
    assert_eq!(o.mean_chain_y_m, None);
    assert_eq!(o.max_overlap_m, 0.0);
    assert_eq!(o.time_s, 0.0);
    let row = o.csv_row();
    assert_eq!(row.split(',').count(), 15);
    assert!(!row.contains("NaN"));
}

/// Two touching beads along a strong field, with the contact spring softened so that the
/// steady force holds them 0.9 % of a radius into each other (just under the 1 % limit).
#[test]
fn a_steady_overlap_under_the_limit_lets_the_step_grow() {
    let a = 1e-6;
    let mut s = uniform_field(1.0);
    s.beads.susceptibility = 0.8;
    let pos = vec![DVec3::new(0.0, 0.0, -a), DVec3::new(0.0, 0.0, a)];
    let mut probe = s.simulation(pos.clone());
    probe.evaluate().unwrap();
    // At contact the spring is at rest: the force is the dipolar attraction alone.
    let attraction = probe.eval.force[1].z.abs();
    assert!(probe.eval.force[1].z < 0.0, "bead 1 is pulled down");
    s.dynamics.contact_stiffness_n_per_m = attraction / (0.009 * a);
    s.dynamics.dt_initial_s = 1e-12;
    let mut sim = s.simulation(pos);
    run_until(&mut sim, 0.1);
    let overlap = 2.0 * a - (sim.state.pos[1] - sim.state.pos[0]).length();
    assert!(
        (overlap / (0.009 * a) - 1.0).abs() < 0.05,
        "overlap {overlap:e} m"
    );
    // Doubling at most per step, 1e-12 s reaches dt_max_s (0.02 s) in about 35 steps.
    assert_eq!(sim.state.dt_s, s.dynamics.dt_max_s, "the step stayed small");
    assert!(sim.state.steps < 100, "{} steps", sim.state.steps);
}

#[test]
fn the_forces_of_the_terms_add_up_to_the_total_and_the_magnetic_part_is_the_dipole_law() {
    // Two χ = 0.4 beads touching along a uniform 0.5 T field (no gradient, no flow): the
    // magnetic force on each is the dipole-dipole force; the contact pushes them apart; the
    // groups add up to the total force of the evaluation.
    let mut s = uniform_field(0.5);
    s.induction.enabled = false;
    let a = s.beads.radius_m.mean_m();
    let mut sim = s.simulation(vec![
        DVec3::new(0.0, 0.0, -a),
        DVec3::new(0.0, 0.0, a * 0.999),
    ]);
    sim.evaluate().unwrap();
    let magnetic = sim.force_of_terms(|n| n == "gradient" || n == "dipolar");
    let rest = sim.force_of_terms(|n| n != "gradient" && n != "dipolar");
    for i in 0..2 {
        let sum = magnetic[i] + rest[i];
        assert!(
            (sum - sim.eval.force[i]).length() <= 1e-12 * sim.eval.force[i].length().max(1e-30)
        );
    }
    // Two equal moments m ∥ z at distance d along z attract with 6µ0m²/(4πd⁴).
    let m = sim.state.moment[0].length();
    let d = a * 1.999;
    let attraction = 6.0 * crate::constants::MU0_OVER_4PI * m * m / d.powi(4);
    assert!(
        (magnetic[0].z - attraction).abs() < 1e-9 * attraction,
        "{magnetic:?}"
    );
    assert!((magnetic[1].z + attraction).abs() < 1e-9 * attraction);
    assert!(
        rest[0].z < 0.0 && rest[1].z > 0.0,
        "the contact pushes apart: {rest:?}"
    );
}

/// A chain of 10 beads spanning the duct at its centre, held together by a 0.5 T field along
/// z, pulled upstream by `pull` (N) on each bead, in the duct flow with drag model `model`:
/// its mean velocity along y between 5 and 6 ms (m/s, once its shape has settled), and the
/// beads' final positions.
fn pulled_chain(model: crate::hydro::Hydrodynamics, pull: f64) -> (f64, Vec<DVec3>) {
    let mut s = uniform_field(0.5);
    s.fluid.mean_velocity_m_per_s = 460e-6;
    s.fluid.profile = crate::fluid::FlowProfile::Poiseuille;
    s.fluid.hydrodynamics = model;
    let start: Vec<DVec3> = (0..10)
        .map(|k| DVec3::new(0.0, 0.0, -9e-6 + 2e-6 * k as f64))
        .collect();
    let mut sim = s.simulation(start);
    sim.terms.push(Box::new(super::forces::External {
        forces: (0..10).map(|k| (k, DVec3::new(0.0, -pull, 0.0))).collect(),
    }));
    run_until(&mut sim, 5e-3);
    let (settled, t1) = (sim.state.pos.clone(), sim.state.time_s);
    run_until(&mut sim, 6e-3);
    let dy: f64 = sim
        .state
        .pos
        .iter()
        .zip(&settled)
        .map(|(p, q)| p.y - q.y)
        .sum();
    (dy / (10.0 * (sim.state.time_s - t1)), sim.state.pos.clone())
}

#[test]
fn a_pulled_spanning_chain_moves_at_the_speed_its_drag_model_gives() {
    // Steady, Σ_i ζ_i(u_i − V) = 10·pull. Free-draining: ζ = 6πηa, u_i the duct's velocity at
    // each bead. Brinkman, a lone post: u_i = φ_i·Ū∞(0), ζ = 4πηc·H/Σφ, so
    // V = Ū∞(0)·Σφ/10 − pull·Σφ/(4πηc·H). Measured: 417.2 µm/s (free-draining, 5e-7 off) and
    // 341.8 µm/s (brinkman, 0.5 % off its 340.1).
    let pull = 50e-12;
    let flow = crate::fluid::Flow::new(
        0.015,
        1055.0,
        460e-6,
        crate::fluid::FlowProfile::Poiseuille,
        25e-6,
        10e-6,
    );
    let (free, pos) = pulled_chain(crate::hydro::Hydrodynamics::FreeDraining, pull);
    let mean_u = pos.iter().map(|p| flow.velocity(*p).y).sum::<f64>() / 10.0;
    let expected_free = mean_u - pull / flow.friction(1e-6);
    assert!(
        (free / expected_free - 1.0).abs() < 0.01,
        "{free} vs {expected_free}"
    );
    let (post, pos) = pulled_chain(crate::hydro::Hydrodynamics::Brinkman, pull);
    let mean = flow.depth_averaged_velocity(0.0);
    let phi: f64 = pos
        .iter()
        .map(|p| flow.velocity(*p).y / flow.depth_averaged_velocity(p.x))
        .sum();
    let c = crate::hydro::brinkman::Brinkman::new(0.015, 20e-6).post_coefficient(1e-6);
    let expected_post =
        mean * phi / 10.0 - pull * phi / (4.0 * std::f64::consts::PI * 0.015 * c * 20e-6);
    assert!(
        (post / expected_post - 1.0).abs() < 0.01,
        "{post} vs {expected_post}"
    );
    // The two differ by far more than the tolerance: the post drifts slower under the pull.
    assert!(post < 0.9 * free, "{post} vs {free}");
    // rpy-slit: the beads held in the flow feel D(u) = M⁻¹u, held in a unit plug D(ŷ), so the
    // chain moving rigidly at V feels D(u) − V·D(ŷ) = 10·pull. Measured 216.6 µm/s against
    // 215.8 (0.4 %; 0.9 % between 1 and 2 ms, while the chain still bends): the explicit
    // coupling in the run gives the mobility matrix's steady motion.
    let (coupled, pos) = pulled_chain(crate::hydro::Hydrodynamics::RpySlit, pull);
    let held = |flow: &crate::fluid::Flow| -> f64 {
        let (bead, radius) = (vec![true; 10], vec![1e-6; 10]);
        let input = crate::hydro::DragInput {
            pos: &pos,
            bead: &bead,
            radius: &radius,
            pairs: &[],
            last_delta: &[],
            last_dt_s: 0.0,
            flow,
        };
        let mut friction = vec![flow.friction(1e-6); 10];
        use crate::hydro::DragModel;
        crate::hydro::rpy_slit::RpySlit::new(0.015, 20e-6)
            .held_drag(&input, &mut friction)
            .iter()
            .map(|d| d.y)
            .sum()
    };
    let unit = crate::fluid::Flow::new(
        0.015,
        1055.0,
        1.0,
        crate::fluid::FlowProfile::Uniform,
        25e-6,
        10e-6,
    );
    let expected_coupled = (held(&flow) - 10.0 * pull) / held(&unit);
    assert!(
        (coupled / expected_coupled - 1.0).abs() < 0.01,
        "{coupled} vs {expected_coupled}"
    );
}

/// Every tuning of P3M is recorded in the state with its measured errors: the first
/// evaluation tunes, an unchanged cloud does not, a cloud stretched by half along the channel
/// tunes again; the direct sum records nothing.
#[test]
fn every_p3m_tuning_is_recorded_with_its_measured_errors() {
    let text = crate::scenario::DEFAULT_TOML;
    let sets = [
        "dipoles.solver=\"p3m\"".to_string(),
        "run.bead_count=60".into(),
    ];
    let s = crate::scenario::load(text, "default", &sets).unwrap();
    let mut sim = s.simulation(s.random_positions().unwrap());
    sim.evaluate().unwrap();
    sim.evaluate().unwrap();
    assert_eq!(sim.state.dipole_tunings.len(), 1);
    for p in sim.state.pos.iter_mut() {
        p.y *= 1.5;
    }
    sim.evaluate().unwrap();
    let history = &sim.state.dipole_tunings;
    assert_eq!(history.len(), 2);
    for r in history {
        assert_eq!(r.beads, 60);
        assert!(
            r.measured_rms_force_error > 0.0 && r.measured_rms_force_error <= 1e-4,
            "{r:?}"
        );
        assert!(
            r.measured_rms_field_error > 0.0 && r.measured_rms_field_error <= 1e-4,
            "{r:?}"
        );
        assert!(r.parameters.contains_key("r_cut") && r.wall_s > 0.0);
    }
    let direct = crate::scenario::load(text, "default", &sets[1..]).unwrap();
    let mut sim = direct.simulation(direct.random_positions().unwrap());
    sim.evaluate().unwrap();
    assert!(sim.state.dipole_tunings.is_empty());
}

#[test]
fn a_multi_rate_run_ends_with_the_chains_of_the_global_run() {
    let t_end = 0.1;
    let (s, pos) = three_columns();
    let mut global = s.simulation(pos.clone());
    run_until(&mut global, t_end);
    let mut multi_s = s.clone();
    multi_s.dynamics.stepping = Stepping::MultiRate;
    let mut multi = multi_s.simulation(pos);
    run_until(&mut multi, t_end);
    let (g, m) = (chain_summary(&mut global), chain_summary(&mut multi));
    let worst = global
        .state
        .pos
        .iter()
        .zip(&multi.state.pos)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f64::max);
    println!(
        "global: {} steps ({} rejected), multi-rate: {} outer steps ({} rejected, {} with clusters) \
         and {} inner steps; largest position difference {worst:.3e} m; mean gap {:.4e} vs {:.4e} m",
        global.state.steps,
        global.state.rejected,
        multi.state.steps,
        multi.state.rejected,
        multi.state.multi_rate_steps,
        multi.state.inner_steps,
        g.mean_gap_m,
        m.mean_gap_m
    );
    assert_eq!(g.chains.len(), m.chains.len());
    assert!(worst < 1e-6, "positions differ by up to {worst} m");
    assert!((g.mean_gap_m - m.mean_gap_m).abs() < 0.05 * g.mean_gap_m);
    assert!(multi.state.multi_rate_steps > 0);
    assert!(multi.state.steps < global.state.steps);
}
