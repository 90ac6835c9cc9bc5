//! The benchmark's metric plots: a metric against swarm size, one line per
//! policy, Wilson 95 % intervals as error bars.
use std::path::Path;

use anyhow::{anyhow, Context};
use dsrnet_sim::{Metrics, Proportion};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// The metrics of one named policy (controller or model file) at several swarm sizes.
struct PolicyResults<'a> {
    name: &'a str,
    by_size: Vec<&'a Metrics>,
}

/// Groups `(policy, metrics)` rows by policy, keeping first-seen order, sizes ascending.
fn group(rows: &[(String, Metrics)]) -> Vec<PolicyResults<'_>> {
    let mut out: Vec<PolicyResults<'_>> = Vec::new();
    for (name, m) in rows {
        match out.iter_mut().find(|r| r.name == name) {
            Some(r) => r.by_size.push(m),
            None => out.push(PolicyResults {
                name,
                by_size: vec![m],
            }),
        }
    }
    for r in &mut out {
        r.by_size.sort_by_key(|m| m.n_uavs);
    }
    out
}

/// A metric the figures can show.
#[derive(Clone, Copy, Debug)]
pub struct MetricView {
    /// File stem and axis label, e.g. `uav_uav_safe`.
    pub name: &'static str,
    /// Reads the proportion from the metrics.
    pub get: fn(&Metrics) -> &Proportion,
}

/// The three plotted metrics: UAV–UAV safety, obstacle safety and success.
pub const METRIC_PLOTS: [MetricView; 3] = [
    MetricView {
        name: "uav_uav_safe",
        get: |m| &m.uav_uav_safe,
    },
    MetricView {
        name: "uav_obstacle_safe",
        get: |m| &m.uav_obstacle_safe,
    },
    MetricView {
        name: "success",
        get: |m| &m.success,
    },
];

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Writes `<dir>/<metric>.svg` for every metric of [`METRIC_PLOTS`]; returns the paths.
pub fn write_metric_plots(rows: &[(String, Metrics)], dir: &Path) -> anyhow::Result<Vec<String>> {
    let results = group(rows);
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut paths = Vec::new();
    for view in METRIC_PLOTS {
        let path = dir.join(format!("{}.svg", view.name));
        plot_metric(&results, view, &path)
            .with_context(|| format!("drawing {}", path.display()))?;
        paths.push(path.display().to_string());
    }
    Ok(paths)
}

/// A plotting error as an `anyhow` error.
pub fn draw_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// The end every plot shares: the legend at `position`, then the file written.
pub fn finish_plot<'a, 'f: 'a>(
    chart: &mut ChartContext<'a, SVGBackend<'f>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    root: &DrawingArea<SVGBackend<'f>, plotters::coord::Shift>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)
}

/// Swarm sizes are drawn on a log2 axis: 2, 4, 8, 16, 32 evenly spaced.
fn log2(n: usize) -> f64 {
    (n as f64).log2()
}

fn plot_metric(results: &[PolicyResults<'_>], view: MetricView, path: &Path) -> anyhow::Result<()> {
    let sizes: Vec<usize> = results
        .iter()
        .flat_map(|r| r.by_size.iter().map(|m| m.n_uavs))
        .collect();
    let (lo, hi) = match (sizes.iter().min(), sizes.iter().max()) {
        (Some(&lo), Some(&hi)) => (log2(lo) - 0.3, log2(hi) + 0.3),
        _ => return Err(anyhow!("no results to plot")),
    };
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("pathway-v1: {} vs swarm size (95% Wilson)", view.name),
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, 0.0f64..1.02)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("UAVs in the swarm")
        .y_desc(view.name)
        .x_label_formatter(&|x| format!("{:.0}", 2f64.powf(*x)))
        .x_labels(8)
        .draw()
        .map_err(draw_err)?;
    for (k, r) in results.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = r
            .by_size
            .iter()
            .map(|m| (log2(m.n_uavs), (view.get)(m).value))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(draw_err)?
            .label(r.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(draw_err)?;
        chart
            .draw_series(r.by_size.iter().map(|m| {
                let p = (view.get)(m);
                ErrorBar::new_vertical(log2(m.n_uavs), p.low, p.value, p.high, color, 8)
            }))
            .map_err(draw_err)?;
    }
    finish_plot(&mut chart, &root, SeriesLabelPosition::LowerLeft)
}
