//! PNG line charts with plotters; text is rendered with a bundled DejaVu font (no system fonts).

use anyhow::anyhow;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// One curve of a panel.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y) in the panel's units.
    pub points: Vec<(f64, f64)>,
    /// How the curve is drawn.
    pub style: Style,
    /// Half-heights of vertical error bars at the points (empty: none).
    pub error_bars: Vec<f64>,
}

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// The next colour of the panel's palette, solid.
    Palette,
    /// A reference (data, a threshold): black, solid for the panel's first reference, dashed
    /// for the second, dotted for the third, so that no two look alike.
    Reference,
    /// The edge of a data band: thin, grey, dashed.
    Band,
    /// Colour `k` of the palette, solid, whatever came before (curves that share a meaning).
    Colour(usize),
    /// The edge of a band about the curve of colour `k`: thin, dashed, in that colour.
    ColourBand(usize),
}

/// Dark colours that read on white, told apart by people with the common colour-vision
/// deficiencies as far as ten colours allow (blue, vermilion, green, purple, orange, brown,
/// pink, teal, olive, grey).
const COLOURS: [RGBColor; 10] = [
    RGBColor(0, 90, 181),
    RGBColor(213, 94, 0),
    RGBColor(0, 140, 70),
    RGBColor(120, 60, 160),
    RGBColor(230, 140, 0),
    RGBColor(130, 80, 40),
    RGBColor(204, 60, 150),
    RGBColor(0, 130, 140),
    RGBColor(120, 120, 0),
    RGBColor(90, 90, 90),
];

/// Colour `k` of [`COLOURS`] (cycling).
fn colour(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

/// One chart.
pub struct Panel {
    /// Caption.
    pub title: String,
    /// x axis label with unit.
    pub x_label: String,
    /// y axis label with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("bundled DejaVu font is valid"));
    });
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = panel.series.iter().flat_map(|s| {
        s.points.iter().enumerate().flat_map(|(i, &(x, y))| {
            let e = s.error_bars.get(i).copied().unwrap_or(0.0);
            [(x, y - e), (x, y + e)]
        })
    });
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.5 * a.abs().max(1.0)
        };
        (a - d, b + d)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// How one curve looks: colour, stroke width in pixels, dash length and gap in pixels
/// (0: solid).
#[derive(Clone, Copy)]
struct Look {
    colour: RGBColor,
    width: u32,
    dash: (u32, u32),
}

impl Look {
    fn style(self) -> ShapeStyle {
        self.colour.stroke_width(self.width)
    }
}

/// The looks of a panel's curves in order: palette colours count up, references cycle
/// through solid, dashed and dotted black.
fn looks(panel: &Panel) -> Vec<Look> {
    let (mut colours, mut references) = (0, 0);
    let look = |colour, width, dash| Look {
        colour,
        width,
        dash,
    };
    panel
        .series
        .iter()
        .map(|s| match s.style {
            Style::Palette => {
                colours += 1;
                look(colour(colours - 1), 2, (0, 0))
            }
            Style::Reference => {
                references += 1;
                look(BLACK, 2, [(0, 0), (10, 6), (2, 5)][(references - 1) % 3])
            }
            Style::Band => look(RGBColor(140, 140, 140), 1, (6, 4)),
            Style::Colour(k) => look(colour(k), 2, (0, 0)),
            Style::ColourBand(k) => look(colour(k), 1, (6, 4)),
        })
        .collect()
}

/// Legend text size in pixels.
const LEGEND_FONT: u32 = 13;
/// Height of one legend row in pixels.
const LEGEND_ROW: u32 = 18;
/// Width of a legend entry's line sample and the gaps around it, in pixels.
const LEGEND_SAMPLE: u32 = 44;

/// The legend's entries (label, look) laid out in rows that fit `width` pixels: each row
/// holds the entries and the x offset of each in pixels.
fn legend_rows<'a>(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    entries: &[(&'a str, Look)],
    width: u32,
) -> Vec<Vec<(&'a str, Look, u32)>> {
    let font = ("sans-serif", LEGEND_FONT).into_text_style(area);
    let mut rows: Vec<Vec<(&str, Look, u32)>> = vec![Vec::new()];
    let mut x = 70;
    for &(label, look) in entries {
        let text = area.estimate_text_size(label, &font).map_or(0, |(w, _)| w);
        let need = LEGEND_SAMPLE + text + 16;
        if x + need > width && !rows.last().is_some_and(Vec::is_empty) {
            rows.push(Vec::new());
            x = 70;
        }
        if let Some(row) = rows.last_mut() {
            row.push((label, look, x));
        }
        x += need;
    }
    rows.retain(|r| !r.is_empty());
    rows
}

