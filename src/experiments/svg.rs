//! Figures as plain SVG (no font files or plotting dependency): a grid of panels, each with
//! axes, "nice" ticks, line series and a legend.

use std::fmt::Write as _;

/// Colours of successive series (colour-blind safe, Okabe–Ito).
pub const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442",
];

/// A line series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Stroke colour.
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
    /// Flip the y axis (NED top views: east to the right, north up needs x up).
    pub flip_y: bool,
}

/// A figure: panels on a grid of `cols` columns.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title at the top.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Columns of the grid.
    pub cols: usize,
    /// Size of one panel (px).
    pub panel_size: (f64, f64),
}

const MARGIN_L: f64 = 62.0;
const MARGIN_R: f64 = 14.0;
const MARGIN_T: f64 = 26.0;
const MARGIN_B: f64 = 40.0;
const TITLE_H: f64 = 30.0;

/// Ticks of a "nice" step covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> (f64, f64, Vec<f64>) {
    let (mut lo, mut hi) = (lo, hi);
    if !(hi > lo) {
        let c = if lo.is_finite() { lo } else { 0.0 };
        let d = if c == 0.0 { 1.0 } else { 0.1 * c.abs() };
        lo = c - d;
        hi = c + d;
    }
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let lo_t = (lo / step).floor() * step;
    let hi_t = (hi / step).ceil() * step;
    let n = ((hi_t - lo_t) / step).round() as usize;
    let ticks = (0..=n).map(|i| lo_t + i as f64 * step).collect();
    (lo_t, hi_t, ticks)
}

fn fmt_tick(v: f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { v };
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Figure {
    /// A figure of `cols` columns of 420×260 px panels.
    pub fn new(title: impl Into<String>, cols: usize) -> Self {
        Self {
            title: title.into(),
            panels: Vec::new(),
            cols: cols.max(1),
            panel_size: (420.0, 260.0),
        }
    }

    /// The SVG document.
    pub fn render(&self) -> String {
        let (pw, ph) = self.panel_size;
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        let width = pw * self.cols as f64;
        let height = TITLE_H + ph * rows as f64;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="20" text-anchor="middle" font-size="15">{}</text>"#,
            width / 2.0,
            escape(&self.title)
        );
        for (i, p) in self.panels.iter().enumerate() {
            let ox = (i % self.cols) as f64 * pw;
            let oy = TITLE_H + (i / self.cols) as f64 * ph;
            render_panel(&mut s, p, ox, oy, pw, ph);
        }
        s.push_str("</svg>\n");
        s
    }
}

