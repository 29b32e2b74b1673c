//! `brids fake-lab`: the simulator behind the real protocols, for dry runs of `brids
//! live` without hardware (docs/LIVE.md, "Fake lab").

use crate::output::outln;
use crate::picture::Quality;
use crate::usage;
use anyhow::Context as _;
use brids_live::LiveError;
use brids_live::fake_lab::camera::FakeCamera;
use brids_live::fake_lab::lab::{MotorFault, MotorFaultKind};
use brids_live::fake_lab::tracker::{Missing, TrackerSettings, TurnedMarker};
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions};
use brids_sim::SimParams;
use brids_sim::physical::RobotsAtPlacement;
use std::io::Read as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// `brids fake-lab` arguments.
#[derive(Debug, clap::Args)]
pub struct FakeLabArgs {
    /// The rig file to fake (its arena, robots, tracker protocol and calibration, pump
    /// form; ports and addresses are replaced by the fake lab's own).
    #[arg(long)]
    rig: PathBuf,
    /// Write the rig `brids live` should use (this lab's ptys, ports and table) here.
    #[arg(long)]
    write_rig: Option<PathBuf>,
    /// Experiment seconds per wall second (default: the rig's time_scale; at most 50).
    #[arg(long)]
    time_scale: Option<f64>,
    /// Seeds the beetles' traits (as a replication's beetle seed), the robots' first
    /// places and the tracker's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Beetles that can be placed (ids 0 to N-1).
    #[arg(long, default_value_t = 4)]
    beetles: usize,
    /// The simulator's parameters (TOML: [robot], [timing], [beetle]; default the
    /// simulator's own).
    #[arg(long)]
    sim: Option<PathBuf>,
    /// Leave the robots where they are when a beetle is placed (default: back to the
    /// start area, as the simulator does each episode).
    #[arg(long)]
    keep_robots: bool,
    /// Tracker frames per experiment second.
    #[arg(long, default_value_t = 30.0)]
    tracker_hz: f64,
    /// Tracker position noise, standard deviation per axis, cm.
    #[arg(long, default_value_t = 0.0)]
    position_noise_cm: f64,
    /// Tracker heading noise, standard deviation, rad.
    #[arg(long, default_value_t = 0.0)]
    heading_noise_rad: f64,
    /// Tracker latency, experiment ms.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// Probability that a tracker frame is dropped, 0 to 1.
    #[arg(long, default_value_t = 0.0)]
    drop_prob: f64,
    /// A robot the tracker loses: `INDEX,FROM_S,FOR_S` (rig order from 0, experiment
    /// seconds), e.g. `1,30,2`.
    #[arg(long)]
    missing: Option<String>,
    /// A robot whose motors are wrong, for trying `brids live`'s motion check:
    /// `INDEX,swapped` (left and right motors exchanged) or `INDEX,dead` (wheels never
    /// turn), rig order from 0, e.g. `1,swapped`.
    #[arg(long, value_name = "INDEX,KIND")]
    motor_fault: Option<String>,
    /// A robot whose marker is mounted turned: `INDEX,DEGREES` (the tracker sees its
    /// heading that far counter-clockwise of its forward), e.g. `0,90`.
    #[arg(long, value_name = "INDEX,DEGREES")]
    turned_marker: Option<String>,
    /// Stop after this many wall seconds (default one hour).
    #[arg(long, default_value_t = 3600.0)]
    duration_s: f64,
    /// Stop when standard input closes (for a parent process that holds a pipe to it).
    #[arg(long)]
    until_stdin_closes: bool,
    /// Draw what the tracker sees with the synthetic camera and serve the frames over
    /// loopback TCP (docs/VISION.md, "Frame stream"); the written rig then has a
    /// `camera` tracker reading them (the `camera` feature). The tracker options
    /// above still apply (rate, noise, missing robot).
    #[arg(long)]
    camera: bool,
    /// The camera's frame size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "1280x960", requires = "camera")]
    camera_size: String,
    /// The camera's picture conditions.
    #[arg(long, value_enum, default_value_t = Quality::Mild, requires = "camera")]
    conditions: Quality,
    /// The camera's keystone tilt, a fraction of the image, 0 to 0.15 (as `brids camera
    /// synth --tilt`: 0 straight overhead, 0.05 the top edge 10 % narrower).
    #[arg(
        long,
        default_value_t = 0.0,
        allow_negative_numbers = true,
        requires = "camera"
    )]
    camera_tilt: f64,
    /// The camera's radial lens distortion `k1[,k2]` (Brown, centred, ρ = 1 at the
    /// image corners, k1 < 0 barrel; |k1| ≤ 0.25, |k2| ≤ 0.1) [default: none].
    #[arg(long, allow_hyphen_values = true, requires = "camera")]
    camera_distortion: Option<String>,
}

