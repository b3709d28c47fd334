//! Line plots of recorded histories: one line per contact, columns chosen by name ([`svg`]);
//! any labelled `(x, y)` lines ([`lines_svg`], [`lines_png`]); and figures of one or more
//! panels side by side, each with its own ranges, with a marked point per line (e.g. a peak)
//! ([`figure_svg`], [`figure_png`], e.g. the specimens' lab curves).
//!
//! Ticks are plain decimals (no e-notation) whenever the axis span is between 1e-6 and 1e6,
//! so give quantities in units that keep them there (MPa rather than Pa, % rather than a bare
//! strain). The legend sits in a column of its own to the right of the plots, never over a
//! line.
//!
//! SVG text is emitted as `<text>` elements with the `sans-serif` family, rendered by the
//! viewer; PNG text is rasterised with DejaVu Sans, embedded in the binary (the `dejavu`
//! crate) and registered with plotters on first use ([`register_font`]), so no system font is
//! needed. Both formats draw the same chart (`draw_xy`).

use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::record::column;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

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
        path: "<plot>".into(),
        reason: format!("plotting: {e:?}"),
    }
}

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` font, once per process.
/// Text layout needs a registered font for every backend (plotters' `ab_glyph` feature), so
/// every drawing function calls this first.
pub fn register_font() -> Result<(), HarnessError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "the embedded DejaVu Sans font did not parse".to_string())
    })
    .clone()
    .map_err(plot_err)
}

/// The range of `values` padded by `pad` of its span on each side.
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        pad * span
    } else if lo != 0.0 {
        pad * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

/// A tick label: a plain decimal with as many places as the span needs (two significant
/// digits beyond the span's order of magnitude, so neighbouring ticks differ), trailing zeros
/// trimmed; e-notation only for spans outside [1e-6, 1e6) or values of 1e7 and more.
fn tick(v: f64, span: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !(1e-6..1e6).contains(&span) || v.abs() >= 1e7 {
        return format!("{v:.2e}");
    }
    let places = (2.0 - span.log10().floor()).clamp(0.0, 9.0) as usize;
    let s = format!("{v:.places$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".to_string() } else { s }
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
    figure_svg(&Figure::single(title, x_label, y_label, size, series))
}

/// Renders labelled `(x, y)` series like [`svg_xy`] as a PNG image (8-bit RGB, `size`
/// pixels), returned as the bytes of the file.
pub fn png_xy(
    title: &str,
    x_label: &str,
    y_label: &str,
    size: (u32, u32),
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<Vec<u8>, HarnessError> {
    figure_png(&Figure::single(title, x_label, y_label, size, series))
}

/// Renders labelled `(x, y)` lines as a PNG file's bytes, as [`lines_svg`] does SVG.
pub fn lines_png(
    lines: &[(String, Vec<(f64, f64)>)],
    axes: &Axes,
) -> Result<Vec<u8>, HarnessError> {
    png_xy(axes.title, axes.x_label, axes.y_label, axes.size, lines)
}

/// A point marked on a line (e.g. its peak): a dot and a short text beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Where, in the line's coordinates.
    pub at: (f64, f64),
    /// The text, e.g. `peak 25.6 MPa`.
    pub text: String,
}

/// One labelled line of a [`Panel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; lines of the same label in several panels share a colour.
    pub label: String,
    /// The points; a non-finite coordinate breaks the line there.
    pub points: Vec<(f64, f64)>,
    /// A point to mark, if any.
    pub mark: Option<Mark>,
}

/// One plot of a [`Figure`], with its own title and ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the panel (may be empty).
    pub title: String,
    /// Its lines.
    pub series: Vec<Series>,
}

/// A figure: panels side by side sharing the axis labels, and one legend to their right.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title above the whole figure.
    pub title: String,
    /// x-axis label (with its unit).
    pub x_label: String,
    /// y-axis label (with its unit).
    pub y_label: String,
    /// Picture size in pixels (width, height).
    pub size: (u32, u32),
    /// The panels, left to right (at least one with a finite point).
    pub panels: Vec<Panel>,
    /// Whether to draw the legend (e.g. not for one line that the title names).
    pub legend: bool,
}

impl Figure {
    /// One panel of unmarked lines with a legend, as [`svg_xy`] draws.
    pub fn single(
        title: &str,
        x_label: &str,
        y_label: &str,
        size: (u32, u32),
        series: &[(String, Vec<(f64, f64)>)],
    ) -> Figure {
        Figure {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            size,
            panels: vec![Panel {
                title: String::new(),
                series: series
                    .iter()
                    .map(|(label, points)| Series {
                        label: label.clone(),
                        points: points.clone(),
                        mark: None,
                    })
                    .collect(),
            }],
            legend: true,
        }
    }
}

