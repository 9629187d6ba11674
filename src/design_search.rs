//! The search of `magbeads design`, as a pure function of an evaluation: the grid first, then
//! regula falsi between the adjacent grid points whose gaps bracket the target, until a gap is
//! within the tolerance or the iterations are spent.

/// The outcome of a search over evaluations of type `T`.
#[derive(Clone, Debug, PartialEq)]
pub struct Search<T> {
    /// Every evaluation with its bias (T), sorted by bias.
    pub evaluated: Vec<(f64, T)>,
    /// Whether a grid interval bracketed the target.
    pub reachable: bool,
    /// Index into `evaluated` of the evaluation whose gap is closest to the target, if any gap
    /// was defined.
    pub closest: Option<usize>,
    /// Where the defined gaps lie when the target was not bracketed.
    pub miss: Option<Miss>,
}

/// Why no grid interval bracketed the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Miss {
    /// No evaluation had a gap (fewer than two chains everywhere).
    NoGap,
    /// Every gap is above the target; the smallest, m.
    AllAbove(f64),
    /// Every gap is below the target; the largest, m.
    AllBelow(f64),
}

/// Searches the bias whose gap (`gap_of` of an evaluation, m) is `target` (m): `evaluate` at
/// every point of `grid` (T, increasing), then up to `iterations` regula-falsi steps (each
/// kept 10 % inside its bracket) until a gap is within `tolerance` (m) of the target. An
/// evaluation without a gap inside the bracket ends the refinement. The first error of
/// `evaluate` is returned as it is.
pub fn find_bias<T: Clone, E>(
    grid: &[f64],
    target: f64,
    tolerance: f64,
    iterations: usize,
    mut evaluate: impl FnMut(f64) -> Result<T, E>,
    gap_of: impl Fn(&T) -> Option<f64>,
) -> Result<Search<T>, E> {
    let mut evaluated = Vec::with_capacity(grid.len() + iterations);
    for &b in grid {
        evaluated.push((b, evaluate(b)?));
    }
    let bracket = evaluated.windows(2).find_map(|w| {
        let (g0, g1) = (gap_of(&w[0].1)?, gap_of(&w[1].1)?);
        ((g0 - target) * (g1 - target) <= 0.0).then(|| ((w[0].0, g0), (w[1].0, g1)))
    });
    let reachable = bracket.is_some();
    if let Some((mut lo, mut hi)) = bracket {
        for _ in 0..iterations {
            if (lo.1 - target).abs() <= tolerance || (hi.1 - target).abs() <= tolerance {
                break;
            }
            let t = ((target - lo.1) / (hi.1 - lo.1)).clamp(0.1, 0.9);
            let b = lo.0 + t * (hi.0 - lo.0);
            let e = evaluate(b)?;
            let g = gap_of(&e);
            evaluated.push((b, e));
            match g {
                Some(g) if (g - target) * (lo.1 - target) > 0.0 => lo = (b, g),
                Some(g) => hi = (b, g),
                None => break,
            }
        }
    }
    evaluated.sort_by(|x, y| x.0.total_cmp(&y.0));
    let distance = |e: &T| gap_of(e).map(|g| (g - target).abs());
    let closest = (0..evaluated.len())
        .filter(|&i| distance(&evaluated[i].1).is_some())
        .min_by(|&i, &j| {
            let d = |k: usize| distance(&evaluated[k].1).unwrap_or(f64::INFINITY);
            d(i).total_cmp(&d(j))
        });
    let gaps: Vec<f64> = evaluated.iter().filter_map(|(_, e)| gap_of(e)).collect();
    let miss = (!reachable).then(|| {
        if gaps.is_empty() {
            Miss::NoGap
        } else if gaps.iter().all(|g| *g > target) {
            Miss::AllAbove(gaps.iter().copied().fold(f64::INFINITY, f64::min))
        } else {
            Miss::AllBelow(gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        }
    });
    Ok(Search {
        evaluated,
        reachable,
        closest,
        miss,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    type Found = Search<Option<f64>>;

    /// The search on a known gap function g(b) (m), the evaluation being the gap itself.
    fn search(grid: &[f64], target: f64, g: impl Fn(f64) -> Option<f64>) -> Found {
        find_bias(grid, target, 0.01e-6, 8, |b| Ok::<_, ()>(g(b)), |e| *e).unwrap()
    }

    #[test]
    fn a_linear_gap_is_solved_in_one_step_between_the_grid_points() {
        // g(b) = 20 − 8b µm, target 14 µm: b* = 0.75 T, between the grid points 0.5 and 1.
        let found = search(&[0.0, 0.5, 1.0], 14e-6, |b| Some((20.0 - 8.0 * b) * 1e-6));
        assert!(found.reachable && found.miss.is_none());
        let (b, g) = found.evaluated[found.closest.unwrap()];
        assert!((b - 0.75).abs() < 1e-12, "{b}");
        assert!((g.unwrap() - 14e-6).abs() < 1e-15);
        assert_eq!(found.evaluated.len(), 4, "three grid points and one step");
    }

    #[test]
    fn each_step_stays_a_tenth_inside_its_bracket() {
        // Target near the bracket's end: regula falsi would jump to 0.9875 T at once; held a
        // tenth inside [0.5, 1] T it goes to 0.95 T first, then to the answer.
        let found = search(&[0.0, 0.5, 1.0], 12.1e-6, |b| Some(20e-6 - 8e-6 * b));
        let biases: Vec<f64> = found.evaluated.iter().map(|e| e.0).collect();
        assert_eq!(biases.len(), 5, "{biases:?}");
        assert!((biases[2] - 0.95).abs() < 1e-12, "{biases:?}");
        let (b, _) = found.evaluated[found.closest.unwrap()];
        assert!((b - 0.9875).abs() < 1e-9, "{b}");
    }

    #[test]
    fn a_curved_gap_converges_within_the_tolerance() {
        // g(b) = 20 − 8b² µm, target 14 µm: b* = √0.75.
        let found = search(&[0.0, 0.5, 1.0], 14e-6, |b| {
            Some((20.0 - 8.0 * b * b) * 1e-6)
        });
        let (b, g) = found.evaluated[found.closest.unwrap()];
        assert!((g.unwrap() - 14e-6).abs() <= 0.01e-6, "{b} {g:?}");
        assert!((b - 0.75f64.sqrt()).abs() < 1e-3, "{b}");
        assert!(found.evaluated.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn an_unreachable_target_says_on_which_side_it_lies() {
        let line = |b: f64| Some(20e-6 - 8e-6 * b);
        let above = search(&[0.0, 0.5, 1.0], 30e-6, line);
        assert!(!above.reachable);
        assert_eq!(above.miss, Some(Miss::AllBelow(20e-6)));
        assert_eq!(above.evaluated[above.closest.unwrap()].0, 0.0);
        let below = search(&[0.0, 0.5, 1.0], 5e-6, line);
        assert_eq!(below.miss, Some(Miss::AllAbove(20e-6 - 8e-6)));
        assert_eq!(below.evaluated[below.closest.unwrap()].0, 1.0);
        assert_eq!(below.evaluated.len(), 3, "no refinement without a bracket");
        let none = search(&[0.0, 1.0], 14e-6, |_| None);
        assert_eq!((none.miss, none.closest), (Some(Miss::NoGap), None));
    }

    #[test]
    fn a_failing_evaluation_ends_the_search_with_its_error() {
        let mut calls = 0;
        let r = find_bias(
            &[0.0, 0.5, 1.0],
            14e-6,
            1e-9,
            8,
            |b| {
                calls += 1;
                if b > 0.6 && b < 0.9 {
                    Err(format!("the run at {b} T failed"))
                } else {
                    Ok(Some((20.0 - 8.0 * b) * 1e-6))
                }
            },
            |e| *e,
        );
        assert_eq!(r.unwrap_err(), "the run at 0.75 T failed");
        assert_eq!(calls, 4);
    }

    #[test]
    fn a_point_without_a_gap_inside_the_bracket_stops_the_refinement() {
        let found = search(&[0.0, 0.5, 1.0], 14e-6, |b| {
            (!(0.6..=0.9).contains(&b)).then_some((20.0 - 8.0 * b) * 1e-6)
        });
        assert!(found.reachable);
        assert_eq!(found.evaluated.len(), 4);
        let (b, _) = found.evaluated[found.closest.unwrap()];
        assert!(b == 0.5 || b == 1.0, "{b}");
    }
}
