//! SVG line plots of recorded histories: one line per contact, columns chosen by name
//! ([`svg`]); any labelled `(x, y)` lines ([`lines_svg`], e.g. the specimens' lab curves).
//!
//! Uses plotters' SVG backend without font features: text is emitted as SVG `<text>` elements
//! with the `sans-serif` family, rendered by the viewer.

use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::record::column;
use plotters::prelude::*;
use std::path::Path;

/// What to plot.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// Title above the plot.
    pub title: String,
    /// Column on the x axis (a name of [`crate::record::COLUMNS`]).
    pub x: String,
    /// Column on the y axis.
    pub y: String,
    /// Picture size in pixels (width, height).
    pub size: (u32, u32),
}

impl PlotSpec {
    /// A 900 × 600 plot of `y` against `x`.
    pub fn new(title: impl Into<String>, x: &str, y: &str) -> Self {
        PlotSpec {
            title: title.into(),
            x: x.to_string(),
            y: y.to_string(),
            size: (900, 600),
        }
    }
}

fn plot_err(e: impl std::fmt::Debug) -> HarnessError {
    HarnessError::Write {
        path: "<svg>".into(),
        reason: format!("plotting: {e:?}"),
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

fn tick(v: f64, span: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else if !(1e-2..1e5).contains(&span) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Renders the plot as SVG text.
pub fn svg(histories: &[ContactHistory], spec: &PlotSpec) -> Result<String, HarnessError> {
    let xc = column(&spec.x)?;
    let yc = column(&spec.y)?;
    let lines: Vec<(String, Vec<(f64, f64)>)> = histories
        .iter()
        .map(|h| {
            let pts = h
                .records
                .iter()
                .filter_map(|r| Some((xc.value(r)?, yc.value(r)?)))
                .collect();
            (h.label.clone(), pts)
        })
        .collect();
    let axes = Axes {
        title: &spec.title,
        x_label: &xc.axis_label(),
        y_label: &yc.axis_label(),
        size: spec.size,
    };
    lines_svg(&lines, &axes).map_err(|e| match e {
        HarnessError::Empty(_) => {
            HarnessError::Empty(format!("no finite ({}, {}) values to plot", spec.x, spec.y))
        }
        other => other,
    })
}

/// Title, axis labels and size of a [`lines_svg`] plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// x-axis label (with its unit).
    pub x_label: &'a str,
    /// y-axis label (with its unit).
    pub y_label: &'a str,
    /// Picture size in pixels (width, height).
    pub size: (u32, u32),
}

/// Renders labelled `(x, y)` lines as SVG text, one colour and legend entry per line, with
/// the title, labels and size of `axes` (see [`svg_xy`]: a non-finite point breaks its line).
/// [`HarnessError::Empty`] when no line has a finite point.
pub fn lines_svg(lines: &[(String, Vec<(f64, f64)>)], axes: &Axes) -> Result<String, HarnessError> {
    svg_xy(axes.title, axes.x_label, axes.y_label, axes.size, lines)
}

/// A run of finite points of one plotted line.
type Run = Vec<(f64, f64)>;

/// Renders labelled `(x, y)` series as SVG line plots with the same style as [`svg`] (for
/// data that is not a contact history, e.g. a displacement profile of a block specimen).
/// A point with a non-finite coordinate breaks its line there (a gap, e.g. across a hole); an
/// error when no finite point is left.
pub fn svg_xy(
    title: &str,
    x_label: &str,
    y_label: &str,
    size: (u32, u32),
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, HarnessError> {
    // Each series as its runs of finite points.
    let segments: Vec<(String, Vec<Run>)> = series
        .iter()
        .map(|(l, p)| {
            let runs = p
                .split(|(x, y)| !(x.is_finite() && y.is_finite()))
                .filter(|r| !r.is_empty())
                .map(<[(f64, f64)]>::to_vec)
                .collect();
            (l.clone(), runs)
        })
        .collect();
    let lines: Vec<(String, Vec<(f64, f64)>)> = segments
        .iter()
        .map(|(l, runs)| (l.clone(), runs.concat()))
        .collect();
    if lines.iter().all(|(_, p)| p.is_empty()) {
        return Err(HarnessError::Empty(format!(
            "no finite ({x_label}, {y_label}) values to plot"
        )));
    }
    let all = || lines.iter().flat_map(|(_, p)| p.iter());
    let (x0, x1) = range(all().map(|p| p.0));
    let (y0, y1) = range(all().map(|p| p.1));
    let (xs, ys) = (x1 - x0, y1 - y0);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        let xfmt = move |v: &f64| tick(*v, xs);
        let yfmt = move |v: &f64| tick(*v, ys);
        chart
            .configure_mesh()
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .draw()
            .map_err(plot_err)?;
        for (i, (label, runs)) in segments.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            for (k, run) in runs.iter().enumerate() {
                let drawn = chart
                    .draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(2)))
                    .map_err(plot_err)?;
                if k == 0 {
                    drawn.label(label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(out)
}

/// Writes the plot (see [`svg`]) to `path` atomically.
pub fn write_svg(
    path: &Path,
    histories: &[ContactHistory],
    spec: &PlotSpec,
) -> Result<(), HarnessError> {
    let text = svg(histories, spec)?;
    super::write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::svg_xy;

    #[test]
    fn a_non_finite_point_breaks_the_line_and_an_empty_plot_is_an_error() {
        let pts = vec![
            (0.0, 1.0),
            (1.0, 2.0),
            (1.5, f64::NAN),
            (2.0, 1.0),
            (3.0, 0.0),
        ];
        let one = svg_xy(
            "t",
            "x (m)",
            "y (m)",
            (400, 300),
            &[("legend-a".into(), pts.clone())],
        )
        .unwrap();
        let whole: Vec<(f64, f64)> = pts.into_iter().filter(|p| p.1.is_finite()).collect();
        let two = svg_xy(
            "t",
            "x (m)",
            "y (m)",
            (400, 300),
            &[("legend-a".into(), whole)],
        )
        .unwrap();
        // The grid is drawn with polylines too: the gap adds exactly one.
        assert_eq!(
            one.matches("<polyline").count(),
            two.matches("<polyline").count() + 1
        );
        // One legend entry either way.
        assert_eq!(one.matches("legend-a").count(), 1);
        let e = svg_xy(
            "t",
            "x",
            "y",
            (400, 300),
            &[("a".into(), vec![(f64::NAN, 1.0)])],
        );
        assert!(e.is_err());
    }
}