/// Renders `fig` as SVG text. [`HarnessError::Empty`] when no line has a finite point.
pub fn figure_svg(fig: &Figure) -> Result<String, HarnessError> {
    let prepared = Prepared::new(fig)?;
    let mut out = String::new();
    draw_figure(
        SVGBackend::with_string(&mut out, fig.size).into_drawing_area(),
        &prepared,
    )?;
    Ok(out)
}

/// Renders `fig` as a PNG file's bytes (8-bit RGB, `fig.size` pixels, each 1 to 16384).
pub fn figure_png(fig: &Figure) -> Result<Vec<u8>, HarnessError> {
    let prepared = Prepared::new(fig)?;
    let (w, h) = fig.size;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(plot_err(format!(
            "PNG size {w} x {h} pixels: allowed 1 to 16384 each"
        )));
    }
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    draw_figure(
        BitMapBackend::with_buffer(&mut rgb, fig.size).into_drawing_area(),
        &prepared,
    )?;
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(plot_err)?;
        writer.write_image_data(&rgb).map_err(plot_err)?;
        writer.finish().map_err(plot_err)?;
    }
    Ok(bytes)
}

/// A panel ready to draw: each line as its runs of finite points with its colour index, the
/// padded ranges.
struct PreparedPanel<'a> {
    title: &'a str,
    lines: Vec<(usize, Vec<Run>, Option<&'a Mark>)>,
    x: (f64, f64),
    y: (f64, f64),
}

struct Prepared<'a> {
    fig: &'a Figure,
    panels: Vec<PreparedPanel<'a>>,
    /// Legend labels, in colour order.
    labels: Vec<&'a str>,
}

impl<'a> Prepared<'a> {
    fn new(fig: &'a Figure) -> Result<Self, HarnessError> {
        let mut labels: Vec<&str> = Vec::new();
        let mut panels = Vec::new();
        for p in &fig.panels {
            let mut lines = Vec::new();
            for s in &p.series {
                let colour = match labels.iter().position(|l| *l == s.label) {
                    Some(k) => k,
                    None => {
                        labels.push(&s.label);
                        labels.len() - 1
                    }
                };
                let runs: Vec<Run> = s
                    .points
                    .split(|(x, y)| !(x.is_finite() && y.is_finite()))
                    .filter(|r| !r.is_empty())
                    .map(<[(f64, f64)]>::to_vec)
                    .collect();
                lines.push((colour, runs, s.mark.as_ref()));
            }
            let pts = || {
                lines
                    .iter()
                    .flat_map(|(_, runs, _)| runs.iter().flat_map(|r| r.iter()))
            };
            if pts().next().is_none() {
                continue;
            }
            let marked = lines.iter().any(|l| l.2.is_some());
            // Room for the mark texts beyond the extremes.
            let pad = if marked { 0.12 } else { 0.05 };
            panels.push(PreparedPanel {
                title: &p.title,
                x: range(pts().map(|p| p.0), 0.05),
                y: range(pts().map(|p| p.1), pad),
                lines,
            });
        }
        if panels.is_empty() {
            return Err(HarnessError::Empty(format!(
                "no finite ({}, {}) values to plot",
                fig.x_label, fig.y_label
            )));
        }
        Ok(Prepared {
            fig,
            panels,
            labels,
        })
    }
}