/// The camera's tilt and lens options as (tilt, k1, k2), their syntax checked.
fn view_options(a: &FakeLabArgs) -> anyhow::Result<(f64, f64, f64)> {
    let (k1, k2) = match &a.camera_distortion {
        Some(text) => crate::picture::parse_k("--camera-distortion", text)?,
        None => (0.0, 0.0),
    };
    Ok((a.camera_tilt, k1, k2))
}

/// `WIDTHxHEIGHT` in pixels, each 16 to 8192.
fn parse_size(text: &str) -> anyhow::Result<(u32, u32)> {
    let bad = || {
        usage(format!(
            "--camera-size {text:?}: expected WIDTHxHEIGHT, each 16 to 8192 pixels"
        ))
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (16..=8192).contains(n))
            .ok_or_else(bad)
    };
    Ok((side(w)?, side(h)?))
}

/// The synthetic camera over the rig's platform, tilted and behind a lens as asked, and
/// calibrated from a grid of tags drawn through it (brids-vision's `fake_camera`: the
/// calibration `brids camera calibrate` runs); the empty platform and the grid written
/// beside the rig `brids live` gets (`RIG.background.png`, `RIG.background.grid.png`,
/// `RIG.background.grid.csv`).
#[cfg(feature = "camera")]
fn camera(a: &FakeLabArgs) -> anyhow::Result<Option<FakeCamera>> {
    if !a.camera {
        return Ok(None);
    }
    let size = parse_size(&a.camera_size)?;
    let (tilt, k1, k2) = view_options(a)?;
    let view = brids_vision::FakeView { tilt, k1, k2 };
    view.check().map_err(|e| {
        let option = match e {
            brids_vision::VisionError::Setting { field: "tilt", .. } => "--camera-tilt",
            _ => "--camera-distortion",
        };
        usage(format!("{option}: {e}"))
    })?;
    let (_, rig) = crate::configs::open_rig(&a.rig)?;
    let background = a
        .write_rig
        .as_ref()
        .map(|r| std::path::absolute(r.with_extension("background.png")))
        .transpose()
        .context("the background's path")?;
    let spec = brids_vision::FakeCameraSpec {
        arena_w_cm: rig.arena.width_cm(),
        arena_h_cm: rig.arena.height_cm(),
        size_px: size,
        conditions: a.conditions.conditions(),
        seed: a.seed ^ 0x0000_6361_6d65_7261,
        view,
        background: background.as_deref(),
    };
    let (cam, cal) = brids_vision::fake_camera(&spec).map_err(|e| match e {
        brids_vision::VisionError::Setting { .. } => {
            usage(format!("--camera-tilt/--camera-distortion: {e}"))
        }
        other => anyhow::Error::new(other).context(
            "calibrating the synthetic camera (a larger --camera-size or milder --conditions may help)",
        ),
    })?;
    report_calibration(&cal)?;
    Ok(Some(cam))
}

/// One line on how the camera was calibrated and how far the fit is from the truth.
#[cfg(feature = "camera")]
fn report_calibration(cal: &brids_vision::FakeCalibration) -> anyhow::Result<()> {
    let lens = match cal.fit.distortion {
        Some(d) => format!(
            "lens and homography from {} of {} grid tags: k1 {:.4}, k2 {:.4}, rms {:.3} px",
            cal.fit.used.len(),
            cal.grid_tags,
            d.k1,
            d.k2,
            cal.fit.rms_px.unwrap_or(f64::NAN)
        ),
        None => format!(
            "homography from {} of {} grid tags, rms {:.3} cm",
            cal.fit.used.len(),
            cal.grid_tags,
            cal.fit.rms_cm
        ),
    };
    outln!(
        "camera calibrated: {lens}; against the truth at most {:.3} cm off over the platform; \
         {:.1} px per tag cell at the least",
        cal.max_error_cm,
        cal.min_px_per_cell
    )?;
    Ok(())
}

