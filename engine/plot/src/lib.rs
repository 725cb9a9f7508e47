//! # swarmsim-plot
//!
//! PNG charts for studies: a measure against a parameter, one line per
//! series with its seed spread as a band, and a scatter of a Pareto front.
//! Text uses the DejaVu Sans Mono font shipped in `fonts/`, so a chart looks
//! the same on every machine, with no system fonts.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// Width and height of every chart, px.
pub const SIZE: (u32, u32) = (960, 640);

const FONT: &str = "sans-serif";

/// What can stop a chart.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Nothing to draw.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The drawing library failed.
    #[error("drawing the chart: {0}")]
    Draw(String),
    /// The PNG could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
}

/// One line of a chart: a label and, per x, the mean with the band around it.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend entry (empty: no legend).
    pub label: String,
    /// Points in x order.
    pub points: Vec<BandPoint>,
}

/// A mean at `x` with the spread `low..=high` (the seeds' min and max, say).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandPoint {
    /// The parameter's value.
    pub x: f64,
    /// The line's value.
    pub mean: f64,
    /// The band's lower edge.
    pub low: f64,
    /// The band's upper edge.
    pub high: f64,
}

/// Axis titles and the chart's caption.
#[derive(Clone, Debug, Default)]
pub struct Labels {
    /// The caption above the chart.
    pub title: String,
    /// The x axis.
    pub x: String,
    /// The y axis.
    pub y: String,
}

/// Draws `series` as lines with shaded bands to a PNG at `path`.
pub fn bands(path: &Path, labels: &Labels, series: &[Series]) -> Result<(), PlotError> {
    let points: Vec<BandPoint> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.x.is_finite() && p.mean.is_finite() && p.low.is_finite() && p.high.is_finite())
        .collect();
    if points.is_empty() {
        return Err(PlotError::Empty(format!("no finite values of {}", labels.y)));
    }
    let x = span(points.iter().map(|p| p.x));
    let y = span(points.iter().flat_map(|p| [p.low, p.high]));
    draw_png(path, |root| {
        let mut chart = chart(root, labels, x, y)?;
        for (i, s) in series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let pts: Vec<&BandPoint> = s.points.iter().filter(|p| points.contains(p)).collect();
            let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, p.high)).collect();
            band.extend(pts.iter().rev().map(|p| (p.x, p.low)));
            chart
                .draw_series(std::iter::once(Polygon::new(band, color.mix(0.18).filled())))
                .map_err(draw_error)?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new((p.x, p.mean), 3, color.filled())))
                .map_err(draw_error)?;
            let line = chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.x, p.mean)),
                    color.stroke_width(2),
                ))
                .map_err(draw_error)?;
            if !s.label.is_empty() {
                line.label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            }
        }
        if series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(draw_error)?;
        }
        Ok(())
    })
}

/// Draws `points` (x, y) as a scatter joined in x order, a front's shape, to a PNG at `path`.
pub fn front(path: &Path, labels: &Labels, points: &[(f64, f64)]) -> Result<(), PlotError> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if pts.is_empty() {
        return Err(PlotError::Empty("the front has no finite points".into()));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x = span(pts.iter().map(|p| p.0));
    let y = span(pts.iter().map(|p| p.1));
    draw_png(path, |root| {
        let mut chart = chart(root, labels, x, y)?;
        let color = Palette99::pick(0).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.mix(0.5).stroke_width(1)))
            .map_err(draw_error)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(draw_error)?;
        Ok(())
    })
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn chart<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    labels: &Labels,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(root)
        .caption(&labels.title, (FONT, 18))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(draw_error)?;
    Ok(chart)
}

/// The range of `values` with a 5 % margin (a width of 1 around a single value).
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    // A span too thin for the axis labels to tell apart is drawn as one value.
    let flat = hi - lo <= 1e-9 * hi.abs().max(lo.abs()).max(1.0);
    let pad = if flat {
        0.5_f64.max(lo.abs() * 0.05)
    } else {
        (hi - lo) * 0.05
    };
    (lo - pad, hi + pad)
}

fn draw_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    register_fonts();
    let (w, h) = SIZE;
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        draw(&root)?;
        root.present().map_err(draw_error)?;
    }
    write_png(path, &pixels)
}

fn write_png(path: &Path, rgb: &[u8]) -> Result<(), PlotError> {
    let io = |source| PlotError::Write {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), SIZE.0, SIZE.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| io(std::io::Error::other(e)))?;
    writer.write_image_data(rgb).map_err(|e| io(std::io::Error::other(e)))?;
    writer.finish().map_err(|e| io(std::io::Error::other(e)))
}

fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The shipped font parses; a failure would only lose the text.
        let _ = register_font(FONT, FontStyle::Normal, include_bytes!("../fonts/DejaVuSansMono.ttf"));
    });
}

fn draw_error(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_band_chart_is_a_png_with_ink() {
        let dir = std::env::temp_dir().join(format!("swarmsim-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bands.png");
        let series = vec![Series {
            label: "seed_case_1".into(),
            points: (0..5)
                .map(|i| BandPoint {
                    x: i as f64,
                    mean: (i * i) as f64,
                    low: (i * i) as f64 - 1.0,
                    high: (i * i) as f64 + 1.0,
                })
                .collect(),
        }];
        let labels = Labels {
            title: "t".into(),
            x: "k".into(),
            y: "path ratio".into(),
        };
        bands(&path, &labels, &series).unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), SIZE);
        let dark = buf.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
        assert!(dark > 500, "axes and text draw dark pixels ({dark})");
        assert!(matches!(bands(&path, &labels, &[]), Err(PlotError::Empty(_))));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
