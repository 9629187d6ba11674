//! The measured stretch curve of red blood cells (Mills et al. 2004, optical tweezers), shipped
//! in `data/rbc_stretch_mills2004.csv` (provenance in `data/README.md`), in SI units.

/// The data file: force (pN), transverse and axial diameters with their bands (µm).
const MILLS_CSV: &str = include_str!("../../data/rbc_stretch_mills2004.csv");

/// One measured point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredPoint {
    /// Force, N.
    pub force_n: f64,
    /// Transverse diameter, m, and its band (low, high).
    pub transverse_m: (f64, [f64; 2]),
    /// Axial diameter, m, and its band (low, high).
    pub axial_m: (f64, [f64; 2]),
}

/// The measured points, in order of force.
pub fn mills2004() -> Vec<MeasuredPoint> {
    MILLS_CSV
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|t| t.trim().parse().expect("shipped data parse"))
                .collect();
            let um = 1e-6;
            MeasuredPoint {
                force_n: v[0] * 1e-12,
                transverse_m: (v[1] * um, [v[3] * um, v[4] * um]),
                axial_m: (v[2] * um, [v[5] * um, v[6] * um]),
            }
        })
        .collect()
}

/// Linear interpolation of `(x, y)` samples (sorted by x) at `x`; `None` outside their range.
pub fn interpolate(samples: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = samples.partition_point(|s| s.0 < x);
    if k == 0 {
        return (samples.first()?.0 == x).then(|| samples[0].1);
    }
    let (a, b) = (samples[k - 1], *samples.get(k)?);
    Some(a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_data_parse_and_bracket_their_values() {
        let d = mills2004();
        assert_eq!(d.len(), 13);
        assert_eq!(d[0].force_n, 0.0);
        assert!((d[12].force_n - 192.688e-12).abs() < 1e-18);
        for p in &d {
            for (v, [lo, hi]) in [p.transverse_m, p.axial_m] {
                assert!(lo < v && v < hi);
            }
        }
        // The small-force transverse slope gives Hénon's modulus (physics.md §6.2: 2.46 µN/m).
        let slope = (d[0].transverse_m.0 - d[1].transverse_m.0) / d[1].force_n;
        let mu = 1.0 / (2.0 * std::f64::consts::PI * slope);
        assert!((mu - 2.46e-6).abs() < 0.01e-6, "{mu:e}");
    }

    #[test]
    fn interpolation_is_linear_and_refuses_to_extrapolate() {
        let s = [(0.0, 1.0), (2.0, 3.0), (4.0, 4.0)];
        assert_eq!(interpolate(&s, 1.0), Some(2.0));
        assert_eq!(interpolate(&s, 3.0), Some(3.5));
        assert_eq!(interpolate(&s, 0.0), Some(1.0));
        assert_eq!(interpolate(&s, 4.0), Some(4.0));
        assert_eq!(interpolate(&s, 4.5), None);
        assert_eq!(interpolate(&s, -1.0), None);
    }
}