#[cfg(not(feature = "camera"))]
fn camera(a: &FakeLabArgs) -> anyhow::Result<Option<FakeCamera>> {
    if !a.camera {
        return Ok(None);
    }
    parse_size(&a.camera_size)?;
    view_options(a)?;
    Err(usage(brids_live::rig_open::NO_CAMERA_SUPPORT.into()))
}

fn parse_missing(text: &str) -> anyhow::Result<Missing> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || usage(format!("--missing {text:?}: expected INDEX,FROM_S,FOR_S"));
    let [k, from, len] = parts.as_slice() else {
        return Err(bad());
    };
    Ok(Missing {
        robot: k.parse().map_err(|_| bad())?,
        from_s: from.parse().map_err(|_| bad())?,
        for_s: len.parse().map_err(|_| bad())?,
    })
}

fn parse_motor_fault(text: &str) -> anyhow::Result<MotorFault> {
    let bad = || {
        usage(format!(
            "--motor-fault {text:?}: expected INDEX,swapped or INDEX,dead"
        ))
    };
    let (k, kind) = text.split_once(',').ok_or_else(bad)?;
    Ok(MotorFault {
        robot: k.trim().parse().map_err(|_| bad())?,
        kind: match kind.trim() {
            "swapped" => MotorFaultKind::Swapped,
            "dead" => MotorFaultKind::Dead,
            _ => return Err(bad()),
        },
    })
}

fn parse_turned_marker(text: &str) -> anyhow::Result<TurnedMarker> {
    let bad = || usage(format!("--turned-marker {text:?}: expected INDEX,DEGREES"));
    let (k, deg) = text.split_once(',').ok_or_else(bad)?;
    let deg: f64 = deg.trim().parse().map_err(|_| bad())?;
    Ok(TurnedMarker {
        robot: k.trim().parse().map_err(|_| bad())?,
        by_rad: deg.to_radians(),
    })
}

fn options(a: &FakeLabArgs) -> anyhow::Result<FakeLabOptions> {
    let sim = match &a.sim {
        Some(p) => SimParams::from_toml_file(p).map_err(|e| usage(e.to_string()))?,
        None => SimParams::default(),
    };
    Ok(FakeLabOptions {
        time_scale: a.time_scale,
        seed: a.seed,
        beetles: a.beetles,
        sim,
        tracker: TrackerSettings {
            rate_hz: a.tracker_hz,
            position_noise_cm: a.position_noise_cm,
            heading_noise_rad: a.heading_noise_rad,
            latency_s: a.latency_ms / 1000.0,
            drop_prob: a.drop_prob,
            missing: a.missing.as_deref().map(parse_missing).transpose()?,
            misplaced: None,
            turned_marker: (a.turned_marker.as_deref())
                .map(parse_turned_marker)
                .transpose()?,
            late: None,
        },
        robots_at_placement: if a.keep_robots {
            RobotsAtPlacement::Stay
        } else {
            RobotsAtPlacement::ToStart
        },
        silent: None,
        garbled: None,
        motor_fault: a
            .motor_fault
            .as_deref()
            .map(parse_motor_fault)
            .transpose()?,
    })
}

/// When robot `k` was stopped for good, Unix s: the first of its last commands that
/// all stop it (wheel stops, zero speeds, pump off), on the lab's clock put on the
/// wall's by `(clock_s, unix_s, time_scale)` at the lab's start; `None` when its last
/// command moves it (or it had none).
fn stopped_for_good(
    lab: &brids_live::fake_lab::lab::Lab,
    k: usize,
    at: (f64, f64, f64),
) -> Option<f64> {
    use brids_live::fake_lab::firmware::Action;
    let stops = |a: &Action| {
        matches!(
            a,
            Action::Stop | Action::Speeds { left: 0, right: 0 } | Action::Pump(false)
        )
    };
    let first = (lab.events().iter().rev())
        .filter(|e| e.robot == k)
        .take_while(|e| stops(&e.action))
        .last()?;
    let (clock_s, unix_s, scale) = at;
    Some(unix_s + (first.clock_s - clock_s) / scale)
}

