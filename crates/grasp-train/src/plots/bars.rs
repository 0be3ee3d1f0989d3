//! Bar charts: one bar per configuration (the paper's fig. 11) and histograms side by side. Kept
//! apart from the line plots of `plots.rs`, whose legend and axes code they do not share.
use super::{render, H, PALETTE, W};
use crate::error::Result;
use plotters::prelude::*;
use std::path::Path;

/// Fig. 11 style: one bar per configuration (rates in 0..1), with an optional error bar each.
pub fn bar_plot(path: &Path, title: &str, bars: &[(String, f64, Option<f64>)]) -> Result<()> {
    let n = bars.len().max(1);
    render(path, (W.max(120 * n as u32), H), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d((0..n).into_segmented(), 0f64..100f64)
            .map_err(|e| e.to_string())?;
        let names: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc("success rate (%)")
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (_, rate, spread)) in bars.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(SegmentValue::Exact(i), 0.0), (SegmentValue::Exact(i + 1), 100.0 * rate)],
                    color.mix(0.8).filled(),
                )))
                .map_err(|e| e.to_string())?;
            if let Some(s) = spread {
                let (a, b) = (100.0 * (rate - s), 100.0 * (rate + s));
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(SegmentValue::CenterOf(i), a), (SegmentValue::CenterOf(i), b)],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    })
}

/// Histograms of several sets side by side (each a fraction per bin over `[lo, hi]`), e.g. a real
/// data set's grasp sizes beside the synthetic generator's.
pub fn histograms_plot(
    path: &Path,
    title: &str,
    x_desc: &str,
    (lo, hi): (f64, f64),
    series: &[(String, Vec<f64>)],
) -> Result<()> {
    let bins = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(1);
    let top = series.iter().flat_map(|s| s.1.iter().copied()).fold(0.0f64, f64::max).max(1e-6) * 1.1;
    let step = (hi - lo) / bins as f64;
    render(path, (W, H), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, 0f64..top)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("fraction")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| e.to_string())?;
        let width = step / series.len().max(1) as f64;
        for (k, (name, h)) in series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(h.iter().enumerate().map(|(i, &f)| {
                    let x0 = lo + i as f64 * step + k as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.9, f)], color.mix(0.8).filled())
                }))
                .map_err(|e| e.to_string())?
                .label(name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| e.to_string())
    })
}
