//! The bead radius of a scenario: one radius for every bead, or a log-normal distribution
//! (polydisperse beads), drawn per bead from the scenario's seed.

use rand::SeedableRng;
use rand_distr::{Distribution, LogNormal};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Largest coefficient of variation of a radius distribution.
pub const MAX_RADIUS_CV: f64 = 0.5;
/// Draws are truncated at this many standard deviations of ln a (redrawn beyond).
pub const TRUNCATION_SIGMAS: f64 = 3.0;
/// Stream of the radius draws, mixed into the scenario's seed (independent of the placement's).
const RADIUS_STREAM: u64 = 0x7261_6469_7573_0001;

/// Radius of the beads, m: `radius_m = 1e-6` or `radius_m = { mean_m = 1e-6, cv = 0.1 }`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BeadRadius {
    /// Every bead has this radius, m.
    Fixed(f64),
    /// Log-normal radii with this mean (m) and coefficient of variation (standard deviation
    /// over mean), truncated at ±3 standard deviations of ln a.
    LogNormal {
        /// Mean radius, m.
        mean_m: f64,
        /// Coefficient of variation.
        cv: f64,
    },
}

impl BeadRadius {
    /// Mean radius, m (the radius itself when fixed).
    pub fn mean_m(&self) -> f64 {
        match *self {
            BeadRadius::Fixed(a) | BeadRadius::LogNormal { mean_m: a, .. } => a,
        }
    }

    /// Whether every bead has the same radius.
    pub fn is_fixed(&self) -> bool {
        matches!(self, BeadRadius::Fixed(_))
    }

    /// µ and σ of ln a for the log-normal of this mean and cv.
    fn log_parameters(mean: f64, cv: f64) -> (f64, f64) {
        let var = (1.0 + cv * cv).ln();
        (mean.ln() - 0.5 * var, var.sqrt())
    }

    /// Largest radius a draw can give, m.
    pub fn max_m(&self) -> f64 {
        match *self {
            BeadRadius::Fixed(a) => a,
            BeadRadius::LogNormal { mean_m, cv } => {
                let (mu, sigma) = Self::log_parameters(mean_m, cv);
                (mu + TRUNCATION_SIGMAS * sigma).exp()
            }
        }
    }

    /// Mean bead volume, m³: 4π/3·E\[a³\] (E\[a³\] = mean³·(1 + cv²)³ for the untruncated law).
    pub fn mean_volume_m3(&self) -> f64 {
        let a = self.mean_m();
        let cv = match *self {
            BeadRadius::Fixed(_) => 0.0,
            BeadRadius::LogNormal { cv, .. } => cv,
        };
        crate::constants::sphere_volume(a) * (1.0 + cv * cv).powi(3)
    }

    /// Radii of `n` beads, m, reproducible from `seed`; bead k's radius does not depend on `n`.
    pub fn draw(&self, n: usize, seed: u64) -> Vec<f64> {
        match *self {
            BeadRadius::Fixed(a) => vec![a; n],
            BeadRadius::LogNormal { cv: 0.0, mean_m } => vec![mean_m; n],
            BeadRadius::LogNormal { mean_m, cv } => {
                let (mu, sigma) = Self::log_parameters(mean_m, cv);
                let law = LogNormal::new(mu, sigma).expect("validated: sigma finite and > 0");
                let (lo, hi) = (
                    (mu - TRUNCATION_SIGMAS * sigma).exp(),
                    (mu + TRUNCATION_SIGMAS * sigma).exp(),
                );
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ RADIUS_STREAM);
                (0..n)
                    .map(|_| loop {
                        let a = law.sample(&mut rng);
                        if (lo..=hi).contains(&a) {
                            break a;
                        }
                    })
                    .collect()
            }
        }
    }
}

impl Default for BeadRadius {
    fn default() -> Self {
        BeadRadius::Fixed(1e-6)
    }
}

/// The table form, for serde.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Distribution_ {
    mean_m: f64,
    cv: f64,
}

impl Serialize for BeadRadius {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            BeadRadius::Fixed(a) => s.serialize_f64(a),
            BeadRadius::LogNormal { mean_m, cv } => Distribution_ { mean_m, cv }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for BeadRadius {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = BeadRadius;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a radius in m (a number) or a log-normal distribution { mean_m = …, cv = … }",
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<BeadRadius, E> {
                Ok(BeadRadius::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<BeadRadius, E> {
                Ok(BeadRadius::Fixed(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<BeadRadius, E> {
                Ok(BeadRadius::Fixed(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<BeadRadius, A::Error> {
                let t =
                    Distribution_::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(BeadRadius::LogNormal {
                    mean_m: t.mean_m,
                    cv: t.cv,
                })
            }
        }
        d.deserialize_any(Visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_have_the_mean_and_cv_asked_for_and_do_not_depend_on_the_count() {
        let r = BeadRadius::LogNormal {
            mean_m: 1e-6,
            cv: 0.2,
        };
        let a = r.draw(200_000, 7);
        let n = a.len() as f64;
        let mean = a.iter().sum::<f64>() / n;
        let sd = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // Sampling error of the mean: 0.2e-6/sqrt(2e5) = 4.5e-10 m; the ±3σ truncation
        // moves the mean by less than 1e-3 relative and the sd by about 1 %.
        assert!((mean / 1e-6 - 1.0).abs() < 3e-3, "mean {mean:e}");
        assert!((sd / mean / 0.2 - 1.0).abs() < 0.03, "cv {}", sd / mean);
        assert!(a.iter().all(|&x| x <= r.max_m() && x > 0.0));
        assert_eq!(r.draw(10, 7)[..], a[..10]);
        assert_ne!(r.draw(10, 8)[..], a[..10]);
        // Mean volume by hand: (1 + 0.04)³ = 1.124864 times the mean sphere's.
        let v = crate::constants::sphere_volume(1e-6);
        assert!((r.mean_volume_m3() / v - 1.124864).abs() < 1e-12);
        let mv = a
            .iter()
            .map(|&x| crate::constants::sphere_volume(x))
            .sum::<f64>()
            / n;
        assert!((mv / r.mean_volume_m3() - 1.0).abs() < 0.01, "{}", mv / v);
    }

    #[test]
    fn a_fixed_radius_is_every_beads_and_both_forms_round_trip() {
        assert_eq!(BeadRadius::Fixed(2e-6).draw(3, 1), vec![2e-6; 3]);
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct T {
            r: BeadRadius,
        }
        for r in [
            BeadRadius::Fixed(1.5e-6),
            BeadRadius::LogNormal {
                mean_m: 1e-6,
                cv: 0.1,
            },
        ] {
            let text = toml::to_string(&T { r }).unwrap();
            assert_eq!(toml::from_str::<T>(&text).unwrap(), T { r }, "{text}");
        }
        assert_eq!(
            toml::from_str::<T>("r = 2").unwrap().r,
            BeadRadius::Fixed(2.0)
        );
        let e = toml::from_str::<T>("r = { mean_m = 1e-6, sd = 0.1 }").unwrap_err();
        assert!(e.to_string().contains("unknown field `sd`"), "{e}");
        let e = toml::from_str::<T>("r = \"big\"").unwrap_err();
        assert!(e.to_string().contains("log-normal"), "{e}");
    }
}
