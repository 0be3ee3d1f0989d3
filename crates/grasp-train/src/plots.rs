//! PNG plots with plotters: the Jaccard and angle sweeps (the paper's fig. 9 and 10, one line per
//! model), bars (fig. 11) and training curves. Text uses DejaVu Sans embedded in the binary (the
//! `dejavu` crate), so plots look the same on every machine. Files are written atomically.
use crate::error::{Result, TrainError};
use crate::log::EpochRecord;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Once;

mod bars;
pub use bars::{bar_plot, histograms_plot};

const W: u32 = 800;
const H: u32 = 560;
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded TTF is valid; a failure would only mean text-free plots.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

fn perr(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Plot { path: path.to_path_buf(), message: e.to_string() }
}

/// Renders into a buffer with `draw`, then writes the PNG atomically.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> std::result::Result<(), String>,
) -> Result<()> {
    register_fonts();
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(path, e))?;
        draw(&root).map_err(|e| perr(path, e))?;
        root.present().map_err(|e| perr(path, e))?;
    }
    write_png(path, size, buf)
}

fn write_png(path: &Path, size: (u32, u32), rgb: Vec<u8>) -> Result<()> {
    let bytes = grasp_infer::files::png_bytes(path, size, rgb).map_err(|e| match e {
        grasp_infer::InferError::Image { message, .. } => perr(path, message),
        other => other.into(),
    })?;
    crate::fsutil::write_bytes(path, &bytes)
}

/// Points of a sweep map (`"0.25"` -> rate) sorted by threshold.
pub fn sweep_points(sweep: &BTreeMap<String, f64>) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> =
        sweep.iter().filter_map(|(k, r)| k.parse::<f64>().ok().map(|x| (x, *r))).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// A line plot of success rate (0..1, shown in %) against a threshold, one line per series.
/// `descending_x` draws the x axis from large to small (the angle sweep tightens to the right).
pub fn sweep_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    descending_x: bool,
) -> Result<()> {
    // Success falls as a sweep tightens, so the lower left is where the lines are not.
    line_plot(path, title, x_label, series, descending_x, Legend::Inside(SeriesLabelPosition::LowerLeft))
}

/// Validation success (0..1, shown in %) after each epoch, one line per series. The legend goes
/// in a strip under the chart: inside, it covered points wherever it stood (the upper left the
/// synthetic climb of epochs 3-7, the lower right the real samples' curves, whose 2-3 validation
/// images make them jump anywhere).
pub fn learning_curves_plot(path: &Path, title: &str, series: &[(String, Vec<(f64, f64)>)]) -> Result<()> {
    line_plot(path, title, "epoch", series, false, Legend::Below)
}

/// A line plot's margin and y label area, which its legend strip aligns with.
const LINE_MARGIN_PX: i32 = 16;
const LINE_Y_LABELS_PX: i32 = 60;
/// One row of the legend strip.
const LEGEND_ROW_PX: i32 = 26;

/// Where a line plot's legend goes.
enum Legend {
    Inside(SeriesLabelPosition),
    /// In a strip of its own under the chart, two entries a row.
    Below,
}

/// Height of the strip under a chart that holds `entries` legend entries, two a row.
fn legend_strip_px(entries: usize) -> u32 {
    if entries == 0 {
        0
    } else {
        12 + (LEGEND_ROW_PX as u32) * entries.div_ceil(2) as u32
    }
}

fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    descending_x: bool,
    legend: Legend,
) -> Result<()> {
    let xs: Vec<f64> = series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).collect();
    let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (0.0, 1.0) };
    let pad = (hi - lo) * 0.05;
    let x_range = if descending_x { (hi + pad)..(lo - pad) } else { (lo - pad)..(hi + pad) };
    // Whole x values (epochs, angles) get whole ticks: at most one a unit, printed without ".0".
    let whole_x = xs.iter().all(|x| x.fract() == 0.0);
    let x_ticks = if whole_x { ((hi - lo) as usize + 1).min(12) } else { 10 };
    let strip_px = match legend {
        Legend::Below => legend_strip_px(series.len()),
        Legend::Inside(_) => 0,
    };
    render(path, (W, H + strip_px), |root| {
        let (top, bottom) = root.split_vertically(H);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, ("sans-serif", 24))
            .margin(LINE_MARGIN_PX)
            .x_label_area_size(48)
            .y_label_area_size(LINE_Y_LABELS_PX)
            .build_cartesian_2d(x_range.clone(), 0f64..100f64)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .x_labels(x_ticks)
            .x_label_formatter(&|v| if whole_x { format!("{v:.0}") } else { format!("{v:.2}") })
            .y_desc("success rate (%)")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let data: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (x, 100.0 * y)).collect();
            chart
                .draw_series(LineSeries::new(data.clone(), color.stroke_width(3)))
                .map_err(|e| e.to_string())?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
            chart
                .draw_series(data.iter().map(|&p| Circle::new(p, 5, color.filled())))
                .map_err(|e| e.to_string())?;
        }
        match legend {
            Legend::Inside(position) => chart
                .configure_series_labels()
                .position(position)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(|e| e.to_string()),
            Legend::Below => legend_strip(&bottom, series.iter().map(|s| s.0.as_str())),
        }
    })
}

