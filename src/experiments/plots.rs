//! Figures drawn with `plotters` (SVG backend only; text is written as SVG `<text>` elements, so
//! no font files are needed): a grid of 2-D panels with line series and a legend, or one 3-D
//! path view.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Colours of successive series (colour-blind safe, Okabe–Ito).
pub const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442",
];

/// A line series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (none if empty).
    pub name: String,
    /// Stroke colour (`#rrggbb`).
    pub color: String,
    /// Dashed (references, truth lines).
    pub dashed: bool,
    /// Points `(x, y)`; non-finite points break the line.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A solid series.
    pub fn line(name: impl Into<String>, color: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            color: color.into(),
            dashed: false,
            points,
        }
    }

    /// A dashed series.
    pub fn dashed(name: impl Into<String>, color: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            dashed: true,
            ..Self::line(name, color, points)
        }
    }
}

/// One panel.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Series, drawn in order.
    pub series: Vec<Series>,
    /// Same scale on both axes (paths).
    pub equal_aspect: bool,
}

/// A 3-D line series (NED points are given as they are; the view draws depth downwards).
#[derive(Debug, Clone)]
pub struct Series3 {
    /// Legend entry.
    pub name: String,
    /// Stroke colour (`#rrggbb`).
    pub color: String,
    /// Dashed (the reference).
    pub dashed: bool,
    /// NED points `(x north, y east, z down)`.
    pub points: Vec<[f64; 3]>,
}

/// What a figure shows.
#[derive(Debug, Clone)]
pub enum Content {
    /// Panels on a grid of `cols` columns, row by row.
    Grid {
        /// The panels.
        panels: Vec<Panel>,
        /// Columns of the grid.
        cols: usize,
    },
    /// One 3-D view of paths: north, east and height (−z) axes.
    Path3d(Vec<Series3>),
}

/// A figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title at the top.
    pub title: String,
    /// The panels or the 3-D view.
    pub content: Content,
    /// Size of one panel (px; the whole view for a 3-D figure).
    pub panel_size: (u32, u32),
}

const TITLE_H: u32 = 34;

fn rgb(hex: &str) -> RGBColor {
    let v = u32::from_str_radix(hex.trim_start_matches('#'), 16).unwrap_or(0);
    RGBColor((v >> 16) as u8, (v >> 8) as u8, v as u8)
}

