//! The PNG plot beside each summary: one panel per figure (task error,
//! clearance, joint positions against their limits, feasibility margin)
//! over simulated time.
//!
//! Text needs a TrueType font, loaded at run time (the given one, else
//! DejaVu Sans or Liberation Sans where installed). Without one the plot is
//! still drawn, without captions, labels or legends.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

/// The name the loaded font is registered under.
const FONT_NAME: &str = "strata-sans";

/// Fonts tried when the options name none.
const SYSTEM_FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// One line: a label and `(time, value)` points.
#[derive(Clone, Debug, Default)]
pub(crate) struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// The smallest value (`+inf` for no points).
    pub fn min(&self) -> f64 {
        self.points
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min)
    }
    /// The largest value, and at least 0 (for distances and errors).
    pub fn max_from_zero(&self) -> f64 {
        self.points.iter().map(|p| p.1).fold(0.0, f64::max)
    }
}

/// One panel: a title, the unit of its values, its lines.
#[derive(Clone, Debug, Default)]
pub(crate) struct Panel {
    pub title: String,
    pub unit: String,
    pub series: Vec<Series>,
}

impl Panel {
    pub fn new(title: &str, unit: &str, labels: &[&str]) -> Panel {
        Panel {
            title: title.to_string(),
            unit: unit.to_string(),
            series: labels
                .iter()
                .map(|l| Series {
                    label: l.to_string(),
                    points: Vec::new(),
                })
                .collect(),
        }
    }
    /// Appends `(t, values[i])` to series `i`; non-finite values are skipped.
    pub fn push(&mut self, t: f64, values: &[f64]) {
        for (s, &v) in self.series.iter_mut().zip(values) {
            if v.is_finite() && t.is_finite() {
                s.points.push((t, v));
            }
        }
    }
}

/// Registers a font once per process; whether text can be drawn.
fn font_available(font: Option<&Path>) -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let candidates: Vec<PathBuf> = match font {
        Some(p) => vec![p.to_path_buf()],
        None => SYSTEM_FONTS.iter().map(PathBuf::from).collect(),
    };
    let Some(bytes) = candidates.iter().find_map(|p| std::fs::read(p).ok()) else {
        return false;
    };
    *REGISTERED.get_or_init(|| {
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FONT_NAME, FontStyle::Normal, bytes).is_ok()
    })
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
];

fn range(panel: &Panel) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in panel.series.iter().flat_map(|s| &s.points) {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if !x0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-9 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.05).max(1e-6);
    (x0, x1, y0 - pad, y1 + pad)
}

/// Draws `panels` stacked vertically into the PNG file `path`.
pub(crate) fn write(
    path: &Path,
    title: &str,
    panels: &[Panel],
    font: Option<&Path>,
) -> Result<(), String> {
    let text = font_available(font);
    let height = 260 * panels.len().max(1) as u32 + if text { 40 } else { 0 };
    let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = if text {
        root.titled(title, (FONT_NAME, 22))
            .map_err(|e| e.to_string())?
    } else {
        root
    };
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (x0, x1, y0, y1) = range(panel);
        let mut builder = ChartBuilder::on(area);
        builder.margin(12);
        if text {
            builder
                .caption(&panel.title, (FONT_NAME, 16))
                .x_label_area_size(28)
                .y_label_area_size(64);
        }
        let mut chart = builder
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("time (s)")
                .y_desc(panel.unit.as_str())
                .label_style((FONT_NAME, 12));
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|e| e.to_string())?;
        for (i, s) in panel.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let drawn = chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            if text {
                drawn.label(s.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .label_font((FONT_NAME, 12))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