/// The legend entries (a line, a dot, the name) in two columns, aligned with the chart's plotting
/// area.
fn legend_strip<'a>(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    names: impl Iterator<Item = &'a str>,
) -> std::result::Result<(), String> {
    let left_px = LINE_MARGIN_PX + LINE_Y_LABELS_PX;
    let column_px = (W as i32 - left_px) / 2;
    for (i, name) in names.enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let x = left_px + column_px * (i % 2) as i32;
        let y = 18 + LEGEND_ROW_PX * (i / 2) as i32;
        let err = |e: DrawingAreaErrorKind<_>| e.to_string();
        area.draw(&PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))).map_err(err)?;
        area.draw(&Circle::new((x + 12, y), 5, color.filled())).map_err(err)?;
        area.draw(&Text::new(name.to_string(), (x + 32, y - 9), ("sans-serif", 16))).map_err(err)?;
    }
    Ok(())
}

/// Fig. 9 style: success against the Jaccard threshold (at 30 degrees).
pub fn jaccard_sweep_plot(path: &Path, series: &[(String, &BTreeMap<String, f64>)]) -> Result<()> {
    let s: Vec<(String, Vec<(f64, f64)>)> =
        series.iter().map(|(n, m)| (n.clone(), sweep_points(m))).collect();
    sweep_plot(path, "Success vs Jaccard threshold (angle < 30 deg)", "Jaccard threshold", &s, false)
}

/// Fig. 10 style: success against the angle threshold (at Jaccard 0.25), tightening to the right.
pub fn angle_sweep_plot(path: &Path, series: &[(String, &BTreeMap<String, f64>)]) -> Result<()> {
    let s: Vec<(String, Vec<(f64, f64)>)> =
        series.iter().map(|(n, m)| (n.clone(), sweep_points(m))).collect();
    sweep_plot(path, "Success vs angle threshold (Jaccard > 0.25)", "angle threshold (degrees)", &s, true)
}

/// Three panels per epoch: train and validation loss; validation success; learning rate.
pub fn training_curves(path: &Path, history: &[EpochRecord]) -> Result<()> {
    render(path, (W, 3 * H / 2), |root| {
        let panels = root.split_evenly((3, 1));
        let epochs = history.len().max(1) as f64;
        let x_range = 0.5..epochs + 0.5;
        let loss_max = history
            .iter()
            .flat_map(|r| [Some(r.train_loss), r.val_loss])
            .flatten()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.1;
        let mut c = ChartBuilder::on(&panels[0])
            .caption("loss", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(64)
            .build_cartesian_2d(x_range.clone(), 0f64..loss_max)
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc("epoch")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        let train: Vec<(f64, f64)> = history.iter().map(|r| (r.epoch as f64, r.train_loss)).collect();
        let val: Vec<(f64, f64)> =
            history.iter().filter_map(|r| r.val_loss.map(|v| (r.epoch as f64, v))).collect();
        c.draw_series(LineSeries::new(train, PALETTE[0].stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label("train")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[0].stroke_width(2)));
        c.draw_series(LineSeries::new(val, PALETTE[1].stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label("validation")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[1].stroke_width(2)));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;

        let mut c = ChartBuilder::on(&panels[1])
            .caption("validation success (Jaccard > 0.25, angle < 30 deg)", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(64)
            .build_cartesian_2d(x_range.clone(), 0f64..100f64)
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc("epoch")
            .y_desc("%")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        let succ: Vec<(f64, f64)> =
            history.iter().filter_map(|r| r.val_success.map(|v| (r.epoch as f64, 100.0 * v))).collect();
        c.draw_series(LineSeries::new(succ.clone(), PALETTE[2].stroke_width(2)))
            .map_err(|e| e.to_string())?;
        c.draw_series(succ.iter().map(|&p| Circle::new(p, 3, PALETTE[2].filled())))
            .map_err(|e| e.to_string())?;

        let lrs: Vec<f64> = history.iter().map(|r| r.lr).filter(|v| *v > 0.0).collect();
        let (lo, hi) = lrs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() { (lo / 2.0, hi * 2.0) } else { (1e-5, 1e-2) };
        let mut c = ChartBuilder::on(&panels[2])
            .caption("learning rate", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(64)
            .build_cartesian_2d(x_range, (lo..hi).log_scale())
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc("epoch")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        c.draw_series(LineSeries::new(
            history.iter().map(|r| (r.epoch as f64, r.lr)),
            PALETTE[3].stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width and height from a PNG's IHDR chunk.
    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).expect("the plot was written");
        let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().expect("four bytes"));
        (be(16), be(20))
    }

    #[test]
    fn learning_curves_put_their_legend_under_the_chart_and_sweeps_inside() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let curve = |top: f64| (1..=6).map(|e| (e as f64, top * e as f64 / 6.0)).collect::<Vec<_>>();
        let series: Vec<(String, Vec<(f64, f64)>)> =
            (0..5).map(|i| (format!("run {i}"), curve(0.5 + 0.1 * i as f64))).collect();
        let curves = dir.path().join("curves.png");
        learning_curves_plot(&curves, "curves", &series).expect("the curves plot");
        assert_eq!(png_size(&curves), (W, H + legend_strip_px(5)), "three rows of two entries under it");
        assert_eq!(legend_strip_px(5), legend_strip_px(6));
        assert!(legend_strip_px(7) > legend_strip_px(6));
        let sweep = dir.path().join("sweep.png");
        sweep_plot(&sweep, "sweep", "J", &series, false).expect("the sweep plot");
        assert_eq!(png_size(&sweep), (W, H));
    }
}
