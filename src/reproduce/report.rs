//! The report of `magbeads reproduce`: sections of figures, tables and claims (the paper's
//! against magbeads'), written as a self-contained `index.html` (images as data URIs) and a
//! `report.md` beside the pictures.

use crate::output::OutDir;
use base64::Engine as _;
use std::fmt::Write as _;
use std::path::Path;

/// Whether magbeads' number agrees with the paper's claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the stated tolerance.
    Agree,
    /// Outside it.
    Disagree,
    /// Not computed (the study is missing or failed).
    NotChecked,
}

impl Verdict {
    /// The word in the tables.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Agree => "agree",
            Verdict::Disagree => "disagree",
            Verdict::NotChecked => "not checked",
        }
    }
}

/// One claim of the paper beside magbeads' number.
pub struct Claim {
    /// What the paper says.
    pub claim: String,
    /// The paper's number.
    pub paper: String,
    /// magbeads' number.
    pub magbeads: String,
    /// Agree or not, by the tolerance in `why`.
    pub verdict: Verdict,
    /// The tolerance, and where they disagree, why.
    pub why: String,
}

/// A picture in the report folder.
pub struct Figure {
    /// Path relative to the report folder.
    pub file: String,
    /// Caption (what is shown, axes, units).
    pub caption: String,
}

/// A table of numbers.
pub struct Table {
    /// Caption.
    pub caption: String,
    /// Column names (with units).
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// One study of the report.
pub struct Section {
    /// Title.
    pub title: String,
    /// What was run, in a few sentences.
    pub text: String,
    /// Pictures.
    pub figures: Vec<Figure>,
    /// Tables of numbers.
    pub tables: Vec<Table>,
    /// The paper's claims against magbeads.
    pub claims: Vec<Claim>,
    /// Wall time of the study, s.
    pub wall_s: f64,
}

/// The report's header facts.
pub struct Header {
    /// `full`, `quick` or `smoke`.
    pub level: String,
    /// SHA-256 of the resolved built-in scenario.
    pub scenario_hash: String,
    /// Cores of the machine.
    pub cores: usize,
    /// Wall time of the whole report, s.
    pub wall_s: f64,
    /// Whether this run continued a stopped one (studies finished before count no time).
    pub resumed: bool,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Escaped text with `code` spans as `<code>` elements.
fn text_html(s: &str) -> String {
    esc(s)
        .split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                format!("<code>{part}</code>")
            } else {
                part.to_string()
            }
        })
        .collect()
}

fn anchor(title: &str) -> String {
    title
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect()
}

/// Writes `index.html` and `report.md` of `sections` into `out`.
pub fn write(
    out: &OutDir,
    root: &Path,
    header: &Header,
    sections: &[Section],
) -> anyhow::Result<()> {
    out.write("index.html", html(root, header, sections)?.as_bytes())?;
    out.write("report.md", markdown(header, sections).as_bytes())?;
    Ok(())
}

