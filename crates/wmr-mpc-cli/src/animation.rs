//! `animation.gif`: the robot driving along the reference.
//!
//! Every frame draws, on fixed equal-aspect axes, the reference (dashed),
//! the output point's trail, the MPC's predicted output over its horizon
//! (markers; controllers that predict one), the robot and the simulated
//! time. The robot comes from the scenario's `[robot]` geometry (REP 103:
//! `base_link` at the axle midpoint, x forward, y left): a body outline
//! pointed at its heading, reaching from `1.2 r` behind the axle to
//! `1.2 r` ahead of the centre of mass (`d` ahead of the axle), the two
//! wheels (`2r` long, at `±b`) and the output point.
//!
//! Frames come every `k` control periods, `k` the smallest with
//! `k dt ≥ 0.05 s` (10 to 20 frames per second of simulated time for
//! `dt ≤ 0.05 s`, one frame a step for longer periods), and play in real
//! time. A longer run than [`MAX_FRAMES`] frames gets [`MAX_FRAMES`] frames
//! spread over its whole length, played faster than real time (a note on
//! standard error says so).
//!
//! The GIF has one fixed palette of 64 colours (the figure colours mixed
//! with white, and greys); each frame stores only the rectangle that
//! changed, with unchanged pixels transparent.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use anyhow::{anyhow, Context, Result};
use nalgebra::Vector2;
use wmr_mpc::model::RobotParams;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sim::{Simulation, StepRecord};

use crate::compare::Cell;
use crate::console::errln;
use crate::figures::Capture;
use crate::plot::{Backdrop, Figure, LineKind, Overlay, Series, PALETTE};

/// Most frames of one GIF.
pub const MAX_FRAMES: usize = 1200;
/// Shortest simulated time between frames (s): at most 20 frames/s.
const MIN_INTERVAL: f64 = 0.05;
/// Frame size (pixels).
const SIZE: (u32, u32) = (720, 640);
/// Palette entries; the last one is transparent.
const COLOURS: usize = 64;
/// How long the last frame stays (1/100 s).
const HOLD: u16 = 200;

/// Which steps become frames, and how long each is shown.
#[derive(Debug, Clone)]
pub struct FramePlan {
    /// A frame every `every` steps, from step 0.
    every: usize,
    /// `every` without the frame cap.
    base: usize,
    steps: usize,
    dt: f64,
}

impl FramePlan {
    /// The frames of a run of `steps` control periods of `dt` s.
    pub fn new(steps: usize, dt: f64) -> Self {
        let base = ((MIN_INTERVAL / dt) - 1e-9).ceil().max(1.0) as usize;
        let every = base.max(steps.div_ceil(MAX_FRAMES));
        FramePlan {
            every,
            base,
            steps,
            dt,
        }
    }

    /// Whether `step` is drawn.
    pub fn is_frame(&self, step: usize) -> bool {
        step.is_multiple_of(self.every)
    }

    /// Frame delay in 1/100 s (GIF units).
    fn delay(&self) -> u16 {
        (100.0 * self.base as f64 * self.dt)
            .round()
            .clamp(2.0, 6000.0) as u16
    }

    /// Why the animation is a time lapse, if it is.
    pub fn note(&self) -> Option<String> {
        (self.every > self.base).then(|| {
            format!(
                "animation.gif: the run ({} steps, {:.0} s) needs more than {MAX_FRAMES} frames; \
                 it shows one frame every {:.2} s of simulated time, {:.0}x faster than real time",
                self.steps,
                self.steps as f64 * self.dt,
                self.every as f64 * self.dt,
                self.every as f64 / self.base as f64
            )
        })
    }
}

/// One robot of an animation.
struct Track<'a> {
    records: &'a [StepRecord],
    capture: &'a Capture,
    colour: usize,
    /// Runs of trail samples to draw (indices into `records`).
    kept: Vec<Vec<usize>>,
}

/// Writes `animation.gif` of a run into `dir`.
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    capture: &Capture,
    plan: &FramePlan,
) -> Result<()> {
    write_gif(
        &dir.join("animation.gif"),
        &run_animation(scenario, sim, capture, plan)?,
        plan,
    )
}

/// The animation of one run.
fn run_animation<'a>(
    scenario: &'a Scenario,
    sim: &'a Simulation,
    capture: &'a Capture,
    plan: &FramePlan,
) -> Result<Animation<'a>> {
    let title = format!("{}: {}", scenario.name, scenario.controller.kind.as_str());
    let keys = [
        ("output point", LineKind::Solid, 1),
        ("prediction", LineKind::Points, 2),
    ];
    Animation::new(&title, scenario, &keys, &[(&sim.records, capture, 1)], plan)
}