/// Runs the fake lab until its duration, a signal, stdin closing or a shutdown request.
pub fn run(mut a: FakeLabArgs) -> anyhow::Result<()> {
    a.rig = crate::configs::find(brids_env::shipped::Kind::Rig, &a.rig)?;
    if !(a.duration_s.is_finite() && a.duration_s > 0.0) {
        return Err(usage(format!(
            "--duration-s {}: must be above 0",
            a.duration_s
        )));
    }
    let opts = options(&a)?;
    let cam = camera(&a)?;
    let mut lab = FakeLab::open_with_camera(&a.rig, opts, cam)
        .map_err(|e| match e {
            LiveError::ReadRig { .. }
            | LiveError::ParseRig { .. }
            | LiveError::InvalidRig { .. } => usage(e.to_string()),
            other => anyhow::Error::new(other),
        })
        .with_context(|| format!("faking {}", a.rig.display()))?;
    if let Some(out) = &a.write_rig {
        lab.write_rig(out)?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, stop.clone()).context("installing signal handlers")?;
    }
    if a.until_stdin_closes {
        let flag = stop.clone();
        std::thread::spawn(move || {
            let mut sink = [0u8; 256];
            let mut stdin = std::io::stdin();
            while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
            flag.store(true, Ordering::SeqCst);
        });
    }
    say_ready(&lab, a.write_rig.as_deref())?;
    crate::output::flush()?;
    // The lab's clock against the wall's, for the robots' stop times below.
    let started = (
        lab.lab().world().clock_s(),
        brids_live::frame_stream::unix_us_now() as f64 / 1e6,
        lab.rig_file().time_scale,
    );
    let s = lab.run(&stop, Some(Duration::from_secs_f64(a.duration_s)))?;
    say_ended(&lab, &s, started)?;
    Ok(())
}

/// The lab's ready banner: time scale, tracker, table hand, each robot's port.
fn say_ready(lab: &FakeLab, write_rig: Option<&std::path::Path>) -> anyhow::Result<()> {
    let rig = lab.rig_file();
    let to = match &rig.tracker.camera {
        Some(c) => format!("frames served at {}", c.frames),
        None => rig.tracker.listen.clone(),
    };
    outln!(
        "fake lab ready: time scale {}, tracker {:?} to {to}, table {}",
        rig.time_scale,
        rig.tracker.source,
        match &rig.table {
            brids_live::rig::TableHand::FakeLab { control } => control.as_str(),
            brids_live::rig::TableHand::Person => "a person",
        }
    )?;
    for r in &rig.robot {
        let at = r.port.as_deref().or(r.address.as_deref()).unwrap_or("?");
        outln!("  robot {} (marker {}): {at}", r.id, r.marker_id)?;
    }
    if let Some(out) = write_rig {
        outln!("rig written to {}", out.display())?;
    }
    Ok(())
}

/// The lab's end report: why and how much, each robot's last commands and when it was
/// stopped for good, the camera's figures.
fn say_ended(
    lab: &FakeLab,
    s: &brids_live::fake_lab::Summary,
    started: (f64, f64, f64),
) -> anyhow::Result<()> {
    let why = match s.ended {
        Ended::Duration => "duration reached",
        Ended::Stopped => "stopped",
        Ended::Shutdown => "shutdown requested",
    };
    outln!(
        "fake lab ended ({why}): {:.1} s wall, {:.1} s experiment, {} commands, {} beetles placed, \
         {} frames captured ({} dropped, {} unsent)",
        s.wall_s,
        s.experiment_s,
        s.commands,
        s.placements,
        s.tracker.captured,
        s.tracker.dropped,
        s.unsent_frames
    )?;
    // What each robot was last told (a host that halted shows stop and pump off).
    for (k, r) in lab.rig_file().robot.iter().enumerate() {
        let mut last: Vec<String> = (lab.lab().events().iter().rev())
            .filter(|e| e.robot == k)
            .take(2)
            .map(|e| format!("{:?}", e.action))
            .collect();
        last.reverse();
        outln!("robot {}: last commands: {}", r.id, last.join(", "))?;
        if let Some(at) = stopped_for_good(lab.lab(), k, started) {
            outln!("robot {}: stopped for good at Unix s {at:.6}", r.id)?;
        }
    }
    if let Some(c) = s.camera {
        outln!(
            "camera: {} frames drawn, {} sent, {} views skipped while drawing, {} unsent, \
             {} failed; drawing took {:.1} ms median, {:.1} ms p99",
            c.rendered,
            c.sent,
            c.skipped,
            c.unsent,
            c.errors,
            c.render_ms_median,
            c.render_ms_p99
        )?;
    }
    Ok(())
}
