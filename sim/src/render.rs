//! Recording one episode, exporting it as JSON, and drawing it as SVG.
//!
//! The picture has two panels sharing the x axis: top-down (x–y) and side (x–z). UAVs
//! starting west are blue, east-starting orange; pillars grey; ball paths light grey;
//! crashes are red crosses, arrivals green dots.

use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::env::{Env, UavStatus};

/// One recorded step.
#[derive(Clone, Debug, Serialize)]
pub struct Frame {
    /// Step index (0 = after the reset).
    pub step: u32,
    /// UAV centres, metres; `None` once a UAV has left the world.
    pub uavs: Vec<Option<[f32; 3]>>,
    /// Ball centres, metres.
    pub balls: Vec<[f32; 3]>,
}

/// Something that happened to a UAV.
#[derive(Clone, Debug, Serialize)]
pub struct TrajectoryEvent {
    /// Step it happened in.
    pub step: u32,
    /// The UAV.
    pub uav: usize,
    /// `"uav_collision"`, `"obstacle_collision"`, `"uav_and_obstacle_collision"` or `"arrived"`.
    pub kind: &'static str,
    /// Where, metres.
    pub pos_m: [f32; 3],
}

/// A whole episode, for plotting and export.
#[derive(Clone, Debug, Serialize)]
pub struct Trajectory {
    /// Scenario name.
    pub scenario: String,
    /// Episode seed.
    pub seed: u64,
    /// Swarm size.
    pub n_uavs: usize,
    /// Step length, seconds.
    pub dt_s: f32,
    /// Corridor lower corner, metres.
    pub corridor_min_m: [f32; 3],
    /// Corridor upper corner, metres.
    pub corridor_max_m: [f32; 3],
    /// Pillar axes `[x, y]`, metres.
    pub pillars: Vec<[f32; 2]>,
    /// Pillar radius, metres.
    pub pillar_radius_m: f32,
    /// Ball radius, metres.
    pub ball_radius_m: f32,
    /// Goals, metres.
    pub goals: Vec<[f32; 3]>,
    /// Every step.
    pub frames: Vec<Frame>,
    /// Crashes and arrivals in step order.
    pub events: Vec<TrajectoryEvent>,
}

/// Why a picture or an export could not be written.
#[derive(Debug)]
#[non_exhaustive]
pub enum RenderError {
    /// Writing the file failed.
    Io(std::io::Error),
    /// Drawing failed (plotters' message).
    Draw(String),
    /// Serialising failed.
    Json(serde_json::Error),
    /// Nothing was recorded.
    Empty,
}

impl core::fmt::Display for RenderError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RenderError::Io(e) => write!(f, "cannot write: {e}"),
            RenderError::Draw(e) => write!(f, "cannot draw: {e}"),
            RenderError::Json(e) => write!(f, "cannot serialise: {e}"),
            RenderError::Empty => f.write_str("the trajectory holds no frames"),
        }
    }
}

impl std::error::Error for RenderError {}

impl From<std::io::Error> for RenderError {
    fn from(e: std::io::Error) -> Self {
        RenderError::Io(e)
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Draw(e.to_string())
}

impl Trajectory {
    /// An empty trajectory for `env`'s current episode; call [`Trajectory::record`] after the
    /// reset and after every step (e.g. as `run_episode`'s `on_step`).
    pub fn new(env: &Env) -> Self {
        let c = env.config();
        Trajectory {
            scenario: c.name.to_string(),
            seed: env.seed(),
            n_uavs: env.n_uavs(),
            dt_s: c.dt_s,
            corridor_min_m: c.corridor_min_m,
            corridor_max_m: c.corridor_max_m,
            pillars: env.pillars().to_vec(),
            pillar_radius_m: c.pillar_radius_m,
            ball_radius_m: c.ball_radius_m,
            goals: env.goals().to_vec(),
            frames: Vec::new(),
            events: Vec::new(),
        }
    }

    /// Appends `env`'s current state; a UAV that left since the last frame gets an event.
    pub fn record(&mut self, env: &Env) {
        if self.frames.is_empty() {
            // First frame: take the episode's world (the recorder may be built before reset).
            self.seed = env.seed();
            self.pillars = env.pillars().to_vec();
            self.goals = env.goals().to_vec();
        }
        let step = env.step_count();
        let uavs: Vec<Option<[f32; 3]>> = (0..env.n_uavs())
            .map(|i| env.alive()[i].then(|| env.positions()[i]))
            .collect();
        if let Some(prev) = self.frames.last() {
            for (i, (was, now)) in prev.uavs.iter().zip(&uavs).enumerate() {
                if was.is_some() && now.is_none() {
                    let r = env.records()[i];
                    let kind = match (r.status, r.uav_collision, r.obstacle_collision) {
                        (UavStatus::Arrived, _, _) => "arrived",
                        (_, true, true) => "uav_and_obstacle_collision",
                        (_, true, false) => "uav_collision",
                        _ => "obstacle_collision",
                    };
                    self.events.push(TrajectoryEvent {
                        step,
                        uav: i,
                        kind,
                        pos_m: env.positions()[i],
                    });
                }
            }
        }
        self.frames.push(Frame {
            step,
            uavs,
            balls: env.balls().iter().map(|b| b.pos_m).collect(),
        });
    }