/// Writes `<scenario>-animation.gif` into `dir`: every controller of the
/// scenario's cells that ran, re-run with its prediction captured (the runs
/// are deterministic).
pub fn write_compare(dir: &Path, scenario: &Scenario, cells: &[Cell]) -> Result<()> {
    let plan = FramePlan::new(scenario.steps(), scenario.controller.mpc.dt);
    if let Some(note) = plan.note() {
        errln!("note: {}-{note}", scenario.name);
    }
    let runs: Vec<(String, Simulation, Capture)> = cells
        .iter()
        .filter(|c| c.scenario == scenario.name && c.metrics.is_some())
        .filter_map(|c| {
            let kind: ControllerKind = c.controller.parse().ok()?;
            let (sim, capture) = rerun(scenario, kind, &plan)?;
            Some((c.controller.clone(), sim, capture))
        })
        .collect();
    let keys: Vec<(&str, LineKind, usize)> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (r.0.as_str(), LineKind::Solid, i + 1))
        .collect();
    let tracks: Vec<_> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (&r.1.records[..], &r.2, i + 1))
        .collect();
    let path = dir.join(format!("{}-animation.gif", scenario.name));
    write_gif(
        &path,
        &Animation::new(&scenario.name, scenario, &keys, &tracks, &plan)?,
        &plan,
    )
}

/// Runs `kind` on `scenario` capturing the frames' predictions; `None` if
/// it cannot run or panics.
fn rerun(
    scenario: &Scenario,
    kind: ControllerKind,
    plan: &FramePlan,
) -> Option<(Simulation, Capture)> {
    catch_unwind(AssertUnwindSafe(|| {
        let mut tracker = scenario.tracker_for(kind).ok()?;
        let closed_loop = scenario.closed_loop().ok()?;
        let mut capture = Capture::new(scenario.steps(), scenario.controller.mpc.dt, false);
        capture.frames = Some(plan.clone());
        let sim = closed_loop.run_with(&mut tracker, |view| capture.observe(view.prediction));
        Some((sim, capture))
    }))
    .ok()
    .flatten()
}

/// Corners of the robot's parts at a step: body, right wheel, left wheel.
fn robot(record: &StepRecord, robot: &RobotParams) -> [Vec<(f64, f64)>; 3] {
    let (xc, yc, phi) = (record.state.q[0], record.state.q[1], record.state.q[2]);
    let (c, s) = (phi.cos(), phi.sin());
    // base_link (x forward, y left) to world.
    let at = |x: f64, y: f64| {
        (
            xc + (x - robot.d) * c - y * s,
            yc + (x - robot.d) * s + y * c,
        )
    };
    let (b, r) = (robot.b, robot.r);
    let (rear, front, half) = (
        -1.2 * r,
        robot.d.max(0.0) + 1.2 * r,
        (b - 0.5 * r).max(0.5 * b),
    );
    let body = vec![
        at(rear, -half),
        at(front, -half),
        at(front + 0.35 * half, 0.0),
        at(front, half),
        at(rear, half),
    ];
    let wheel = |y: f64| {
        vec![
            at(-r, y - 0.2 * r),
            at(r, y - 0.2 * r),
            at(r, y + 0.2 * r),
            at(-r, y + 0.2 * r),
        ]
    };
    [body, wheel(-b), wheel(b)]
}

/// How far the robot reaches from its centre of mass (m).
fn reach(robot: &RobotParams) -> f64 {
    let long = (robot.d.abs() + 1.6 * robot.r).max(robot.d.abs() + 0.35 * robot.b + 1.2 * robot.r);
    long.hypot(robot.b + 0.2 * robot.r)
}

/// An animation ready to render: the backdrop, the robots, the frames.
struct Animation<'a> {
    backdrop: Backdrop,
    tracks: Vec<Track<'a>>,
    scenario: &'a Scenario,
    /// The step of each frame.
    steps: Vec<usize>,
}

