//! The bench's time-against-error plots, drawn with plotters into an SVG and a PNG of the
//! same chart: GPU frame time (log) against an error relative to s (log), one colour per
//! series (preset, method and shape), one marker shape per method, each series' Pareto
//! front as a line.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::bench::report::pareto;
use crate::bench::sweep::ConfigResult;
use crate::render::baseline::Method;
use crate::{Error, Result};

/// Where the PNG backend's text comes from (plotters draws glyphs with ab_glyph from a font
/// file; `tools/setup` installs the package).
pub const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

const SIZE: (u32, u32) = (900, 600);

const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
];

/// Registers the font once; Err says why the charts cannot be drawn.
fn font() -> std::result::Result<(), String> {
    static REGISTERED: std::sync::OnceLock<std::result::Result<(), String>> =
        std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let bytes = std::fs::read(FONT).map_err(|e| {
                format!("no font at {FONT} ({e}): install fonts-dejavu-core (tools/setup)")
            })?;
            // The registry keeps a &'static slice: the font lives as long as the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{FONT} is not a usable font"))
        })
        .clone()
}

/// One plotted series: its label and, per configuration, (ms, error, quality label).
struct Series {
    label: String,
    method: Method,
    points: Vec<(f64, f64, String)>,
}

fn series(results: &[ConfigResult], error_of: fn(&ConfigResult) -> f64) -> Vec<Series> {
    let mut shapes: Vec<String> = results.iter().map(|r| r.shape()).collect();
    shapes.sort();
    shapes.dedup();
    let mut out: Vec<Series> = Vec::new();
    for r in results {
        let (ms, e) = (r.gpu_frame_ms_median, error_of(r));
        if !(ms.is_finite() && ms > 0.0 && e.is_finite() && e > 0.0) {
            continue;
        }
        let mut label = format!("{} {}", r.preset, r.mode);
        if shapes.len() > 1 && r.mode == Method::Tetra {
            label = format!("{label} ({})", r.shape());
        }
        let point = (ms, e, r.sampling());
        match out.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push(point),
            None => out.push(Series {
                label,
                method: r.mode,
                points: vec![point],
            }),
        }
    }
    out
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    all: &[Series],
    title: &str,
    y_label: &str,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let pts = all.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        (x0, x1, y0, y1) = (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1));
    }
    if all.is_empty() {
        root.draw(&Text::new(
            "no error data (run without --no-errors)",
            (20, 40),
            ("sans-serif", 16),
        ))?;
        return root.present();
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (x0 / 1.3..x1 * 1.3).log_scale(),
            (y0 / 2.0..y1 * 2.0).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("GPU frame time, ms (median)")
        .y_desc(y_label)
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()?;
    for (k, s) in all.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let xy: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
        let mut front = pareto(&xy);
        front.sort_by(|&a, &b| xy[a].0.total_cmp(&xy[b].0));
        chart
            .draw_series(LineSeries::new(
                front.iter().map(|&i| xy[i]),
                color.stroke_width(2),
            ))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        let style = color.filled();
        for &(x, y) in &xy {
            match s.method {
                Method::Tetra => {
                    chart.draw_series(std::iter::once(Circle::new((x, y), 4, style)))?
                }
                Method::Tess => {
                    chart.draw_series(std::iter::once(TriangleMarker::new((x, y), 6, style)))?
                }
                Method::Pom => chart.draw_series(std::iter::once(Rectangle::new(
                    [(x / 1.02, y / 1.08), (x * 1.02, y * 1.08)],
                    style,
                )))?,
                Method::Prism => chart.draw_series(std::iter::once(Cross::new(
                    (x, y),
                    5,
                    color.stroke_width(2),
                )))?,
            };
        }
        chart.draw_series(s.points.iter().map(|p| {
            Text::new(
                p.2.clone(),
                (p.0 * 1.03, p.1 * 1.05),
                ("sans-serif", 11).into_font().color(&color),
            )
        }))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 12))
        .draw()?;
    root.present()
}

/// Writes `<stem>.svg` and `<stem>.png` into `dir`; returns their paths, or Err with why the
/// charts could not be drawn (the report says so; the tables do not depend on them).
pub fn write(
    dir: &Path,
    stem: &str,
    results: &[ConfigResult],
    error_of: fn(&ConfigResult) -> f64,
    title: &str,
    y_label: &str,
) -> Result<Vec<PathBuf>> {
    font().map_err(Error::Runtime)?;
    let all = series(results, error_of);
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    draw(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        &all,
        title,
        y_label,
    )
    .map_err(|e| Error::file(&svg, format!("drawing: {e}")))?;
    draw(
        BitMapBackend::new(&png, SIZE).into_drawing_area(),
        &all,
        title,
        y_label,
    )
    .map_err(|e| Error::file(&png, format!("drawing: {e}")))?;
    Ok(vec![svg, png])
}