fn header_rows(h: &Header, sections: &[Section]) -> Vec<(String, String)> {
    let mut rows = vec![
        (
            "magbeads version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("report level".into(), h.level.clone()),
        (
            "scenario (built-in default) SHA-256".into(),
            h.scenario_hash.clone(),
        ),
        ("cores".into(), h.cores.to_string()),
    ];
    let what = if h.resumed {
        "wall time over the report's sessions (resumed: each study's time when it ran)"
    } else {
        "wall time"
    };
    rows.push((format!("{what}, all studies"), format!("{:.0} s", h.wall_s)));
    for s in sections {
        rows.push((format!("{what}: {}", s.title), format!("{:.0} s", s.wall_s)));
    }
    rows
}

fn html(root: &Path, h: &Header, sections: &[Section]) -> anyhow::Result<String> {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>magbeads: the paper's studies reproduced</title>\n<style>\nbody{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\ntable{border-collapse:collapse;margin:0.8em 0}td,th{border:1px solid #bbb;padding:4px 8px;text-align:left;vertical-align:top}\nth{background:#eee}.agree{background:#dfd}.disagree{background:#fdd}.not-checked{background:#eee}\nfigure{margin:1em 0}figure img{max-width:100%;border:1px solid #ccc}figcaption{font-size:0.9em;color:#444}\n</style></head><body>\n");
    s.push_str("<h1>magbeads: the paper's studies reproduced</h1>\n<p>Gusenbauer et al., <i>Self-organizing magnetic beads for biomedical applications</i> (JMMM 2012), against magbeads on the canonical chip. Every number below was computed by this run of <code>magbeads reproduce</code>; the run folders beside this file open in ParaView.</p>\n<table>\n");
    for (k, v) in header_rows(h, sections) {
        let _ = writeln!(s, "<tr><th>{}</th><td>{}</td></tr>", esc(&k), esc(&v));
    }
    s.push_str("</table>\n<h2>Contents</h2>\n<ul>\n");
    for sec in sections {
        let _ = writeln!(
            s,
            "<li><a href=\"#{}\">{}</a></li>",
            anchor(&sec.title),
            esc(&sec.title)
        );
    }
    s.push_str("</ul>\n");
    for sec in sections {
        let _ = writeln!(
            s,
            "<section id=\"{}\">\n<h2>{}</h2>\n<p>{}</p>",
            anchor(&sec.title),
            esc(&sec.title),
            text_html(&sec.text)
        );
        if !sec.claims.is_empty() {
            s.push_str("<table class=\"claims\">\n<tr><th>the paper's claim</th><th>paper</th><th>magbeads</th><th>verdict</th><th>tolerance; why they differ</th></tr>\n");
            for c in &sec.claims {
                let _ = writeln!(
                    s,
                    "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    c.verdict.word().replace(' ', "-"),
                    esc(&c.claim),
                    esc(&c.paper),
                    esc(&c.magbeads),
                    c.verdict.word(),
                    esc(&c.why)
                );
            }
            s.push_str("</table>\n");
        }
        for f in &sec.figures {
            let bytes = std::fs::read(root.join(&f.file))
                .map_err(|e| anyhow::anyhow!("cannot read the figure {}: {e}", f.file))?;
            let data = base64::engine::general_purpose::STANDARD.encode(bytes);
            let _ = writeln!(
                s,
                "<figure><img alt=\"{}\" src=\"data:image/png;base64,{data}\"><figcaption>{} <code>{}</code></figcaption></figure>",
                esc(&f.caption),
                esc(&f.caption),
                esc(&f.file)
            );
        }
        for t in &sec.tables {
            let _ = writeln!(s, "<table><caption>{}</caption>\n<tr>", esc(&t.caption));
            for c in &t.header {
                let _ = write!(s, "<th>{}</th>", esc(c));
            }
            s.push_str("</tr>\n");
            for r in &t.rows {
                s.push_str("<tr>");
                for c in r {
                    let _ = write!(s, "<td>{}</td>", esc(c));
                }
                s.push_str("</tr>\n");
            }
            s.push_str("</table>\n");
        }
        s.push_str("</section>\n");
    }
    s.push_str("</body></html>\n");
    Ok(s)
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn markdown(h: &Header, sections: &[Section]) -> String {
    let mut s = String::from("# magbeads: the paper's studies reproduced\n\n| | |\n|---|---|\n");
    for (k, v) in header_rows(h, sections) {
        let _ = writeln!(s, "| {} | {} |", md_cell(&k), md_cell(&v));
    }
    for sec in sections {
        let _ = write!(s, "\n## {}\n\n{}\n\n", sec.title, sec.text);
        if !sec.claims.is_empty() {
            s.push_str("| the paper's claim | paper | magbeads | verdict | tolerance; why they differ |\n|---|---|---|---|---|\n");
            for c in &sec.claims {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} |",
                    md_cell(&c.claim),
                    md_cell(&c.paper),
                    md_cell(&c.magbeads),
                    c.verdict.word(),
                    md_cell(&c.why)
                );
            }
            s.push('\n');
        }
        for f in &sec.figures {
            let _ = writeln!(
                s,
                "![{}]({})\n\n*{}*\n",
                md_cell(&f.caption),
                f.file,
                f.caption
            );
        }
        for t in &sec.tables {
            let _ = writeln!(s, "{}\n", t.caption);
            let _ = writeln!(
                s,
                "| {} |",
                t.header
                    .iter()
                    .map(|c| md_cell(c))
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
            let _ = writeln!(s, "|{}", "---|".repeat(t.header.len()));
            for r in &t.rows {
                let _ = writeln!(
                    s,
                    "| {} |",
                    r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")
                );
            }
            s.push('\n');
        }
    }
    s
}
