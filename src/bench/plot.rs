//! The bench's time-against-error plots, drawn with plotters into an SVG and a PNG of the
//! same chart: one panel per preset, GPU frame time against an error relative to s
//! (log), one colour and marker shape per method (and further colours for tetra's shapes when
//! the sweep has several), each series' Pareto front as a line.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::bench::stats::pareto;
use crate::bench::sweep::ConfigResult;
use crate::render::method::{KnobKind, Marker, MethodId};
use crate::{Error, Result};

/// Where the PNG backend's text comes from (plotters draws glyphs with ab_glyph from a font
/// file; `tools/setup` installs the package).
pub const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

const SIZE: (u32, u32) = (1400, 1000);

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

/// One plotted series: its label and, per configuration, (ms, error, quality label, the
/// frame time's 95 % interval).
struct Series {
    preset: String,
    label: String,
    method: MethodId,
    points: Vec<(f64, f64, String, (f64, f64))>,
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
        let mut label = r.mode.to_string();
        // The ray-casting methods come in shapes (mappings, refinements): one series each.
        if shapes.len() > 1 && r.mode.info().knob == KnobKind::Samples {
            label = format!("{label} ({})", r.shape());
        }
        let point = (ms, e, r.sampling(), r.gpu_frame_ms_interval);
        match out
            .iter_mut()
            .find(|s| s.label == label && s.preset == r.preset)
        {
            Some(s) => s.points.push(point),
            None => out.push(Series {
                preset: r.preset.clone(),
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

/// Colour of a series: the method's (its plot style in `render::method::METHODS`), and for
/// the further shapes of a method (mappings, refinements) further colours by first
/// appearance.
fn color_of(shapes: &[String], label: &str, method: MethodId) -> RGBColor {
    let own = PALETTE[method.info().plot.palette % PALETTE.len()];
    match shapes.iter().position(|l| l == label) {
        None | Some(0) => own,
        Some(k) => PALETTE[(method.info().plot.palette + 3 + k) % PALETTE.len()],
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    all: &[Series],
    title: &str,
    y_label: &str,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    if all.is_empty() {
        root.draw(&Text::new(
            "no error data (run without --no-errors)",
            (20, 40),
            ("sans-serif", 16),
        ))?;
        return root.present();
    }
    let root = root.titled(title, ("sans-serif", 20))?;
    let mut presets: Vec<&str> = all.iter().map(|s| s.preset.as_str()).collect();
    presets.dedup();
    // Per method, its series' labels in order of appearance (their shapes).
    let shapes_of = |m: MethodId| {
        let mut v: Vec<String> = all
            .iter()
            .filter(|s| s.method == m)
            .map(|s| s.label.clone())
            .collect();
        v.dedup();
        v
    };
    let cols = (presets.len() as f64).sqrt().ceil().max(1.0) as usize;
    let rows = presets.len().div_ceil(cols);
    let panels = root.split_evenly((rows, cols));
    for (panel, preset) in panels.iter().zip(&presets) {
        let here: Vec<&Series> = all.iter().filter(|s| s.preset == *preset).collect();
        let pts = here.iter().flat_map(|s| s.points.iter());
        let (mut x1, mut y0, mut y1) = (f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            (x1, y0, y1) = (x1.max(p.0), y0.min(p.1), y1.max(p.1));
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(*preset, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1 * 1.15, (y0 / 2.0..y1 * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("GPU frame time, ms (median; bars: 95 % interval over the rounds)")
            .y_desc(y_label)
            .x_labels(8)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()?;
        for s in here {
            let color = color_of(&shapes_of(s.method), &s.label, s.method);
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
            // The frame time's 95 % interval as a horizontal bar with end caps.
            for p in &s.points {
                let (lo, hi) = p.3;
                if lo.is_finite() && hi.is_finite() && lo > 0.0 {
                    let (y, cap) = (p.1, 1.06);
                    for seg in [
                        vec![(lo, y), (hi, y)],
                        vec![(lo, y / cap), (lo, y * cap)],
                        vec![(hi, y / cap), (hi, y * cap)],
                    ] {
                        chart.draw_series(std::iter::once(PathElement::new(
                            seg,
                            color.stroke_width(1),
                        )))?;
                    }
                }
            }
            let style = color.filled();
            for &(x, y) in &xy {
                match s.method.info().plot.marker {
                    Marker::Circle => {
                        chart.draw_series(std::iter::once(Circle::new((x, y), 4, style)))?
                    }
                    Marker::Triangle => {
                        chart.draw_series(std::iter::once(TriangleMarker::new((x, y), 6, style)))?
                    }
                    Marker::Square => chart.draw_series(std::iter::once(Rectangle::new(
                        [(x / 1.02, y / 1.08), (x * 1.02, y * 1.08)],
                        style,
                    )))?,
                    Marker::Cross => chart.draw_series(std::iter::once(Cross::new(
                        (x, y),
                        5,
                        color.stroke_width(2),
                    )))?,
                    Marker::Diamond => chart.draw_series(std::iter::once(Cross::new(
                        (x, y),
                        4,
                        color.stroke_width(3),
                    )))?,
                };
            }
            chart.draw_series(s.points.iter().map(|p| {
                Text::new(
                    p.2.clone(),
                    (p.0 * 1.03, p.1 * 1.05),
                    ("sans-serif", 10).into_font().color(&color),
                )
            }))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 11))
            .draw()?;
    }
    root.present()
}

/// Writes `<stem>.svg` and `<stem>.png` into `dir`; returns their paths, or Err with why the
/// charts could not be drawn (the report says so; the tables do not depend on them).
pub fn write(
    files: &mut crate::cli::output::Outputs,
    dir: &Path,
    stem: &str,
    results: &[ConfigResult],
    error_of: fn(&ConfigResult) -> f64,
    title: &str,
    y_label: &str,
) -> Result<Vec<PathBuf>> {
    let (svg, png) = (
        dir.join(format!("{stem}.svg")),
        dir.join(format!("{stem}.png")),
    );
    let drawn = draw_files(
        files.temp(&svg),
        files.temp(&png),
        results,
        error_of,
        title,
        y_label,
    );
    if drawn.is_err() {
        files.discard(&svg);
        files.discard(&png);
    }
    drawn.map(|()| vec![svg, png])
}

/// Draws the plot into `svg` and `png` (the caller's temporaries).
fn draw_files(
    svg: PathBuf,
    png: PathBuf,
    results: &[ConfigResult],
    error_of: fn(&ConfigResult) -> f64,
    title: &str,
    y_label: &str,
) -> Result<()> {
    font().map_err(Error::Runtime)?;
    let all = series(results, error_of);
    draw(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        &all,
        title,
        y_label,
    )
    .map_err(|e| Error::file(&svg, format!("drawing: {e}")))?;
    // Drawn into a buffer and encoded by the project's own `image`: plotters' PNG encoder
    // would build a second, older `image` (and `png`) crate just for this file.
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
        &all,
        title,
        y_label,
    )
    .map_err(|e| Error::file(&png, format!("drawing: {e}")))?;
    image::RgbImage::from_raw(SIZE.0, SIZE.1, rgb)
        .ok_or_else(|| Error::Runtime("plot buffer of the wrong size".into()))?
        .save(&png)
        .map_err(|e| Error::file(&png, format!("writing: {e}")))?;
    Ok(())
}