    /// Writes the trajectory as JSON.
    pub fn write_json(&self, path: &Path) -> Result<(), RenderError> {
        let s = serde_json::to_string(self).map_err(RenderError::Json)?;
        std::fs::write(path, s)?;
        Ok(())
    }

    /// Path of UAV `i` as a polyline of (a, b) coordinates (axes `a`, `b`).
    fn path(&self, i: usize, a: usize, b: usize) -> Vec<(f64, f64)> {
        self.frames
            .iter()
            .filter_map(|f| f.uavs[i].map(|p| (f64::from(p[a]), f64::from(p[b]))))
            .collect()
    }

    /// Draws the top-down and side views into an SVG file.
    pub fn write_svg(&self, path: &Path) -> Result<(), RenderError> {
        if self.frames.is_empty() {
            return Err(RenderError::Empty);
        }
        let root = SVGBackend::new(path, (1600, 1000)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (top, side) = root.split_vertically(620);
        let title = format!(
            "{} — {} UAVs, seed {}, {} steps",
            self.scenario,
            self.n_uavs,
            self.seed,
            self.frames.len() - 1
        );
        self.panel(&top, 1, &format!("{title}: top view (x–y)"))?;
        self.panel(&side, 2, "side view (x–z)")?;
        root.present().map_err(draw_err)?;
        Ok(())
    }

    /// One panel: x against axis `b` (1 = y, 2 = z).
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        b: usize,
        caption: &str,
    ) -> Result<(), RenderError>
    where
        DB::ErrorType: 'static,
    {
        let (lo, hi) = (self.corridor_min_m, self.corridor_max_m);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(
                f64::from(lo[0])..f64::from(hi[0]),
                f64::from(lo[b])..f64::from(hi[b]),
            )
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc(if b == 1 { "y (m)" } else { "z (m)" })
            .light_line_style(WHITE)
            .draw()
            .map_err(draw_err)?;

        let grey = RGBColor(150, 150, 150);
        let r_p = f64::from(self.pillar_radius_m);
        for p in &self.pillars {
            let (x, y) = (f64::from(p[0]), f64::from(p[1]));
            let shape: Vec<(f64, f64)> = if b == 1 {
                (0..24)
                    .map(|k| {
                        let a = k as f64 / 24.0 * std::f64::consts::TAU;
                        (x + r_p * a.cos(), y + r_p * a.sin())
                    })
                    .collect()
            } else {
                let (z0, z1) = (f64::from(lo[2]), f64::from(hi[2]));
                vec![(x - r_p, z0), (x + r_p, z0), (x + r_p, z1), (x - r_p, z1)]
            };
            chart
                .draw_series(std::iter::once(Polygon::new(shape, grey.mix(0.5).filled())))
                .map_err(draw_err)?;
        }
        let n_balls = self.frames[0].balls.len();
        for k in 0..n_balls {
            let pts = self
                .frames
                .iter()
                .map(|f| (f64::from(f.balls[k][0]), f64::from(f.balls[k][b])));
            chart
                .draw_series(LineSeries::new(
                    pts,
                    RGBColor(200, 200, 200).stroke_width(3),
                ))
                .map_err(draw_err)?;
        }
        let west = RGBColor(31, 119, 180);
        let east = RGBColor(255, 127, 14);
        for i in 0..self.n_uavs {
            let color = if i % 2 == 0 { west } else { east };
            chart
                .draw_series(LineSeries::new(self.path(i, 0, b), color.stroke_width(1)))
                .map_err(draw_err)?;
        }
        let at = |p: [f32; 3]| (f64::from(p[0]), f64::from(p[b]));
        chart
            .draw_series(self.events.iter().map(|e| {
                if e.kind == "arrived" {
                    Circle::new(at(e.pos_m), 3, GREEN.filled()).into_dyn()
                } else {
                    Cross::new(at(e.pos_m), 6, RED.stroke_width(2)).into_dyn()
                }
            }))
            .map_err(draw_err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::Straight;
    use crate::{run_episode, ScenarioConfig};

    #[test]
    fn an_episode_renders_and_exports() {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), 8).unwrap();
        let mut traj = Trajectory::new(&env);
        let ep = run_episode(&mut env, &mut Straight, 2, |e| traj.record(e));
        assert_eq!(traj.frames.len() as u32, ep.steps + 1);
        // Every UAV leaves (straight never times out here) and gets exactly one event.
        assert_eq!(traj.events.len(), 8);
        let crashes = traj.events.iter().filter(|e| e.kind != "arrived").count();
        assert_eq!(crashes, ep.uavs.iter().filter(|u| !u.arrived).count());

        let dir = std::env::temp_dir().join(format!("dsrnet-sim-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let svg = dir.join("ep.svg");
        traj.write_svg(&svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("top view") && text.contains("side view")
        );
        let json = dir.join("ep.json");
        traj.write_json(&json).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["n_uavs"], 8);
        assert_eq!(v["frames"].as_array().unwrap().len(), traj.frames.len());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
