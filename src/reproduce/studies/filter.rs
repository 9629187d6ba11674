//! The filter (beyond the paper): cells of several types carried through the self-organised
//! array at each bias; capture and passage by type with Wilson intervals, the array's health,
//! the paths of the cells, and which bias separates the tumour cells from the blood best.

use super::*;
use crate::sweep::table::{capture_of, Capture};
use magbeads_core::traffic::fate::wilson_interval;
use std::collections::BTreeMap;

/// The cells and the array of the runs at one bias, pooled over seeds.
struct AtBias {
    bias_t: f64,
    /// Cells by type, pooled.
    cells: BTreeMap<String, Capture>,
    /// `cells.array_health` of each run.
    health: Vec<Value>,
    /// The first seed's run folder.
    first: Option<PathBuf>,
}

impl AtBias {
    fn read(bias_t: f64, runs: &[&SweepRow]) -> AtBias {
        let mut cells: BTreeMap<String, Capture> = BTreeMap::new();
        let mut health = Vec::new();
        for run in runs {
            let Ok(summary) = json(&run.folder.join("summary.json")) else {
                continue;
            };
            for (kind, c) in capture_of(&summary) {
                cells.entry(kind).or_default().add(&c);
            }
            health.push(summary["cells"]["array_health"].clone());
        }
        let first = runs
            .iter()
            .find(|r| r.repeat == 0)
            .map(|r| r.folder.clone());
        AtBias {
            bias_t,
            cells,
            health,
            first,
        }
    }

    /// The pooled counts of the types for which `pick` holds.
    fn pooled(&self, pick: impl Fn(&str) -> bool) -> Capture {
        let mut out = Capture::default();
        for (_, c) in self.cells.iter().filter(|(k, _)| pick(k)) {
            out.add(c);
        }
        out
    }

    /// The mean over seeds of the health entry `key`.
    fn health_mean(&self, key: &str) -> Option<f64> {
        let v: Vec<f64> = self.health.iter().filter_map(|h| h[key].as_f64()).collect();
        mean_sd(&v).map(|m| m.0)
    }
}

/// Whether a cell type is a tumour cell (its name starts with `ctc`).
fn is_tumour(kind: &str) -> bool {
    kind.starts_with("ctc")
}

/// `k/n (lo–hi)`: a count, its arrivals and the Wilson 95 % interval of the fraction.
fn fraction_text(k: usize, n: usize) -> String {
    if n == 0 {
        return "—".into();
    }
    let [lo, hi] = wilson_interval(k, n);
    format!("{k}/{n} ({lo:.2}–{hi:.2})")
}

/// The table of fates: a row per cell type and bias.
fn fates_table(biases: &[AtBias]) -> Table {
    let mut rows = Vec::new();
    let kinds: std::collections::BTreeSet<&String> =
        biases.iter().flat_map(|b| b.cells.keys()).collect();
    for kind in kinds {
        for b in biases {
            let c = b.cells.get(kind).copied().unwrap_or_default();
            rows.push(vec![
                kind.clone(),
                format!("{}", b.bias_t),
                format!("{}", c.n),
                fraction_text(c.captured, c.n),
                fraction_text(c.passed, c.n),
                format!("{}", c.n - c.captured - c.passed),
            ]);
        }
    }
    Table {
        caption: "Fates of the cells that arrived, by type and bias, pooled over seeds: captured and passed with the Wilson 95 % interval of the fraction; a cell still in the array when the run ends is neither".into(),
        header: ["type", "bias (T)", "arrived", "captured", "passed", "in the array at the end"]
            .map(String::from)
            .to_vec(),
        rows,
    }
}