/// Draws the legend rows into `area` (a strip below the chart, outside the plotting area).
fn draw_legend(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    rows: &[Vec<(&str, Look, u32)>],
) -> anyhow::Result<()> {
    let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
    for (r, row) in rows.iter().enumerate() {
        let y = (r as u32 * LEGEND_ROW + LEGEND_ROW / 2) as i32;
        for &(label, look, x) in row {
            let (x0, x1) = (x as i32 + 4, (x + LEGEND_SAMPLE) as i32 - 12);
            let (on, off) = match look.dash {
                (0, _) => (x1 - x0, 0),
                (on, off) => (on as i32, off as i32),
            };
            for a in (x0..x1).step_by((on + off).max(1) as usize) {
                area.draw(&PathElement::new(
                    vec![(a, y), ((a + on).min(x1), y)],
                    look.style(),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            }
            area.draw_text(label, &font, ((x + LEGEND_SAMPLE) as i32 - 6, y - 7))
                .map_err(|e| anyhow!("{e}"))?;
        }
    }
    Ok(())
}

/// Draws `panels` side by side into a PNG of `width` × `height` pixels at `path`, each with
/// its legend in a strip below its axes.
pub fn draw_panels(path: &Path, panels: &[Panel], width: u32, height: u32) -> anyhow::Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let looks = looks(panel);
        let entries: Vec<(&str, Look)> = panel
            .series
            .iter()
            .zip(&looks)
            .filter(|(s, _)| !s.label.is_empty())
            .map(|(s, &l)| (s.label.as_str(), l))
            .collect();
        let (w, h) = area.dim_in_pixel();
        let rows = legend_rows(area, &entries, w);
        let strip = (rows.len() as u32 * LEGEND_ROW + 6).min(h / 2);
        let (chart_area, legend_area) = area.split_vertically(h - strip);
        draw_chart(&chart_area, panel, &looks)?;
        draw_legend(&legend_area, &rows)?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Draws one panel's axes and curves (with their error bars) into `area`.
fn draw_chart(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    panel: &Panel,
    looks: &[Look],
) -> anyhow::Result<()> {
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| anyhow!("{e}"))?;
    // Few enough x ticks that long labels (0.0014) do not run into each other.
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_labels(6)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    for (s, look) in panel.series.iter().zip(looks) {
        let style = look.style();
        let points = s.points.iter().copied();
        if look.dash.0 == 0 {
            chart.draw_series(LineSeries::new(points, style))
        } else {
            chart.draw_series(DashedLineSeries::new(
                points,
                look.dash.0,
                look.dash.1,
                style,
            ))
        }
        .map_err(|e| anyhow!("{e}"))?;
        chart
            .draw_series(
                s.points
                    .iter()
                    .zip(&s.error_bars)
                    .map(|(&(x, y), &e)| ErrorBar::new_vertical(x, y - e, y, y + e, style, 8)),
            )
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// A scatter view of beads: points (x, y) in the view's units with a colour index each
/// (negative: grey), drawn as discs of `radius` (view units) in the given ranges.
pub struct Scatter {
    /// Caption.
    pub title: String,
    /// Horizontal axis label with unit.
    pub x_label: String,
    /// Vertical axis label with unit.
    pub y_label: String,
    /// Horizontal range.
    pub x_range: (f64, f64),
    /// Vertical range.
    pub y_range: (f64, f64),
    /// Points and colour indices.
    pub points: Vec<(f64, f64, i64)>,
}

/// Draws a scatter view into a PNG of `width` × `height` pixels.
pub fn draw_scatter(path: &Path, view: &Scatter, width: u32, height: u32) -> anyhow::Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&view.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(
            view.x_range.0..view.x_range.1,
            view.y_range.0..view.y_range.1,
        )
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc(&view.x_label)
        .y_desc(&view.y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    let px = (height as f64 / 150.0).clamp(2.0, 6.0) as i32;
    chart
        .draw_series(view.points.iter().map(|&(x, y, c)| {
            let fill = if c < 0 {
                RGBColor(170, 170, 170)
            } else {
                colour(c as usize)
            };
            Circle::new((x, y), px, fill.filled())
        }))
        .map_err(|e| anyhow!("{e}"))?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Top (x-y) and side (y-z) views of beads at `pos` (m) coloured by `colour` (chain index,
/// negative: none) in `channel`, titled `title`, and the picture width in pixels that keeps the
/// aspect (the views span the beads along y with 10 µm to spare).
pub fn bead_views(
    pos: &[[f64; 3]],
    colour: &[i64],
    channel: &magbeads_core::scenario::Channel,
    title: &str,
) -> (Scatter, Scatter, u32) {
    // Across the channel in µm, with a bead radius to spare so that beads at the walls show
    // whole; along it in mm.
    let (w, h) = (0.5 * channel.width_m * 1e6, 0.5 * channel.height_m * 1e6);
    let (y0, y1) = pos
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[1] * 1e3), b.max(p[1] * 1e3))
        });
    let (y0, y1) = if y0.is_finite() {
        (y0 - 0.01, y1 + 0.01)
    } else {
        (-0.05, 0.05)
    };
    let view = |name: &str, y_label: &str, y_range: (f64, f64), k: usize| Scatter {
        title: format!("{name}, {title}"),
        x_label: "y along the channel (mm); colour: one per chain, grey: beads in no chain".into(),
        y_label: y_label.into(),
        x_range: (y0, y1),
        y_range,
        points: pos
            .iter()
            .zip(colour)
            .map(|(p, c)| (p[1] * 1e3, p[k] * 1e6, *c))
            .collect(),
    };
    let top = view("top view (x-y)", "x across (µm)", (-w - 1.5, w + 1.5), 0);
    let side = view("side view (y-z)", "z height (µm)", (-h - 1.5, h + 1.5), 2);
    let width = (1e3 * (y1 - y0) / (2.0 * w) * 300.0).clamp(700.0, 2400.0) as u32;
    (top, side, width)
}