impl<'a> Animation<'a> {
    fn new(
        title: &str,
        scenario: &'a Scenario,
        keys: &[(&str, LineKind, usize)],
        tracks: &[(&'a [StepRecord], &'a Capture, usize)],
        plan: &FramePlan,
    ) -> Result<Self> {
        let first = tracks
            .iter()
            .map(|t| t.0)
            .find(|r| !r.is_empty())
            .unwrap_or(&[]);
        let (xr, yr): (Vec<f64>, Vec<f64>) = first
            .iter()
            .map(|s| (s.reference[0], s.reference[1]))
            .unzip();
        let fig = Figure {
            title,
            x_label: "x (m)",
            y_label: "y (m)",
            series: vec![Series::dashed("reference", &xr, &yr)],
            equal_aspect: true,
        };
        let trail = |r: &[StepRecord]| {
            r.iter()
                .map(|s| (s.point[0], s.point[1]))
                .collect::<Vec<_>>()
        };
        // The axes hold, and the legend avoids, the trails and the robot's
        // reach around its centre of mass.
        let extent = reach(&scenario.robot);
        let mut bounds: Vec<Vec<(f64, f64)>> = tracks.iter().map(|t| trail(t.0)).collect();
        for t in tracks {
            for (dx, dy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let shifted =
                    t.0.iter()
                        .map(|s| (s.state.q[0] + dx * extent, s.state.q[1] + dy * extent));
                bounds.push(shifted.collect());
            }
        }
        let backdrop = Backdrop::new(&fig, keys, bounds, SIZE)?;
        let tracks = tracks
            .iter()
            .map(|&(records, capture, colour)| Track {
                records,
                capture,
                colour,
                kept: backdrop.keep(&trail(records)),
            })
            .collect::<Vec<_>>();
        let n = tracks.iter().map(|t| t.records.len()).max().unwrap_or(0);
        let steps = (0..n).filter(|&k| plan.is_frame(k)).collect();
        Ok(Animation {
            backdrop,
            tracks,
            scenario,
            steps,
        })
    }

    /// RGB pixels of frame `n`.
    fn rgb(&self, n: usize) -> Result<Vec<u8>> {
        self.backdrop
            .frame(&frame(&self.tracks, self.steps[n], self.scenario))
    }
}

fn write_gif(path: &Path, anim: &Animation, plan: &FramePlan) -> Result<()> {
    let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let write = || -> Result<()> {
        let mut gif = Gif::new(BufWriter::new(file), SIZE)?;
        for n in 0..anim.steps.len() {
            let delay = if n + 1 == anim.steps.len() {
                HOLD
            } else {
                plan.delay()
            };
            gif.push(&anim.rgb(n)?, delay)?;
        }
        gif.finish()
    };
    write().with_context(|| format!("writing {}", path.display()))
}

/// What frame `k` draws over the backdrop.
fn frame(tracks: &[Track], k: usize, scenario: &Scenario) -> Overlay {
    let mut o = Overlay::default();
    let mut t = 0.0;
    for track in tracks {
        let Some(last) = track.records.len().checked_sub(1) else {
            continue;
        };
        let k = k.min(last);
        let rec = &track.records[k];
        t = f64::max(t, rec.t);
        let point = |i: usize| (track.records[i].point[0], track.records[i].point[1]);
        for run in &track.kept {
            let mut pts: Vec<(f64, f64)> = run
                .iter()
                .take_while(|&&i| i <= k)
                .map(|&i| point(i))
                .collect();
            // The stroke under way ends at the robot.
            if !pts.is_empty() && run.last().is_some_and(|&i| i > k) {
                pts.push(point(k));
            }
            if pts.len() > 1 {
                o.lines.push((track.colour, LineKind::Solid, pts));
            }
        }
        let single = tracks.len() == 1;
        let pred_colour = if single { 2 } else { track.colour };
        if let Some(p) = track.capture.prediction(k) {
            o.lines.push((
                pred_colour,
                LineKind::Points,
                p.iter().map(|v: &Vector2<f64>| (v[0], v[1])).collect(),
            ));
        }
        let [body, right, left] = robot(rec, &scenario.robot);
        let outline = if single { 6 } else { track.colour };
        o.shapes
            .push((outline, if single { 0.12 } else { 0.3 }, body));
        o.shapes.push((6, 1.0, right));
        o.shapes.push((6, 1.0, left));
        o.lines
            .push((track.colour, LineKind::Points, vec![point(k)]));
    }
    o.stamp = format!("t = {t:.2} s");
    o
}

/// A GIF written frame by frame with a fixed palette.
struct Gif<W: Write> {
    encoder: gif::Encoder<W>,
    palette: Vec<[u8; 3]>,
    /// Palette index by 24-bit colour (`u8::MAX`: not looked up yet).
    nearest: Vec<u8>,
    previous: Option<Vec<u8>>,
    size: (usize, usize),
}

