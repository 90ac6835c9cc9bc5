//! Learning curves of the transfer study: greedy validation success against env steps, read
//! from each run's `eval.csv`, with one run's figures (jumpstart, env steps to a threshold,
//! final success; [`super::summary`] reduces them over seeds) and drawn as one SVG per swarm
//! size, transfer against scratch.

use std::path::Path;

use anyhow::{anyhow, bail, Context};
use plotters::prelude::*;

use crate::figures::{draw_err, finish_plot};

/// One run's curve: (env steps, success) per evaluation, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Evaluation points.
    pub points: Vec<(u64, f64)>,
}

impl Curve {
    /// Reads `eval.csv` of a run directory (columns `env_steps` and `eval/success`).
    pub fn read(run_dir: &Path) -> anyhow::Result<Curve> {
        let path = run_dir.join("eval.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| *h == name)
                .ok_or_else(|| anyhow!("{} has no `{name}` column", path.display()))
        };
        let (c_steps, c_success) = (col("env_steps")?, col("eval/success")?);
        let mut points = Vec::new();
        for (k, line) in lines.enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            let get = |c: usize| {
                f.get(c)
                    .ok_or_else(|| anyhow!("{} row {} is short", path.display(), k + 2))
            };
            let steps: u64 = get(c_steps)?.parse().context("env_steps")?;
            let success: f64 = get(c_success)?.parse().context("eval/success")?;
            points.push((steps, success));
        }
        if points.is_empty() {
            bail!("{} has no evaluations", path.display());
        }
        Ok(Curve { points })
    }

    /// Success of the untrained (or just transferred) policy: the step-0 evaluation.
    pub fn jumpstart(&self) -> f64 {
        self.points[0].1
    }

    /// Env steps of the first evaluation at or above `threshold`; `None` if never.
    pub fn steps_to(&self, threshold: f64) -> Option<u64> {
        self.points
            .iter()
            .find(|&&(_, s)| s >= threshold)
            .map(|&(t, _)| t)
    }

    /// Success at the last evaluation.
    pub fn final_success(&self) -> f64 {
        self.points[self.points.len() - 1].1
    }
}

/// Mean and spread of a figure over seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// Over `values` (`None` when empty).
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        Some(Spread {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// The seeds' curves sampled at evaluation index k (runs evaluate every `eval_every` steps,
/// each a few steps late because evaluation waits for an episode to end): (nominal steps,
/// spread of success) for every index all runs reached.
pub fn band(curves: &[Curve], eval_every: u64) -> Vec<(u64, Spread)> {
    let len = curves.iter().map(|c| c.points.len()).min().unwrap_or(0);
    (0..len)
        .filter_map(|k| {
            let v: Vec<f64> = curves.iter().map(|c| c.points[k].1).collect();
            Spread::of(&v).map(|s| (k as u64 * eval_every, s))
        })
        .collect()
}

/// Transfer blue, scratch orange, then more.
const PALETTE: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

/// Draws learning curves: per labelled group of runs, the mean over its seeds as a line and
/// min–max over seeds as a shaded band; the threshold as a dashed line.
pub fn plot_curves(
    path: &Path,
    caption: &str,
    groups: &[(&str, &[Curve])],
    eval_every: u64,
    threshold: f64,
) -> anyhow::Result<()> {
    let bands: Vec<Vec<(u64, Spread)>> = groups.iter().map(|(_, c)| band(c, eval_every)).collect();
    let x_max = bands
        .iter()
        .flatten()
        .map(|&(t, _)| t)
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max, 0.0f64..1.02)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("env steps")
        .y_desc("greedy validation success (mean, min–max over seeds)")
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(DashedLineSeries::new(
            vec![(0.0, threshold), (x_max, threshold)],
            6,
            4,
            BLACK.mix(0.6).stroke_width(1),
        ))
        .map_err(draw_err)?;
    for (k, ((label, _), b)) in groups.iter().zip(&bands).enumerate() {
        if b.is_empty() {
            continue;
        }
        let color = PALETTE[k % PALETTE.len()];
        let upper = b.iter().map(|&(t, s)| (t as f64, s.max));
        let lower = b.iter().rev().map(|&(t, s)| (t as f64, s.min));
        chart
            .draw_series(std::iter::once(Polygon::new(
                upper.chain(lower).collect::<Vec<_>>(),
                color.mix(0.18).filled(),
            )))
            .map_err(draw_err)?;
        chart
            .draw_series(LineSeries::new(
                b.iter().map(|&(t, s)| (t as f64, s.mean)),
                color.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label(*label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    finish_plot(&mut chart, &root, SeriesLabelPosition::LowerRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_figures() {
        let c = Curve {
            points: vec![(0, 0.3), (1005, 0.7), (2010, 0.85), (3002, 0.75)],
        };
        assert_eq!(c.jumpstart(), 0.3);
        assert_eq!(c.steps_to(0.8), Some(2010));
        assert_eq!(c.steps_to(0.9), None);
        assert_eq!(c.final_success(), 0.75);
        let d = Curve {
            points: vec![(0, 0.1), (1001, 0.9)],
        };
        let b = band(&[c, d], 1000);
        assert_eq!(b.len(), 2);
        assert_eq!(b[1].0, 1000);
        assert!((b[1].1.mean - 0.8).abs() < 1e-12);
        assert_eq!((b[1].1.min, b[1].1.max), (0.7, 0.9));
    }

    #[test]
    fn reads_the_trainers_eval_csv() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("eval.csv"),
            "env_steps,episodes,updates,eval/success,eval/success_lo\n0,0,0,0.25,0.1\n512,3,9,0.5,0.3\n",
        )
        .unwrap();
        let c = Curve::read(dir.path()).unwrap();
        assert_eq!(c.points, vec![(0, 0.25), (512, 0.5)]);
        std::fs::write(dir.path().join("eval.csv"), "env_steps,x\n0,1\n").unwrap();
        assert!(Curve::read(dir.path()).is_err());
    }
}
