//! When cells arrive: each stream of each phase a Poisson process of its rate over the phase,
//! drawn from the scenario's seed, the phase's index and the stream's (so a stream's arrivals
//! do not change when another stream or phase is edited).

use crate::scenario::RunSpec;
use rand::SeedableRng;
use rand_distr::{Distribution, Exp};

/// One arrival to come.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrival {
    /// When, s.
    pub time_s: f64,
    /// The cell type's name.
    pub cell_type: String,
}

/// The seed of stream `stream` of phase `phase` under the scenario's `seed`.
fn stream_seed(seed: u64, phase: usize, stream: usize) -> u64 {
    seed ^ 0x5eed_ce11_0000_0000 ^ ((phase as u64) << 20) ^ (stream as u64)
}

/// Every arrival of the run's inflows, in time order (ties by phase and stream).
pub fn arrivals(run: &RunSpec, seed: u64) -> Vec<Arrival> {
    let ends = run.phase_ends();
    let mut out = Vec::new();
    for (i, phase) in run.phases.iter().enumerate() {
        let (start, end) = (if i == 0 { 0.0 } else { ends[i - 1] }, ends[i]);
        for (j, stream) in phase.inflow.iter().enumerate() {
            let Ok(gap) = Exp::new(stream.rate_per_s) else {
                continue;
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(stream_seed(seed, i, j));
            let mut t = start;
            loop {
                t += gap.sample(&mut rng);
                if t >= end || t.is_nan() {
                    break;
                }
                out.push(Arrival {
                    time_s: t,
                    cell_type: stream.cell_type.clone(),
                });
            }
        }
    }
    out.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{InflowSpec, Scenario};

    fn run_with(rates: &[(&str, f64)], duration: f64) -> RunSpec {
        let mut run = Scenario::default().run;
        run.phases.truncate(1);
        run.phases[0].duration_s = duration;
        run.phases[0].inflow = rates
            .iter()
            .map(|(t, r)| InflowSpec {
                cell_type: t.to_string(),
                rate_per_s: *r,
            })
            .collect();
        run
    }

    #[test]
    fn arrivals_are_poisson_over_a_long_phase() {
        // 5/s over 400 s: the count is Poisson of mean 2000, sd 44.7; a 4.4-sd band (false
        // alarm 1e-5) is ±197. The gaps are exponential: their mean 0.2 s within 4.4 sd/√n.
        let (rate, t) = (5.0, 400.0);
        for seed in [1u64, 2, 3] {
            let a = arrivals(&run_with(&[("ctc", rate)], t), seed);
            let n = a.len() as f64;
            assert!(
                (n - rate * t).abs() < 4.4 * (rate * t).sqrt(),
                "seed {seed}: {n}"
            );
            let gaps: Vec<f64> = a.windows(2).map(|w| w[1].time_s - w[0].time_s).collect();
            let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
            let sd_of_mean = (1.0 / rate) / (gaps.len() as f64).sqrt();
            assert!((mean - 1.0 / rate).abs() < 4.4 * sd_of_mean, "{mean}");
            // Exponential: the fraction of gaps above the mean is e^-1.
            let above = gaps.iter().filter(|&&g| g > 1.0 / rate).count() as f64 / gaps.len() as f64;
            let e = (-1f64).exp();
            let sd = (e * (1.0 - e) / gaps.len() as f64).sqrt();
            assert!((above - e).abs() < 4.4 * sd, "{above}");
            assert!(a.iter().all(|x| x.time_s > 0.0 && x.time_s < t));
        }
    }

    #[test]
    fn streams_are_independent_and_follow_the_seed() {
        let one = arrivals(&run_with(&[("ctc", 3.0)], 10.0), 7);
        let two = arrivals(&run_with(&[("ctc", 3.0), ("rbc", 50.0)], 10.0), 7);
        let ctc: Vec<&Arrival> = two.iter().filter(|a| a.cell_type == "ctc").collect();
        assert_eq!(ctc.len(), one.len());
        assert!(one.iter().zip(ctc).all(|(a, b)| a == b));
        assert!(two.windows(2).all(|w| w[0].time_s <= w[1].time_s));
        assert_ne!(arrivals(&run_with(&[("ctc", 3.0)], 10.0), 8), one);
        assert!(arrivals(&run_with(&[("ctc", 0.0)], 10.0), 7).is_empty());
    }
}