impl<W: Write> Gif<W> {
    fn new(out: W, (w, h): (u32, u32)) -> Result<Self> {
        let mut palette = vec![[255u8; 3]];
        let tinted = PALETTE.iter().map(|c| [c.0, c.1, c.2]).chain([[0x1a; 3]]);
        for c in tinted {
            for tint in [1.0, 0.75, 0.5, 0.25, 0.125] {
                palette.push(c.map(|v| (255.0 - tint * (255.0 - f64::from(v))).round() as u8));
            }
        }
        palette.extend((0..COLOURS - 1 - palette.len()).map(|i| [(i * 255 / 16) as u8; 3]));
        palette.push([255, 255, 255]);
        let flat: Vec<u8> = palette.iter().flatten().copied().collect();
        let mut encoder = gif::Encoder::new(out, w as u16, h as u16, &flat)?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        palette.pop();
        Ok(Gif {
            encoder,
            palette,
            nearest: vec![u8::MAX; 1 << 24],
            previous: None,
            size: (w as usize, h as usize),
        })
    }

    /// The palette index nearest to `c`.
    fn index(&mut self, c: [u8; 3]) -> u8 {
        let key = usize::from(c[0]) << 16 | usize::from(c[1]) << 8 | usize::from(c[2]);
        if self.nearest[key] == u8::MAX {
            let d = |p: &[u8; 3]| {
                (0..3)
                    .map(|i| (i32::from(p[i]) - i32::from(c[i])).pow(2))
                    .sum::<i32>()
            };
            let best = (0..self.palette.len()).min_by_key(|&i| d(&self.palette[i]));
            self.nearest[key] = best.unwrap_or(0) as u8;
        }
        self.nearest[key]
    }

    /// Adds a frame of RGB pixels shown for `delay` 1/100 s: the rectangle
    /// that changed, unchanged pixels transparent.
    fn push(&mut self, rgb: &[u8], delay: u16) -> Result<()> {
        let (w, h) = self.size;
        let indices: Vec<u8> = rgb
            .chunks_exact(3)
            .map(|p| self.index([p[0], p[1], p[2]]))
            .collect();
        let clear = (COLOURS - 1) as u8;
        let (mut x0, mut y0, mut x1, mut y1) = (0, 0, w, h);
        let buffer = match &self.previous {
            None => indices.clone(),
            Some(prev) => {
                // The rectangle of changed pixels, found row by row (1 x 1
                // at the corner if none changed).
                let mut seen: Option<(usize, usize, usize, usize)> = None;
                let rows = indices.chunks_exact(w).zip(prev.chunks_exact(w));
                for (y, (now, before)) in rows.enumerate() {
                    let differs = |(a, b): (&u8, &u8)| a != b;
                    let Some(first) = now.iter().zip(before).position(differs) else {
                        continue;
                    };
                    let last = now.iter().zip(before).rposition(differs);
                    let end = last.unwrap_or(first) + 1;
                    let (a, b, top) =
                        seen.map_or((first, end, y), |s| (s.0.min(first), s.1.max(end), s.2));
                    seen = Some((a, b, top, y + 1));
                }
                (x0, x1, y0, y1) = seen.unwrap_or((0, 1, 0, 1));
                let changed = |i: usize| indices[i] != prev[i];
                (y0..y1)
                    .flat_map(|y| (x0..x1).map(move |x| y * w + x))
                    .map(|i| if changed(i) { indices[i] } else { clear })
                    .collect()
            }
        };
        let frame = gif::Frame {
            delay,
            dispose: gif::DisposalMethod::Keep,
            transparent: self.previous.is_some().then_some(clear),
            left: x0 as u16,
            top: y0 as u16,
            width: (x1 - x0) as u16,
            height: (y1 - y0) as u16,
            buffer: buffer.into(),
            ..gif::Frame::default()
        };
        self.encoder.write_frame(&frame)?;
        self.previous = Some(indices);
        Ok(())
    }

