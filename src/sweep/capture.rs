//! The filter's answer across a sweep: the columns of `sweep.csv` that carry how many cells of
//! each type arrived and were captured in each run (`table::Capture`), and the capture fraction with its Wilson 95 % interval, pooled over seeds, against each axis and
//! against the mean gap (`sweep_capture_axisK.png`).

use super::spec::value_text;
use super::table::{Plan, Row};
use crate::plot::{Panel, Series, Style};
use magbeads_core::traffic::fate::wilson_interval;

/// The cell types that arrived in any of `rows`, sorted.
pub fn types(rows: &[Row]) -> Vec<String> {
    let mut out: Vec<String> = rows
        .iter()
        .flat_map(|r| r.capture.keys().cloned())
        .collect();
    out.sort();
    out.dedup();
    out
}

/// The `sweep.csv` header columns of `types` (with a leading comma each).
pub fn csv_header(types: &[String]) -> String {
    types
        .iter()
        .map(|t| {
            format!(
                ",{t}_n,{t}_captured,{t}_capture_fraction,{t}_capture_ci95_lo,{t}_capture_ci95_hi"
            )
        })
        .collect()
}

/// The `sweep.csv` cells of `row` for `types` (empty where a type did not arrive).
pub fn csv_cells(row: &Row, types: &[String]) -> String {
    types
        .iter()
        .map(|t| match row.capture.get(t) {
            Some(c) if c.n > 0 => {
                let [lo, hi] = wilson_interval(c.captured, c.n);
                let p = c.captured as f64 / c.n as f64;
                format!(",{},{},{p:e},{lo:e},{hi:e}", c.n, c.captured)
            }
            _ => ",,,,,".into(),
        })
        .collect()
}

/// One point of a capture curve: the axis value, the pooled fraction, its interval, and the
/// mean final gap of the runs pooled (µm), if they have one.
struct Pooled {
    x: f64,
    fraction: f64,
    interval: [f64; 2],
    gap_um: Option<f64>,
}

/// The capture of type `kind` against axis `k` (values `xs`) for the runs whose other axes
/// are `combo`, pooled over seeds.
fn pooled(rows: &[Row], k: usize, xs: &[f64], combo: &[usize], kind: &str) -> Vec<Pooled> {
    let others = |r: &Row| -> Vec<usize> {
        let c = &r.point.coords;
        (0..c.len()).filter(|&j| j != k).map(|j| c[j]).collect()
    };
    let mut out = Vec::new();
    for (c, &x) in xs.iter().enumerate() {
        let runs: Vec<&Row> = rows
            .iter()
            .filter(|r| r.point.coords[k] == c && others(r) == combo)
            .collect();
        let (n, captured) = runs
            .iter()
            .filter_map(|r| r.capture.get(kind))
            .fold((0, 0), |(n, k), c| (n + c.n, k + c.captured));
        if n == 0 {
            continue;
        }
        let gaps: Vec<f64> = (runs.iter())
            .filter_map(|r| r.last.as_ref().and_then(|o| o.mean_gap_m))
            .collect();
        out.push(Pooled {
            x,
            fraction: captured as f64 / n as f64,
            interval: wilson_interval(captured, n),
            gap_um: (!gaps.is_empty()).then(|| 1e6 * gaps.iter().sum::<f64>() / gaps.len() as f64),
        });
    }
    out
}

/// The three curves of one type: the fraction, and the interval's two edges dashed in its
/// colour `colour`; `at` picks each point's x (`None`: leave it out).
fn curves(
    label: &str,
    colour: usize,
    points: &[Pooled],
    at: impl Fn(&Pooled) -> Option<f64>,
) -> [Series; 3] {
    let line = |pick: &dyn Fn(&Pooled) -> f64| -> Vec<(f64, f64)> {
        points
            .iter()
            .filter_map(|p| Some((at(p)?, pick(p))))
            .collect()
    };
    let series = |label: String, points, style| Series {
        label,
        points,
        style,
        error_bars: Vec::new(),
    };
    [
        series(
            label.to_string(),
            line(&|p| p.fraction),
            Style::Colour(colour),
        ),
        series(
            format!("{label}: 95 % interval"),
            line(&|p| p.interval[0]),
            Style::ColourBand(colour),
        ),
        series(
            String::new(),
            line(&|p| p.interval[1]),
            Style::ColourBand(colour),
        ),
    ]
}

/// The panels of `sweep_capture_axisK.png` for axis `k` (values `xs`, label `x_label`): the
/// capture fraction of each type against the axis and against the mean gap, one curve per type
/// and combination of the other axes; `None` when no cells arrived.
pub fn panels(
    plan: &Plan,
    rows: &[Row],
    k: usize,
    xs: &[f64],
    x_label: &str,
) -> Option<[Panel; 2]> {
    let kinds = types(rows);
    if kinds.is_empty() {
        return None;
    }
    let others = |r: &Row| -> Vec<usize> {
        let c = &r.point.coords;
        (0..c.len()).filter(|&j| j != k).map(|j| c[j]).collect()
    };
    let mut combos: Vec<Vec<usize>> = rows.iter().map(others).collect();
    combos.sort();
    combos.dedup();
    let (mut by_axis, mut by_gap) = (Vec::new(), Vec::new());
    let mut colour = 0;
    for combo in &combos {
        let rest: Vec<String> = (plan.axes.iter().enumerate())
            .filter(|(j, _)| *j != k)
            .zip(combo)
            .map(|((_, a), &c)| format!("{} = {}", a.key, value_text(&a.values[c])))
            .collect();
        for kind in &kinds {
            let points = pooled(rows, k, xs, combo, kind);
            let label = [kind.clone()]
                .into_iter()
                .chain(rest.iter().cloned())
                .collect::<Vec<_>>()
                .join(", ");
            by_axis.extend(curves(&label, colour, &points, |p| Some(p.x)));
            by_gap.extend(curves(&label, colour, &points, |p| p.gap_um));
            colour += 1;
        }
    }
    let panel = |x_label: &str, series| Panel {
        title: "capture fraction (pooled over seeds)".into(),
        x_label: x_label.into(),
        y_label: "captured / arrived".into(),
        series,
    };
    Some([
        panel(x_label, by_axis),
        panel("mean gap between chains at the end (µm)", by_gap),
    ])
}