/// Draws the prepared figure on `root` (any plotters backend) and presents it.
fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    p: &Prepared,
) -> Result<(), HarnessError> {
    register_font()?;
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root
        .titled(&p.fig.title, ("sans-serif", 26))
        .map_err(plot_err)?;
    let (w, _) = root.dim_in_pixel();
    // The legend column: a sample line and the label (about 9 px a character at 16 px).
    let longest = p
        .labels
        .iter()
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(0);
    let legend_w = if p.fig.legend && !p.labels.is_empty() {
        (60 + 9 * longest as u32).min(w / 3)
    } else {
        0
    };
    let (plots, legend) = root.split_horizontally(w - legend_w);
    let areas = plots.split_evenly((1, p.panels.len()));
    for (area, panel) in areas.iter().zip(&p.panels) {
        let ((x0, x1), (y0, y1)) = (panel.x, panel.y);
        let (xs, ys) = (x1 - x0, y1 - y0);
        let mut c = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        let xfmt = move |v: &f64| tick(*v, xs);
        let yfmt = move |v: &f64| tick(*v, ys);
        c.configure_mesh()
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .x_desc(p.fig.x_label.as_str())
            .y_desc(p.fig.y_label.as_str())
            .x_labels(if p.panels.len() > 2 { 5 } else { 8 })
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .draw()
            .map_err(plot_err)?;
        for (colour, runs, _) in &panel.lines {
            let color = Palette99::pick(*colour).to_rgba();
            for run in runs {
                c.draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(2)))
                    .map_err(plot_err)?;
            }
        }
        // Marks after every line, so no line covers a dot or its text. Each text goes to the
        // first free place of a few around its dot (the empty side of an extreme first:
        // above a maximum, below a minimum; to the left when it would run off the right
        // edge); a text that would cover another one is left out (its dot stays).
        let (px, py) = c.plotting_area().get_pixel_range();
        let mut placed: Vec<[i32; 4]> = Vec::new();
        for (colour, _, mark) in &panel.lines {
            let Some(m) = mark else { continue };
            if !(m.at.0.is_finite() && m.at.1.is_finite()) {
                continue;
            }
            let color = Palette99::pick(*colour).to_rgba();
            let (bx, by) = c.backend_coord(&m.at);
            let (tw, th) = (8 * m.text.chars().count() as i32, 16);
            let right = if bx + 10 + tw > px.end { -10 - tw } else { 10 };
            let upper = by - py.start < (py.end - py.start) / 2;
            let (near, far): (i32, i32) = if upper { (-22, 6) } else { (6, -22) };
            let spot = [
                (right, near),
                (if right > 0 { -10 - tw } else { 10 }, near),
                (right, near + near.signum() * 18),
                (right, far),
            ]
            .into_iter()
            .map(|(dx, dy)| (dx, dy, [bx + dx, by + dy, bx + dx + tw, by + dy + th]))
            .find(|(_, _, r)| {
                r[0] >= px.start
                    && r[2] <= px.end
                    && r[1] >= py.start
                    && r[3] <= py.end
                    && !placed
                        .iter()
                        .any(|q| r[0] < q[2] && q[0] < r[2] && r[1] < q[3] && q[1] < r[3])
            });
            let dot = EmptyElement::at(m.at)
                + Circle::new((0, 0), 5, color.filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(1));
            match spot {
                Some((dx, dy, r)) => {
                    placed.push(r);
                    c.draw_series(std::iter::once(
                        dot + Text::new(m.text.clone(), (dx, dy), ("sans-serif", 15)),
                    ))
                    .map_err(plot_err)?;
                }
                None => {
                    c.draw_series(std::iter::once(dot)).map_err(plot_err)?;
                }
            }
        }
    }
    if legend_w > 0 {
        for (k, label) in p.labels.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let y = 40 + 26 * k as i32;
            legend
                .draw(&PathElement::new(
                    vec![(8, y), (36, y)],
                    color.stroke_width(3),
                ))
                .map_err(plot_err)?;
            legend
                .draw(&Text::new(
                    label.to_string(),
                    (44, y - 9),
                    ("sans-serif", 16),
                ))
                .map_err(plot_err)?;
        }
    }
    root.present().map_err(plot_err)?;
    Ok(())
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
    use super::{Figure, Mark, Panel, Series, figure_png, figure_svg, png_xy, svg_xy, tick};

    /// The x attribute and text of every `<text>` element of an SVG.
    fn texts(svg: &str) -> Vec<(f64, String)> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let x = t.split("x=\"").nth(1)?.split('"').next()?.parse().ok()?;
                let body = t.split_once('>')?.1.split("</text>").next()?.trim();
                Some((x, body.to_string()))
            })
            .collect()
    }

    #[test]
    fn ticks_are_plain_decimals_with_the_places_the_span_needs() {
        assert_eq!(tick(-25.0, 80.0), "-25");
        assert_eq!(tick(-2.5, 8.0), "-2.5");
        assert_eq!(tick(0.015, 0.035), "0.015");
        assert_eq!(tick(-0.000_25, 0.003), "-0.00025");
        assert_eq!(tick(1e-9, 1e-9), "1.00e-9");
        assert_eq!(tick(2.5e7, 8e7), "2.50e7");
        assert_eq!(tick(0.0, 1.0), "0");
    }

    #[test]
    fn a_figure_marks_its_peaks_keeps_the_legend_beside_the_plots_and_splits_panels() {
        let line = |k: f64| -> Vec<(f64, f64)> {
            (0..=40)
                .map(|i| {
                    // A peak of -12.5 k at the 30th point.
                    let u = (i as f64 - 30.0) / 30.0;
                    (-0.004 * i as f64, -12.5 * k * (1.0 - u * u))
                })
                .collect()
        };
        let series = |label: &str, k: f64| {
            let points = line(k);
            let at = points
                .iter()
                .copied()
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .unwrap();
            Series {
                label: label.into(),
                points,
                mark: Some(Mark {
                    at,
                    text: format!("peak {:.1}", at.1),
                }),
            }
        };
        let fig = Figure {
            title: "two panels".into(),
            x_label: "e (%)".into(),
            y_label: "s (MPa)".into(),
            size: (1200, 600),
            panels: vec![
                Panel {
                    title: "weak".into(),
                    series: vec![series("weak-a", 1.0), series("weak-b", 1.2)],
                },
                Panel {
                    title: "strong".into(),
                    series: vec![series("strong", 6.0)],
                },
            ],
            legend: true,
        };
        let svg = figure_svg(&fig).unwrap();
        let t = texts(&svg);
        let x_of = |s: &str| {
            t.iter()
                .find(|(_, b)| b == s)
                .unwrap_or_else(|| panic!("no text {s:?} in {t:?}"))
                .0
        };
        // Every mark is drawn, each panel titled; no tick in e-notation.
        for s in ["peak -12.5", "peak -15.0", "peak -75.0", "weak", "strong"] {
            x_of(s);
        }
        assert!(
            !t.iter().any(|(_, b)| b.contains("e-") || b.contains("e1")),
            "{t:?}"
        );
        // The legend labels sit right of every tick label and mark text (outside the plots).
        let right_of_plots = t
            .iter()
            .filter(|(_, b)| !b.starts_with("weak-") && b != "strong" && b != "two panels")
            .map(|(x, _)| *x)
            .fold(0.0, f64::max);
        for l in ["weak-a", "weak-b"] {
            assert!(
                x_of(l) > right_of_plots,
                "{l} at {} vs {right_of_plots}",
                x_of(l)
            );
        }
        // The strong line has its own y range: its panel's lowest tick is near -75, the
        // weak panel's near -15.
        let ticks: Vec<f64> = t
            .iter()
            .filter_map(|(_, b)| b.parse::<f64>().ok())
            .collect();
        assert!(ticks.iter().any(|&v| v <= -70.0), "{ticks:?}");
        assert!(
            ticks.iter().any(|&v| (-16.0..=-10.0).contains(&v)),
            "{ticks:?}"
        );
        // The PNG draws the same figure.
        assert!(figure_png(&fig).unwrap().len() > 1000);
        // Without a legend, no label is drawn.
        let bare = figure_svg(&Figure {
            legend: false,
            ..fig.clone()
        })
        .unwrap();
        assert!(!texts(&bare).iter().any(|(_, b)| b == "weak-a"));
    }

    /// Decodes a PNG file's bytes into (width, height, RGB pixels).
    fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn png_has_the_size_the_text_and_the_line() {
        let pts: Vec<(f64, f64)> = (0..50).map(|k| (k as f64, (k as f64).sqrt())).collect();
        let bytes = png_xy("Title", "x (m)", "y (N)", (400, 300), &[("a".into(), pts)]).unwrap();
        let (w, h, rgb) = decode(&bytes);
        assert_eq!((w, h), (400, 300));
        let px = |x: usize, y: usize| {
            let k = 3 * (y * w as usize + x);
            [rgb[k], rgb[k + 1], rgb[k + 2]]
        };
        // The title (black text on white, centred in the top margin) needs the font: a
        // missing font draws nothing there.
        let dark_title = (0..40)
            .flat_map(|y| (100..300).map(move |x| (x, y)))
            .filter(|&(x, y)| px(x, y).iter().all(|&c| c < 100))
            .count();
        assert!(dark_title > 20, "title pixels: {dark_title}");
        // The series colour (first of the palette, not grey) appears along the curve.
        let coloured = (0..h as usize)
            .flat_map(|y| (0..w as usize).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = px(x, y);
                r.max(g).max(b) - r.min(g).min(b) > 80
            })
            .count();
        assert!(coloured > 200, "line pixels: {coloured}");
        // The same input gives the same bytes.
        let again = png_xy(
            "Title",
            "x (m)",
            "y (N)",
            (400, 300),
            &[(
                "a".into(),
                (0..50).map(|k| (k as f64, (k as f64).sqrt())).collect(),
            )],
        )
        .unwrap();
        assert_eq!(bytes, again);
        assert!(png_xy("t", "x", "y", (0, 300), &[("a".into(), vec![(0.0, 1.0)])]).is_err());
        assert!(
            png_xy(
                "t",
                "x",
                "y",
                (400, 300),
                &[("a".into(), vec![(f64::NAN, 1.0)])]
            )
            .is_err()
        );
    }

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