/// `[lo, hi]` of the finite values, widened a little (and made non-empty).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo <= hi) {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// The finite runs of `points` (a non-finite point breaks the line).
fn pieces<P: Copy>(points: &[P], finite: impl Fn(&P) -> bool) -> Vec<Vec<P>> {
    let mut out = vec![Vec::new()];
    for p in points {
        if finite(p) {
            if let Some(last) = out.last_mut() {
                last.push(*p);
            }
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|l| !l.is_empty());
    out
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

impl Figure {
    /// A grid figure.
    pub fn grid(title: impl Into<String>, cols: usize, panels: Vec<Panel>) -> Self {
        Self {
            title: title.into(),
            content: Content::Grid {
                panels,
                cols: cols.max(1),
            },
            panel_size: (420, 260),
        }
    }

    /// The figure as an SVG document.
    pub fn render(&self) -> String {
        let (w, h) = self.size();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            if let Err(e) = self.draw(&root) {
                // Plotting errors are bugs of the figure's data (e.g. an empty range): keep the
                // document valid and say what went wrong in it.
                let _ = root.draw(&Text::new(
                    format!("figure error: {e}"),
                    (10, 10),
                    ("sans-serif", 14),
                ));
            }
            let _ = root.present();
        }
        out
    }

    fn size(&self) -> (u32, u32) {
        let (pw, ph) = self.panel_size;
        match &self.content {
            Content::Grid { panels, cols } => {
                let rows = panels.len().div_ceil(*cols).max(1) as u32;
                let cols = (*cols).min(panels.len().max(1)) as u32;
                (pw * cols, ph * rows + TITLE_H)
            }
            Content::Path3d(_) => (pw, ph + TITLE_H),
        }
    }

    fn draw(&self, root: &DrawingArea<SVGBackend, Shift>) -> DrawResult {
        root.fill(&WHITE)?;
        let body = root.titled(&self.title, ("sans-serif", 20))?;
        match &self.content {
            Content::Grid { panels, cols } => {
                let rows = panels.len().div_ceil(*cols).max(1);
                let areas = body.split_evenly((rows, (*cols).min(panels.len().max(1))));
                for (i, (panel, area)) in panels.iter().zip(areas.iter()).enumerate() {
                    draw_panel(panel, area, i == 0)?;
                }
            }
            Content::Path3d(series) => draw_path3d(series, &body)?,
        }
        Ok(())
    }
}

fn draw_panel(panel: &Panel, area: &DrawingArea<SVGBackend, Shift>, legend: bool) -> DrawResult {
    let all = || panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1) = range(all().map(|p| p.0));
    let (mut y0, mut y1) = range(all().map(|p| p.1));
    if panel.equal_aspect {
        // Same metres per pixel on both axes, centred.
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (
            w.saturating_sub(70).max(1) as f64,
            h.saturating_sub(60).max(1) as f64,
        );
        let scale = ((x1 - x0) / w).max((y1 - y0) / h);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * scale * w, cx + 0.5 * scale * w);
        (y0, y1) = (cy - 0.5 * scale * h, cy + 0.5 * scale * h);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(52)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.12))
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .x_labels(6)
        .y_labels(6)
        .draw()?;
    for s in &panel.series {
        let color = rgb(&s.color);
        let style = ShapeStyle::from(&color).stroke_width(if s.dashed { 2 } else { 1 });
        let mut first = true;
        for piece in pieces(&s.points, |p| p.0.is_finite() && p.1.is_finite()) {
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(piece, 6, 4, style))?
            } else {
                chart.draw_series(LineSeries::new(piece, style))?
            };
            // A series without a name (a second outline of a kind already named) has no
            // legend entry.
            if first && legend && !s.name.is_empty() {
                drawn
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            first = false;
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

fn draw_path3d(series: &[Series3], area: &DrawingArea<SVGBackend, Shift>) -> DrawResult {
    let all = || series.iter().flat_map(|s| s.points.iter());
    // Axes: east (x of the view), height −z (y of the view, up), north (z of the view, depth).
    let (e0, e1) = range(all().map(|p| p[1]));
    let (h0, h1) = range(all().map(|p| -p[2]));
    let (n0, n1) = range(all().map(|p| p[0]));
    // Equal scales on the horizontal axes; height at least a metre so that it reads as one.
    let half = 0.5 * (e1 - e0).max(n1 - n0);
    let (ec, nc, hc) = (0.5 * (e0 + e1), 0.5 * (n0 + n1), 0.5 * (h0 + h1));
    let hh = (0.5 * (h1 - h0)).max(0.5);
    let mut chart = ChartBuilder::on(area).margin(16).build_cartesian_3d(
        ec - half..ec + half,
        hc - hh..hc + hh,
        nc - half..nc + half,
    )?;
    chart.with_projection(|mut p| {
        p.pitch = 0.45;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.06))
        .max_light_lines(3)
        .x_labels(5)
        .y_labels(6)
        .z_labels(4)
        .label_style(("sans-serif", 12))
        .draw()?;
    for s in series {
        let color = rgb(&s.color);
        let style = ShapeStyle::from(&color).stroke_width(if s.dashed { 2 } else { 1 });
        let pts = |piece: Vec<[f64; 3]>| {
            piece
                .into_iter()
                .map(|p| (p[1], -p[2], p[0]))
                .collect::<Vec<_>>()
        };
        let mut first = true;
        for piece in pieces(&s.points, |p| p.iter().all(|v| v.is_finite())) {
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts(piece), 6, 4, style))?
            } else {
                chart.draw_series(LineSeries::new(pts(piece), style))?
            };
            if first {
                drawn
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            first = false;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 12))
        .draw()?;
    // Axis names (plotters' 3-D axes carry numbers only).
    area.draw(&Text::new(
        "axes: east y (m) →, height −z (m) ↑, north x (m) into the page",
        (16, area.dim_in_pixel().1 as i32 - 20),
        ("sans-serif", 13),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_is_an_svg_with_its_text_and_lines() {
        let fig = Figure::grid(
            "title <&>",
            2,
            vec![
                Panel {
                    title: "a".into(),
                    x_label: "t (s)".into(),
                    y_label: "λ".into(),
                    series: vec![
                        Series::line("s1", PALETTE[0], vec![(0.0, 1.0), (1.0, 2.0)]),
                        Series::dashed(
                            "s2",
                            PALETTE[1],
                            vec![(0.0, 0.0), (f64::NAN, 1.0), (1.0, 1.0), (2.0, 3.0)],
                        ),
                    ],
                    ..Panel::default()
                },
                Panel {
                    title: "flat".into(),
                    series: vec![Series::line("c", PALETTE[2], vec![(0.0, 5.0), (1.0, 5.0)])],
                    ..Panel::default()
                },
            ],
        );
        let svg = fig.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("t (s)") && svg.contains("λ") && svg.contains("s2"));
        assert!(svg.contains("&lt;&amp;&gt;"), "the title is escaped");
        assert!(!svg.contains("figure error"), "{svg}");
        assert!(svg.contains("<polyline"));
        let path = Figure {
            title: "3-D".into(),
            content: Content::Path3d(vec![Series3 {
                name: "p".into(),
                color: PALETTE[0].into(),
                dashed: false,
                points: vec![[0.0, 0.0, 1.0], [1.0, 2.0, 1.5], [2.0, 0.0, 1.0]],
            }]),
            panel_size: (500, 400),
        };
        let svg = path.render();
        assert!(svg.contains("<polyline") && !svg.contains("figure error"));
    }
}