/// The table of the array's health per bias (means over seeds).
fn health_table(biases: &[AtBias]) -> Table {
    let f = |v: Option<f64>, scale: f64, digits: usize| {
        v.map_or("—".into(), |x| format!("{:.*}", digits, x * scale))
    };
    let rows = biases
        .iter()
        .map(|b| {
            vec![
                format!("{}", b.bias_t),
                f(b.health_mean("gap_before_m"), 1e6, 2),
                f(b.health_mean("gap_after_m"), 1e6, 2),
                f(b.health_mean("beads_displaced"), 1.0, 0),
                f(b.health_mean("washed_out"), 1.0, 0),
                format!(
                    "{} → {}",
                    f(b.health_mean("chains_before"), 1.0, 0),
                    f(b.health_mean("chains_after"), 1.0, 0)
                ),
                f(b.health_mean("front_shift_m"), 1e6, 1),
                f(b.health_mean("back_shift_m"), 1e6, 1),
            ]
        })
        .collect();
    Table {
        caption: "The array while the cells passed (means over seeds; from the first arrival to the end): the mean gap before and after, beads moved more than 2 µm by cells, beads washed out, chains before and after, the shift of the array's front and back (µm, + downstream)".into(),
        header: ["bias (T)", "gap before (µm)", "gap after (µm)", "beads moved > 2 µm", "washed out", "chains", "front shift (µm)", "back shift (µm)"]
            .map(String::from)
            .to_vec(),
        rows,
    }
}

/// The sentence on which bias separates the tumour cells (types `ctc…`) from the blood cells
/// best: the largest difference of their pooled capture fractions, and whether the two
/// intervals there are apart.
fn separation_sentence(biases: &[AtBias]) -> String {
    let scored: Vec<(f64, Capture, Capture)> = biases
        .iter()
        .map(|b| (b.bias_t, b.pooled(is_tumour), b.pooled(|k| !is_tumour(k))))
        .filter(|(_, t, o)| t.n > 0 && o.n > 0)
        .collect();
    let frac = |c: &Capture| c.captured as f64 / c.n as f64;
    let Some((bias, t, o)) = scored
        .iter()
        .max_by(|a, b| (frac(&a.1) - frac(&a.2)).total_cmp(&(frac(&b.1) - frac(&b.2))))
    else {
        return "No bias had both tumour cells and blood cells arrive: nothing to compare.".into();
    };
    let ([tl, th], [ol, oh]) = (
        wilson_interval(t.captured, t.n),
        wilson_interval(o.captured, o.n),
    );
    let sure = if tl > oh {
        "the two intervals are apart, so the separation is real at this number of cells".to_string()
    } else {
        format!(
            "the intervals overlap ({tl:.2}–{th:.2} against {ol:.2}–{oh:.2}): more cells are needed to tell the biases apart"
        )
    };
    format!(
        "The bias that separates best is {bias} T: {} of {} tumour cells captured against {} of {} blood cells; {sure}.",
        t.captured, t.n, o.captured, o.n
    )
}

/// The paper's idea: the bias switches between affinity capture and size capture.
fn switching_claim(biases: &[AtBias]) -> Claim {
    let with = |b: &AtBias| b.pooled(|k| is_tumour(k) && !k.contains("no-antigen"));
    let without = |b: &AtBias| b.pooled(|k| is_tumour(k) && k.contains("no-antigen"));
    let words: Vec<String> = biases
        .iter()
        .map(|b| {
            let (w, o) = (with(b), without(b));
            format!(
                "{} T: with antigen {}, without {}",
                b.bias_t,
                fraction_text(w.captured, w.n),
                fraction_text(o.captured, o.n)
            )
        })
        .collect();
    Claim {
        claim: "The bias switches the chip between affinity capture (antibody-coated beads touching the cells) and size capture (gaps smaller than the cell)".into(),
        paper: "stated, not simulated".into(),
        magbeads: format!("tumour cells captured: {}", words.join("; ")),
        verdict: Verdict::NotChecked,
        why: "The paper gives no number to compare; size capture shows as tumour cells without antigen caught, affinity capture as the difference that the antigen makes at the same bias.".into(),
    }
}

