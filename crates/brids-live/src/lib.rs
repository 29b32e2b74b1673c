//! The live platform: what lets a brids experiment run on real e-puck robots watched
//! by an overhead tracker (docs/LIVE.md).
//!
//! - protocol codecs, pure functions: [`sercom`] (e-puck advanced sercom ASCII),
//!   [`epuck2_wifi`] (e-puck2 TCP packets), [`tuio`] (TUIO 1.1 objects),
//!   [`pose_json`] (JSON-lines poses);
//! - [`Pose`] and the tracker [`Calibration`];
//! - robots: the [`driver::RobotDriver`] trait, the [`sercom_driver`] over a serial
//!   port, the [`wifi_driver`] for the e-puck2's TCP server, the [`pump`] command
//!   template;
//! - trackers: the [`pose_source::PoseSource`] trait, TUIO and JSON lines over UDP,
//!   JSON lines over TCP ([`pose_tcp`]), a recorded [`pose_trace`] replayed; camera
//!   frames over a byte stream ([`frame_stream`], for the in-process camera tracker);
//! - the [`fake_lab`]: the simulator behind the real protocols, for dry runs and CI;
//! - the [`table`] placement protocol (the host asks the fake lab to place a beetle);
//! - the [`live_log`] (JSON lines of commands, poses, decisions and stops);
//! - the [`rig`] file (its camera table in [`rig_camera`]), and [`rig_open`]: its
//!   tracker source (a camera through a [`rig_open::CameraOpener`]) and drivers, opened;
//! - the [`safety`] rules, a pure state machine, and the command rate limiter; the
//!   [`pose_board`] they read; [`emergency_stop::stop_all`], what they trigger; the
//!   [`guard`] that ties tracker, board, rules and stop together each period; the
//!   [`halt`] guarantee, reaching each robot's [`link`] thread from any thread;
//! - the first part of the live world: [`observe`], observations from tracked poses
//!   by brids-env's rules; [`motion`], wheel commands from the simulator's controller;
//! - the [`operator`] console: what the operator sees and the commands they give;
//! - the live world: [`world::LiveWorld`] (an `Environment`), one control period's
//!   motion in [`travel`] (the simulator's planner and controller), the scaled
//!   [`clock`], [`placement`] of the beetle between episodes, the console's view
//!   ([`host_view`]), and why an episode was [`abort`]ed.
#![forbid(unsafe_code)]

pub mod abort;
pub mod capture_clock;
pub mod clock;
pub mod driver;
pub mod emergency_stop;
pub mod epuck2_wifi;
mod error;
pub mod fake_lab;
pub mod frame_stream;
pub mod guard;
pub mod halt;
pub mod host_view;
pub mod lateness;
pub mod link;
pub mod live_log;
mod log_writer;
pub mod motion;
pub mod motion_check;
pub mod observe;
pub mod operator;
pub mod placement;
mod pose;
pub mod pose_board;
pub mod pose_json;
pub mod pose_publish;
pub mod pose_source;
pub mod pose_tcp;
pub mod pose_trace;
pub mod pump;
pub mod reconnect;
pub mod rig;
pub mod rig_camera;
pub mod rig_open;
pub mod safety;
pub mod sercom;
pub mod sercom_driver;
pub mod table;
pub mod travel;
pub mod tuio;
pub mod wifi_driver;
pub mod world;

pub use error::LiveError;
pub use pose::{Calibration, LensDistortion, Pose, Quality};
