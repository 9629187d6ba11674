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

/// The corner of the plot area with the fewest data points within a third of the axes of
/// it, where the legend then covers the least.
fn emptiest_corner(
    panel: &Panel,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0),
        (SeriesLabelPosition::UpperRight, 1.0, 1.0),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
        (SeriesLabelPosition::LowerRight, 1.0, 0.0),
    ];
    let near = |cx: f64, cy: f64| {
        panel
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|(x, y)| {
                let u = (x - x0) / (x1 - x0).max(1e-300);
                let v = (y - y0) / (y1 - y0).max(1e-300);
                (u - cx).abs() < 0.45 && (v - cy).abs() < 0.4
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|(_, cx, cy)| near(*cx, *cy))
        .map_or(SeriesLabelPosition::UpperLeft, |c| c.0)
}

/// Draws `panels` side by side into a PNG of `width` × `height` pixels at `path`.
pub fn draw_panels(path: &Path, panels: &[Panel], width: u32, height: u32) -> anyhow::Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (panel, area) in panels.iter().zip(areas.iter()) {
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
        let (mut colours, mut references) = (0, 0);
        for s in &panel.series {
            // (colour, stroke width, dash length and gap in pixels; 0 = solid)
            let (c, width, dash) = match s.style {
                Style::Palette => {
                    colours += 1;
                    (colour(colours - 1), 2, (0, 0))
                }
                Style::Reference => {
                    references += 1;
                    let dash = [(0, 0), (10, 6), (2, 5)][(references - 1) % 3];
                    (BLACK, 2, dash)
                }
                Style::Band => (RGBColor(140, 140, 140), 1, (6, 4)),
                Style::Colour(k) => (colour(k), 2, (0, 0)),
            };
            let style = c.stroke_width(width);
            let series = if dash.0 == 0 {
                chart.draw_series(LineSeries::new(s.points.iter().copied(), style))
            } else {
                chart.draw_series(DashedLineSeries::new(
                    s.points.iter().copied(),
                    dash.0,
                    dash.1,
                    style,
                ))
            };
            let drawn = series.map_err(|e| anyhow!("{e}"))?;
            // A curve without a label (the second edge of a band) has no legend entry.
            if !s.label.is_empty() {
                drawn.label(&s.label).legend(move |(x, y)| {
                    let tick = if dash.0 == 0 { 20 } else { dash.0.max(3) };
                    PathElement::new(vec![(x, y), (x + tick, y)], style)
                });
            }
            chart
                .draw_series(
                    s.points
                        .iter()
                        .zip(&s.error_bars)
                        .map(|(&(x, y), &e)| ErrorBar::new_vertical(x, y - e, y, y + e, style, 8)),
                )
                .map_err(|e| anyhow!("{e}"))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(emptiest_corner(panel, ((x0, x1), (y0, y1))))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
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