    fn finish(self) -> Result<()> {
        let mut out = self.encoder.into_inner().map_err(|e| anyhow!("{e}"))?;
        out.flush().map_err(Into::into)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_plan() {
        let plan = |steps, dt| FramePlan::new(steps, dt);
        let (p, q, r) = (plan(600, 0.05), plan(3000, 0.01), plan(1000, 0.03));
        assert_eq!((p.every, p.delay()), (1, 5));
        assert_eq!((q.every, q.delay()), (5, 5));
        assert_eq!((r.every, r.delay()), (2, 6));
        assert_eq!((plan(100, 0.2).every, plan(100, 0.2).delay()), (1, 20));
        assert!(p.note().is_none());
        // 10⁶ steps: 1200 frames over the whole run, said so.
        let long = plan(1_000_000, 0.05);
        assert_eq!(long.every, 834);
        assert_eq!((0..1_000_000).filter(|&k| long.is_frame(k)).count(), 1200);
        let note = long.note().unwrap();
        assert!(note.contains("834x faster"), "{note}");
    }

    #[test]
    fn capture_keeps_only_the_drawn_steps() {
        let outputs = [Vector2::new(1.0, 2.0); 11];
        let inputs = [Vector2::zeros(); 10];
        let mut c = Capture::new(1000, 0.01, true);
        for k in 0..1000 {
            let p = wmr_mpc::control::Prediction {
                t0: k as f64 * 0.01,
                dt: 0.01,
                outputs: &outputs,
                inputs: &inputs,
            };
            c.observe(Some(p));
        }
        let frames = c.frames.as_ref().unwrap();
        let kept = (0..1000).filter(|&k| c.prediction(k).is_some()).count();
        // 200 frames (every 5th step), and the horizon figure's instants
        // 0, 250, 500 and 750 are frames too.
        assert_eq!(kept, 200, "{frames:?}");
    }

    /// A GIF decoded by the gif crate's decoder, frames composited.
    fn decode(path: &Path) -> (Vec<Vec<u8>>, Vec<u16>) {
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::Indexed);
        let mut d = opts.read_info(File::open(path).unwrap()).unwrap();
        let (w, h) = (usize::from(d.width()), usize::from(d.height()));
        assert_eq!((w as u32, h as u32), SIZE);
        let mut canvas = vec![0u8; w * h];
        let (mut frames, mut delays) = (Vec::new(), Vec::new());
        while let Some(f) = d.read_next_frame().unwrap() {
            let (l, t, fw) = (
                usize::from(f.left),
                usize::from(f.top),
                usize::from(f.width),
            );
            for (i, &v) in f.buffer.iter().enumerate() {
                if Some(v) != f.transparent {
                    canvas[(t + i / fw) * w + l + i % fw] = v;
                }
            }
            frames.push(canvas.clone());
            delays.push(f.delay);
        }
        (frames, delays)
    }

    #[test]
    fn gif_frames_are_what_was_drawn() {
        let mut scenario = Scenario::preset("paper-circle").unwrap();
        scenario.duration = 3.0;
        let mut tracker = scenario.tracker().unwrap();
        let steps = scenario.steps();
        let mut capture = Capture::new(steps, scenario.controller.mpc.dt, true);
        let sim = scenario
            .closed_loop()
            .unwrap()
            .run_with(&mut tracker, |view| capture.observe(view.prediction));
        let dir = std::env::temp_dir().join(format!("wmr-mpc-anim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plan = capture.frames.clone().unwrap();
        write_run(&dir, &scenario, &sim, &capture, &plan).unwrap();
        let path = dir.join("animation.gif");
        let (frames, delays) = decode(&path);
        assert_eq!(frames.len(), 60);
        assert!(delays[..59].iter().all(|&d| d == 5) && delays[59] == HOLD);
        // Every composited frame equals its rendering, quantized.
        let anim = run_animation(&scenario, &sim, &capture, &plan).unwrap();
        let mut gif = Gif::new(std::io::sink(), SIZE).unwrap();
        for n in [0, 1, 30, 59] {
            let rgb = anim.rgb(n).unwrap();
            let want: Vec<u8> = rgb
                .chunks_exact(3)
                .map(|p| gif.index([p[0], p[1], p[2]]))
                .collect();
            let differ = want.iter().zip(&frames[n]).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "frame {n}: {differ} pixels differ");
            if let Ok(dir) = std::env::var("WMR_MPC_FRAMES") {
                let p = Path::new(&dir).join(format!("frame{n}.png"));
                let mut f = plotters::backend::BitMapBackend::new(&p, SIZE);
                plotters::backend::DrawingBackend::blit_bitmap(&mut f, (0, 0), SIZE, &rgb).unwrap();
            }
        }
        assert!(std::fs::metadata(&path).unwrap().len() < 400_000);
        std::fs::remove_dir_all(&dir).ok();
    }
}