fn render_panel(s: &mut String, p: &Panel, ox: f64, oy: f64, pw: f64, ph: f64) {
    let (x0, y0) = (ox + MARGIN_L, oy + MARGIN_T);
    let (w, h) = (pw - MARGIN_L - MARGIN_R, ph - MARGIN_T - MARGIN_B);
    let finite = p
        .series
        .iter()
        .flat_map(|se| se.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in finite {
        xmin = xmin.min(x);
        xmax = xmax.max(x);
        ymin = ymin.min(y);
        ymax = ymax.max(y);
    }
    if p.equal_aspect && xmax > xmin && ymax > ymin {
        // Widen the narrower range so one unit has the same length on both axes.
        let (sx, sy) = ((xmax - xmin) / w, (ymax - ymin) / h);
        if sx > sy {
            let c = 0.5 * (ymin + ymax);
            ymin = c - 0.5 * sx * h;
            ymax = c + 0.5 * sx * h;
        } else {
            let c = 0.5 * (xmin + xmax);
            xmin = c - 0.5 * sy * w;
            xmax = c + 0.5 * sy * w;
        }
    }
    let (xlo, xhi, xt) = ticks(xmin, xmax);
    let (ylo, yhi, yt) = ticks(ymin, ymax);
    let px = |x: f64| x0 + (x - xlo) / (xhi - xlo) * w;
    let py = |y: f64| {
        let f = (y - ylo) / (yhi - ylo);
        if p.flip_y {
            y0 + f * h
        } else {
            y0 + h - f * h
        }
    };
    let _ = writeln!(
        s,
        r##"<text x="{}" y="{}" text-anchor="middle" font-size="12">{}</text>"##,
        x0 + w / 2.0,
        oy + 16.0,
        escape(&p.title)
    );
    let _ = writeln!(
        s,
        r##"<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#444"/>"##
    );
    for &t in &xt {
        let x = px(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{y0}" x2="{x:.1}" y2="{:.1}" stroke="#e4e4e4"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            y0 + h,
            y0 + h + 14.0,
            fmt_tick(t)
        );
    }
    for &t in &yt {
        let y = py(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x0}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            x0 + w,
            x0 - 4.0,
            y + 4.0,
            fmt_tick(t)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="{}" y="{}" text-anchor="middle">{}</text>"##,
        x0 + w / 2.0,
        y0 + h + 30.0,
        escape(&p.x_label)
    );
    let _ = writeln!(
        s,
        r##"<text transform="translate({},{}) rotate(-90)" text-anchor="middle">{}</text>"##,
        ox + 14.0,
        y0 + h / 2.0,
        escape(&p.y_label)
    );
    for se in &p.series {
        let dash = if se.dashed {
            r#" stroke-dasharray="5,3""#
        } else {
            ""
        };
        let mut d = String::new();
        let mut pen_down = false;
        for &(x, y) in &se.points {
            if x.is_finite() && y.is_finite() {
                let _ = write!(
                    d,
                    "{}{:.1},{:.1} ",
                    if pen_down { "L" } else { "M" },
                    px(x),
                    py(y)
                );
                pen_down = true;
            } else {
                pen_down = false;
            }
        }
        if !d.is_empty() {
            let _ = writeln!(
                s,
                r#"<path d="{}" fill="none" stroke="{}" stroke-width="1.3"{dash}/>"#,
                d.trim_end(),
                se.color
            );
        }
    }
    // Legend, top right inside the panel.
    for (i, se) in p.series.iter().enumerate() {
        let ly = y0 + 12.0 + 13.0 * i as f64;
        let lx = x0 + w - 110.0;
        let dash = if se.dashed {
            r#" stroke-dasharray="5,3""#
        } else {
            ""
        };
        let _ = writeln!(
            s,
            r##"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{}" stroke-width="2"{dash}/><text x="{}" y="{}" fill="#222">{}</text>"##,
            lx + 18.0,
            se.color,
            lx + 22.0,
            ly + 4.0,
            escape(&se.name)
        );
    }
}

/// Oblique projection of a 3-D NED path for a "3-D" view: east to the right, down as down, north
/// into the page at 30°.
pub fn oblique(p: &[f64; 3]) -> (f64, f64) {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    (p[1] + 0.5 * c * p[0], -p[2] + 0.5 * s * p[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_cover_the_range_with_a_nice_step() {
        let (lo, hi, t) = ticks(-1.93, 2.07);
        assert!(lo <= -1.93 && hi >= 2.07);
        assert_eq!(t.first(), Some(&lo));
        let step = t[1] - t[0];
        assert!([0.5, 1.0].contains(&step), "step {step}");
        // A constant series still gets a range.
        let (lo, hi, _) = ticks(3.0, 3.0);
        assert!(lo < 3.0 && hi > 3.0);
    }

    #[test]
    fn a_figure_is_a_well_formed_svg_with_one_path_per_series() {
        let mut f = Figure::new("t", 2);
        f.panels.push(Panel {
            title: "a <b>".into(),
            series: vec![
                Series::line("s1", PALETTE[0], vec![(0.0, 1.0), (1.0, 2.0)]),
                Series::dashed(
                    "s2",
                    PALETTE[1],
                    vec![(0.0, 0.0), (f64::NAN, 1.0), (1.0, 3.0)],
                ),
            ],
            ..Panel::default()
        });
        let svg = f.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<path").count(), 2);
        assert!(svg.contains("a &lt;b&gt;"));
        // The NaN breaks the dashed line into two pieces: two move-to commands.
        let dashed = svg
            .lines()
            .find(|l| l.contains("stroke-dasharray") && l.contains("<path"))
            .unwrap();
        assert_eq!(dashed.matches('M').count(), 2);
    }
}