/// Cells through the array at each bias: fates by type, the array's health, the paths.
pub fn filter(r: &Runner, file: &Path) -> anyhow::Result<Section> {
    let dir = r.sweep(file, "filter")?;
    let (doc, rows) = sweep_rows(&dir)?;
    let biases: Vec<AtBias> = axis_values(&doc, 0)
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let runs: Vec<&SweepRow> = rows.iter().filter(|r| r.coords == [k]).collect();
            AtBias::read(*b, &runs)
        })
        .collect();
    // The pictures that were drawn: none where no cell arrived.
    let mut figures = Vec::new();
    if dir.join("sweep_capture_axis0.png").exists() {
        figures.push(figure(
            "filter/sweep_capture_axis0.png",
            "Capture fraction by cell type against the bias (and against the mean gap), pooled over seeds, with Wilson 95 % intervals.",
        ));
    }
    for b in &biases {
        let Some(first) = b.first.as_ref().filter(|f| f.join("filter.png").exists()) else {
            continue;
        };
        let rel = first
            .strip_prefix(&r.root)
            .unwrap_or(first)
            .join("filter.png");
        figures.push(figure(
            &rel.display().to_string(),
            &format!("{} T: top view of the array and each cell's path, coloured by its fate (first seed).", b.bias_t),
        ));
    }
    Ok(Section {
        title: "Filter (beyond the paper)".into(),
        text: format!(
            "`magbeads sweep {}`: the array forms at 0 T once per seed, then at each bias ({:?} T) the gaps settle before cells arrive at the array's front as a Poisson stream from the seed; a cell is captured when its centre stays slower than 1 % of the flow for `capture_hold_s` or a bond holds it at the end, passed when its centre crosses the outflow plane behind the array. {} seed(s). {}",
            file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
            biases.iter().map(|b| b.bias_t).collect::<Vec<_>>(),
            doc["seeds"].as_u64().unwrap_or(1),
            separation_sentence(&biases)
        ),
        figures,
        tables: vec![fates_table(&biases), health_table(&biases)],
        claims: vec![switching_claim(&biases)],
        wall_s: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(bias_t: f64, kinds: &[(&str, usize, usize, usize)]) -> AtBias {
        let cells = kinds
            .iter()
            .map(|&(k, n, captured, passed)| {
                let c = Capture {
                    n,
                    captured,
                    passed,
                };
                (k.to_string(), c)
            })
            .collect();
        AtBias {
            bias_t,
            cells,
            health: Vec::new(),
            first: None,
        }
    }

    #[test]
    fn the_best_separating_bias_is_named_and_its_certainty_judged_by_the_intervals() {
        let biases = [
            at(0.0, &[("ctc", 20, 2, 18), ("rbc", 40, 0, 40)]),
            at(
                1.0,
                &[
                    ("ctc", 20, 18, 2),
                    ("ctc-no-antigen", 20, 16, 4),
                    ("rbc", 40, 1, 39),
                ],
            ),
        ];
        let s = separation_sentence(&biases);
        assert!(
            s.contains("is 1 T: 34 of 40 tumour cells captured against 1 of 40"),
            "{s}"
        );
        assert!(s.contains("apart"), "{s}");
        let few = [at(0.5, &[("ctc", 3, 2, 1), ("rbc", 3, 1, 2)])];
        assert!(separation_sentence(&few).contains("overlap"));
        let claim = switching_claim(&biases);
        assert!(
            claim.magbeads.contains("1 T: with antigen 18/20"),
            "{}",
            claim.magbeads
        );
        assert!(
            claim.magbeads.contains("without 16/20"),
            "{}",
            claim.magbeads
        );
    }

    #[test]
    fn the_fates_table_has_a_row_per_type_and_bias() {
        let biases = [at(0.0, &[("ctc", 4, 1, 2)]), at(1.0, &[("rbc", 2, 0, 2)])];
        let t = fates_table(&biases);
        assert_eq!(t.rows.len(), 4);
        assert_eq!(t.rows[0][..3], ["ctc", "0", "4"].map(String::from));
        assert_eq!(t.rows[0][5], "1", "one ctc still in the array");
        assert_eq!(t.rows[1][3], "—", "no ctc arrived at 1 T");
    }
}
