//! Numbers as a person writes them: grid values and sums of steps without the last bits of
//! floating-point noise.

/// `x` rounded to 12 significant digits (0.1·3 = 0.30000000000000004 → 0.3, a sum of time
/// steps 0.013900000000000003 → 0.0139); zero without its sign, non-finite values unchanged.
/// Twelve digits keep every value a person types and drop the noise of a few roundings.
pub fn tidy(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x + 0.0;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The grid `start + k·step` for k = 0..=n, each value tidied.
pub fn grid(start: f64, step: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| tidy(start + k as f64 * step)).collect()
}

/// TOML text with its very small and very large floats (below 1e-3, from 1e7 in magnitude) in
/// the scientific form a person writes (`0.0000000000001` → `1e-13`, the shortest form that
/// reads back to the same number); strings, keys and other numbers unchanged.
pub fn scientific_floats(toml_text: &str) -> String {
    let mut out = String::with_capacity(toml_text.len());
    let mut token = String::new();
    let (mut quote, mut prev) = (None::<char>, ' ');
    let flush = |token: &mut String, out: &mut String, next: char| {
        let boundary = |c: char| " \t\n[],={}".contains(c);
        let rewritten = token
            .contains('.')
            .then(|| token.parse::<f64>().ok())
            .flatten()
            .filter(|v| v.is_finite() && *v != 0.0 && !(1e-3..1e7).contains(&v.abs()));
        match rewritten {
            Some(v) if boundary(next) => out.push_str(&format!("{v:e}")),
            _ => out.push_str(token),
        }
        token.clear();
    };
    for c in toml_text.chars() {
        match quote {
            Some(q) => {
                out.push(c);
                if c == q && (q == '\'' || prev != '\\') {
                    quote = None;
                }
            }
            None if "0123456789.-+eE".contains(c)
                && (!token.is_empty() || " \t[,=".contains(prev)) =>
            {
                token.push(c)
            }
            None => {
                flush(&mut token, &mut out, c);
                if c == '"' || c == '\'' {
                    quote = Some(c);
                }
                out.push(c);
            }
        }
        prev = c;
    }
    flush(&mut token, &mut out, '\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_and_large_floats_read_in_scientific_form_and_back_exactly() {
        let text = "dt_min_s = 0.0000000000001\nbox = [-0.00005, 0.00005]\nk1_N_per_m = 0.0026\nname = \"0.0000001\"\nbig = 20120101.0\nx = 1.5\nn = 7\n";
        let got = scientific_floats(text);
        assert_eq!(
            got,
            "dt_min_s = 1e-13\nbox = [-5e-5, 5e-5]\nk1_N_per_m = 0.0026\nname = \"0.0000001\"\nbig = 2.0120101e7\nx = 1.5\nn = 7\n"
        );
        let a: toml::Value = toml::from_str(text).unwrap();
        let b: toml::Value = toml::from_str(&got).unwrap();
        assert_eq!(a, b, "the same numbers");
    }

    #[test]
    fn tidy_drops_the_noise_and_keeps_what_a_person_typed() {
        assert_eq!(tidy(0.013900000000000003), 0.0139);
        assert_eq!(tidy(3.0 * 0.1), 0.3);
        assert_eq!(tidy(3.0 * 0.05), 0.15);
        assert_eq!(tidy(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tidy(1.0 / 3.0), 0.333333333333);
        assert_eq!(tidy(1.23456789012e-11), 1.23456789012e-11);
        assert!(tidy(f64::NAN).is_nan());
        assert_eq!(grid(0.0, 0.1, 10)[3], 0.3);
        assert_eq!(grid(0.0, 20e-12, 10)[7], 1.4e-10);
    }
}
