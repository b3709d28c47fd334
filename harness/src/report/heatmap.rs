//! A heat map: a grid of labelled rows, each a strip of coloured cells with a short text in
//! each (e.g. the stability map: one row per specimen and knob, one cell per value, coloured
//! by outcome). Same text handling as [`super::plot`]: SVG `<text>` in `sans-serif`, PNG
//! text rasterised with the embedded DejaVu Sans.

use super::plot::register_font;
use crate::error::HarnessError;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One cell: fill colour (8-bit RGB) and text.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatCell {
    /// Fill colour (red, green, blue).
    pub rgb: (u8, u8, u8),
    /// Text inside the cell (keep it short: about 12 characters fit).
    pub text: String,
}

/// One row: its label and its cells, left to right (rows may differ in length).
#[derive(Debug, Clone, PartialEq)]
pub struct HeatRow {
    /// Label left of the row.
    pub label: String,
    /// The cells.
    pub cells: Vec<HeatCell>,
}

/// A heat map with a title and a legend line under the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Title above the grid.
    pub title: String,
    /// Rows, top to bottom.
    pub rows: Vec<HeatRow>,
    /// Legend entries under the grid: colour and text.
    pub legend: Vec<((u8, u8, u8), String)>,
}

const LABEL_W: i32 = 330;
const CELL_W: i32 = 118;
const CELL_H: i32 = 30;
const TOP: i32 = 50;

impl HeatMap {
    /// Picture size in pixels.
    pub fn size(&self) -> (u32, u32) {
        let cols = self.rows.iter().map(|r| r.cells.len()).max().unwrap_or(0) as i32;
        let w = LABEL_W + cols.max(1) * CELL_W + 20;
        let h = TOP + self.rows.len() as i32 * CELL_H + 30 + 24 * self.legend.len() as i32;
        (w as u32, h as u32)
    }
}

fn err(e: impl std::fmt::Debug) -> HarnessError {
    HarnessError::Write {
        path: "<heat map>".into(),
        reason: format!("plotting: {e:?}"),
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &HeatMap) -> Result<(), HarnessError> {
    register_font()?;
    root.fill(&WHITE).map_err(err)?;
    root.draw(&Text::new(m.title.clone(), (10, 12), ("sans-serif", 22)))
        .map_err(err)?;
    for (k, row) in m.rows.iter().enumerate() {
        let y = TOP + k as i32 * CELL_H;
        root.draw(&Text::new(
            row.label.clone(),
            (8, y + 7),
            ("sans-serif", 15),
        ))
        .map_err(err)?;
        for (j, c) in row.cells.iter().enumerate() {
            let x = LABEL_W + j as i32 * CELL_W;
            let (r, g, b) = c.rgb;
            root.draw(&Rectangle::new(
                [(x, y), (x + CELL_W - 2, y + CELL_H - 2)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(err)?;
            root.draw(&Text::new(
                c.text.clone(),
                (x + 5, y + 7),
                ("sans-serif", 13),
            ))
            .map_err(err)?;
        }
    }
    let y0 = TOP + m.rows.len() as i32 * CELL_H + 14;
    for (k, ((r, g, b), text)) in m.legend.iter().enumerate() {
        let y = y0 + 24 * k as i32;
        root.draw(&Rectangle::new(
            [(10, y), (30, y + 16)],
            RGBColor(*r, *g, *b).filled(),
        ))
        .map_err(err)?;
        root.draw(&Text::new(text.clone(), (38, y), ("sans-serif", 14)))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The heat map as SVG text. [`HarnessError::Empty`] when it has no row.
pub fn heatmap_svg(m: &HeatMap) -> Result<String, HarnessError> {
    if m.rows.is_empty() {
        return Err(HarnessError::Empty("a heat map with no row".into()));
    }
    let mut out = String::new();
    draw(
        SVGBackend::with_string(&mut out, m.size()).into_drawing_area(),
        m,
    )?;
    Ok(out)
}

/// The heat map as a PNG file's bytes (8-bit RGB). [`HarnessError::Empty`] when it has no
/// row.
pub fn heatmap_png(m: &HeatMap) -> Result<Vec<u8>, HarnessError> {
    if m.rows.is_empty() {
        return Err(HarnessError::Empty("a heat map with no row".into()));
    }
    let (w, h) = m.size();
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        m,
    )?;
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(err)?;
        writer.write_image_data(&rgb).map_err(err)?;
        writer.finish().map_err(err)?;
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_heat_map_draws_its_labels_and_cells_in_both_formats() {
        let m = HeatMap {
            title: "map".into(),
            rows: vec![HeatRow {
                label: "brick / timestep".into(),
                cells: vec![
                    HeatCell {
                        rgb: (0, 200, 0),
                        text: "0.1".into(),
                    },
                    HeatCell {
                        rgb: (250, 160, 0),
                        text: "2 stopped".into(),
                    },
                ],
            }],
            legend: vec![((0, 200, 0), "stable".into())],
        };
        let svg = heatmap_svg(&m).unwrap();
        assert!(svg.contains("brick / timestep") && svg.contains("2 stopped"));
        assert!(svg.contains("stable"));
        let png = heatmap_png(&m).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let empty = HeatMap { rows: vec![], ..m };
        assert!(heatmap_svg(&empty).is_err());
    }
}
