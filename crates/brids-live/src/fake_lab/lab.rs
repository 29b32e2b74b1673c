//! The fake lab's core, without I/O: the simulator's physical world, one fake firmware
//! per robot, and the table's hand. The I/O shell ([`super::FakeLab`]) hands it each
//! sercom line, e-puck2 packet and placement request as it arrives and advances its
//! clock; given the same inputs at the same experiment times it does the same thing.

use super::firmware::{self, Action, SercomFirmware};
use crate::LiveError;
use crate::motion::EPUCK_STEPS_PER_CM;
use crate::pump::PumpCommand;
use crate::table::{TableReply, TableRequest};
use brids_geom::Pose;
use brids_sim::physical::{PhysicalWorld, RobotsAtPlacement};
use std::collections::VecDeque;

/// The most recent commands kept in [`Lab::events`].
pub const EVENTS_KEPT: usize = 10_000;

/// One command a robot received, as the lab applied it.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// The world's time when it was applied: the last whole control step, experiment
    /// s (motion runs in whole steps, so poses change at these times).
    pub t_s: f64,
    /// The lab's clock when it arrived, experiment s (between steps).
    pub clock_s: f64,
    /// The robot (index in the rig).
    pub robot: usize,
    /// What it asked.
    pub action: Action,
    /// The robot's pose just before.
    pub pose: Pose,
}

/// One beetle placed, as it was put down.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// The lab's clock, experiment s.
    pub t_s: f64,
    /// The beetle's id.
    pub beetle: u32,
    /// The episode's seed.
    pub seed: u64,
    /// The beetle's pose.
    pub beetle_pose: Pose,
    /// Every robot's pose.
    pub robots: Vec<Pose>,
}

/// A robot that stops answering: from `from_s` until `until_s` (the lab's clock,
/// experiment s) it still obeys every command that reaches it but sends no reply, as a
/// radio link lost on the way back to the host. The host's driver times out waiting
/// (`reply_ms`) and the guard stops everything; the robot's events show whether the
/// stop reached it. From `until_s` on it answers again (a link that came back).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Silent {
    /// The robot (index in the rig's robot list, 0-based).
    pub robot: usize,
    /// From this experiment time, s.
    pub from_s: f64,
    /// Until this experiment time, s (exclusive); `None`: for the rest of the run.
    pub until_s: Option<f64>,
}

/// A sercom robot whose link answers garbage from `from_s` (experiment s) on: every
/// line still takes effect, and is answered with bytes that are no sercom reply (a
/// corrupted link, a firmware gone wrong). The host's driver refuses the reply and the
/// guard stops everything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Garbled {
    /// The robot (index in the rig's robot list, 0-based; a sercom robot).
    pub robot: usize,
    /// From this experiment time, s.
    pub from_s: f64,
}

/// What a garbled robot answers to every line.
pub const GARBAGE: &str = "#\x07garbage~\r\n";

/// A robot whose motors do not do what the host commands (for the motion check,
/// docs/LIVE.md): its link answers as usual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotorFault {
    /// The robot (index in the rig's robot list, 0-based).
    pub robot: usize,
    /// What is wrong.
    pub kind: MotorFaultKind,
}

/// What is wrong with a robot's motors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotorFaultKind {
    /// The left and right motors are swapped (the left command drives the right wheel).
    Swapped,
    /// The motors are unpowered: the wheels never turn.
    Dead,
}

/// The lab.
#[derive(Debug, Clone)]
pub struct Lab {
    world: PhysicalWorld,
    sercom: SercomFirmware,
    pump: PumpCommand,
    placement: RobotsAtPlacement,
    /// Motor step counters per robot (the e-puck2 reports them), steps.
    steps: Vec<[f64; 2]>,
    events: VecDeque<Event>,
    placements: Vec<Placement>,
    silent: Option<Silent>,
    garbled: Option<Garbled>,
    motor_fault: Option<MotorFault>,
}

impl Lab {
    /// A lab around `world`, its robots' pumps switched by `pump`, the robots put back
    /// at the start (or not) when a beetle is placed.
    pub fn new(
        world: PhysicalWorld,
        pump: &PumpCommand,
        placement: RobotsAtPlacement,
    ) -> Result<Self, LiveError> {
        Ok(Self {
            steps: vec![[0.0; 2]; world.n_robots()],
            sercom: SercomFirmware::new(pump)?,
            pump: pump.clone(),
            placement,
            world,
            events: VecDeque::new(),
            placements: Vec::new(),
            silent: None,
            garbled: None,
            motor_fault: None,
        })
    }

    /// Gives a robot faulty motors (see [`MotorFault`]); `None`: every robot's work.
    pub fn set_motor_fault(&mut self, fault: Option<MotorFault>) {
        self.motor_fault = fault;
    }

    /// Makes a robot stop answering (see [`Silent`]); `None`: every robot answers.
    pub fn silence(&mut self, silent: Option<Silent>) {
        self.silent = silent;
    }

    /// Makes a sercom robot answer garbage (see [`Garbled`]); `None`: none does.
    pub fn garble(&mut self, garbled: Option<Garbled>) {
        self.garbled = garbled;
    }

    /// Whether robot `k` is silent now.
    fn is_silent(&self, k: usize) -> bool {
        let now_s = self.world.clock_s();
        self.silent.is_some_and(|s| {
            s.robot == k && now_s >= s.from_s && s.until_s.is_none_or(|until| now_s < until)
        })
    }

    /// The simulated world.
    pub fn world(&self) -> &PhysicalWorld {
        &self.world
    }

    /// The last [`EVENTS_KEPT`] commands that move the world (wheels, stops, pumps;
    /// every e-puck2 packet sets both), oldest first.
    pub fn events(&self) -> &VecDeque<Event> {
        &self.events
    }

    /// Every beetle placed so far, in order.
    pub fn placements(&self) -> &[Placement] {
        &self.placements
    }

    /// Lets `dt_s` experiment seconds pass.
    pub fn advance(&mut self, dt_s: f64) {
        let before: Vec<_> = (0..self.world.n_robots())
            .map(|k| self.world.wheels_cm_s(k).unwrap_or((0.0, 0.0)))
            .collect();
        let t0 = self.world.time_s();
        self.world.advance(dt_s);
        let ran_s = self.world.time_s() - t0;
        for (s, (l, r)) in self.steps.iter_mut().zip(before) {
            s[0] += l * EPUCK_STEPS_PER_CM * ran_s;
            s[1] += r * EPUCK_STEPS_PER_CM * ran_s;
        }
    }

    /// Robot `k`'s answer to one sercom line (without its line ending); nothing from a
    /// silent robot.
    pub fn sercom_line(&mut self, k: usize, line: &str) -> String {
        let (action, reply) = self.sercom.answer(line);
        self.apply(k, action);
        if self.is_silent(k) {
            return String::new();
        }
        let now_s = self.world.clock_s();
        if self
            .garbled
            .is_some_and(|g| g.robot == k && now_s >= g.from_s)
        {
            return GARBAGE.to_string();
        }
        reply
    }

    /// Robot `k`'s answer to one e-puck2 command packet (nothing from a silent robot):
    /// speeds and the pump LED take effect; a malformed packet is an error (the shell drops the connection, as the
    /// firmware would stop making sense of the stream).
    pub fn wifi_packet(&mut self, k: usize, packet: &[u8]) -> Result<Vec<u8>, LiveError> {
        let p = firmware::decode_command_packet(packet)?;
        self.apply(
            k,
            Action::Speeds {
                left: p.left,
                right: p.right,
            },
        );
        self.apply(k, Action::Pump(firmware::wifi_pump_on(&self.pump, p.leds)));
        if self.is_silent(k) {
            return Ok(Vec::new());
        }
        let steps = self.steps.get(k).copied().unwrap_or([0.0; 2]);
        // The firmware's counters are 16 bits and wrap.
        let wrap = |s: f64| (s.round() as i64) as i16;
        Ok(firmware::encode_answer(
            p.request_sensors,
            [wrap(steps[0]), wrap(steps[1])],
            3840,
        ))
    }

    fn apply(&mut self, k: usize, action: Action) {
        let Some(pose) = self.world.robot_pose(k) else {
            return;
        };
        let action = match (action, self.motor_fault) {
            (Action::Speeds { left, right }, Some(f)) if f.robot == k => match f.kind {
                MotorFaultKind::Swapped => Action::Speeds {
                    left: right,
                    right: left,
                },
                MotorFaultKind::Dead => Action::Speeds { left: 0, right: 0 },
            },
            (a, _) => a,
        };
        let w = &mut self.world;
        let applied = match action {
            Action::Speeds { left, right } => w
                .set_wheels(
                    k,
                    f64::from(left) / EPUCK_STEPS_PER_CM,
                    f64::from(right) / EPUCK_STEPS_PER_CM,
                )
                .is_ok(),
            Action::Stop => w.set_wheels(k, 0.0, 0.0).is_ok(),
            Action::Pump(on) => w.set_pump(k, on).is_ok(),
            Action::Nothing => false,
        };
        if applied {
            if self.events.len() == EVENTS_KEPT {
                self.events.pop_front();
            }
            self.events.push_back(Event {
                t_s: self.world.time_s(),
                clock_s: self.world.clock_s(),
                robot: k,
                action,
                pose,
            });
        }
    }

    /// The table's answer to a placement request (a shutdown request is the shell's
    /// business: answered `stopping` here).
    pub fn table(&mut self, req: &TableRequest) -> TableReply {
        match *req {
            TableRequest::Place { beetle, seed } => {
                match self.world.place(beetle as usize, seed, self.placement) {
                    Ok(()) => {
                        let w = &self.world;
                        self.placements.push(Placement {
                            t_s: w.time_s(),
                            beetle,
                            seed,
                            beetle_pose: w.beetle().map(|b| b.pose).unwrap_or_default(),
                            robots: (0..w.n_robots()).filter_map(|k| w.robot_pose(k)).collect(),
                        });
                        TableReply::Placed { beetle }
                    }
                    Err(e) => TableReply::Error(e.to_string()),
                }
            }
            TableRequest::Shutdown {} => TableReply::Stopping {},
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_env::Arena;
    use brids_sim::{SimConfig, SimParams};

    fn lab(noise: f64, pump: PumpCommand) -> Lab {
        let mut c = SimConfig::default();
        c.robot.wheel_noise_frac = noise;
        let params: SimParams = c.validate("<test>").unwrap();
        let traits = vec![brids_sim::BeetleTraits::typical(params.beetle()); 2];
        let world = PhysicalWorld::new(Arena::v1(), params, 2, traits, 1).unwrap();
        Lab::new(world, &pump, RobotsAtPlacement::ToStart).unwrap()
    }

    #[test]
    fn a_garbled_robot_answers_garbage_from_its_time_on_and_still_obeys() {
        let mut lab = lab(0.0, PumpCommand::default());
        lab.garble(Some(Garbled {
            robot: 0,
            from_s: 1.0,
        }));
        assert_eq!(lab.sercom_line(0, "D,500,500"), "d\r\n");
        lab.advance(1.0);
        assert_eq!(lab.sercom_line(0, "S"), GARBAGE);
        // The other robot answers as ever; the garbled one's stop took effect.
        assert_eq!(lab.sercom_line(1, "S"), "s\r\n");
        let last = lab.events().iter().rfind(|e| e.robot == 0).unwrap();
        assert_eq!((last.t_s, last.action), (1.0, Action::Stop));
        // No sercom reply: it starts with no letter.
        assert!(crate::sercom::parse_reply(GARBAGE.trim_end()).is_err());
    }

    #[test]
    fn sercom_speeds_move_the_robot_by_the_e_puck_constants() {
        let mut lab = lab(0.0, PumpCommand::default());
        let p0 = lab.world().robot_pose(0).unwrap();
        assert_eq!(lab.sercom_line(0, "D,500,500"), "d\r\n");
        lab.advance(1.0);
        assert_eq!(lab.sercom_line(0, "S"), "s\r\n");
        lab.advance(1.0);
        // 500 steps/s ÷ 77.637 steps/cm (1000 steps per turn of a 4.1 cm wheel) =
        // 6.4403 cm/s, for 1 s.
        let p1 = lab.world().robot_pose(0).unwrap();
        let d = p1.pos.dist_plain(p0.pos);
        assert!(
            (d - 500.0 / (1000.0 / (std::f64::consts::PI * 4.1))).abs() < 1e-9,
            "{d}"
        );
        assert!((d - 6.4403).abs() < 1e-4);
        let ev: Vec<_> = lab.events().iter().map(|e| (e.t_s, e.action)).collect();
        assert_eq!(
            ev,
            [
                (
                    0.0,
                    Action::Speeds {
                        left: 500,
                        right: 500
                    }
                ),
                (1.0, Action::Stop)
            ]
        );
        // Queries change nothing and are not events.
        assert!(lab.sercom_line(1, "b").starts_with("b,3802"));
        assert_eq!(lab.events().len(), 2);
    }

    #[test]
    fn the_pump_line_and_the_wifi_led_switch_the_beetles_stimulus() {
        let mut lab = lab(0.0, PumpCommand::Led { led: 8 });
        assert_eq!(
            lab.table(&TableRequest::Place { beetle: 1, seed: 4 }),
            TableReply::Placed { beetle: 1 }
        );
        let mut quiet = lab.clone();
        assert_eq!(lab.sercom_line(0, "L,8,1"), "l\r\n");
        assert!(lab.world().pump_on(0));
        lab.advance(3.0);
        quiet.advance(3.0);
        assert!(lab.world().beetle().unwrap().adaptation > 0.0);
        assert_eq!(quiet.world().beetle().unwrap().adaptation, 0.0);
        // Over Wi-Fi: LED 8 is bit 4 of byte 7; speeds in bytes 3-6.
        let packet = crate::epuck2_wifi::CommandPacket {
            left: 100,
            right: -100,
            request_sensors: true,
            leds: 0,
        };
        let answer = lab.wifi_packet(1, &packet.encode()).unwrap();
        assert_eq!(answer.len(), 105);
        assert!(!lab.world().pump_on(1));
        assert_eq!(
            lab.world().wheels_cm_s(1),
            Some((100.0 / EPUCK_STEPS_PER_CM, -100.0 / EPUCK_STEPS_PER_CM))
        );
        assert!(lab.wifi_packet(1, &[0u8; 21]).is_err());
        assert!(matches!(
            lab.table(&TableRequest::Place { beetle: 5, seed: 4 }),
            TableReply::Error(m) if m.contains("beetle 5")
        ));
        assert_eq!(lab.placements().len(), 1);
    }

    #[test]
    fn the_same_commands_at_the_same_times_give_the_same_trajectory() {
        let run = || {
            let mut lab = lab(0.05, PumpCommand::default());
            lab.table(&TableRequest::Place { beetle: 0, seed: 8 });
            let mut poses = Vec::new();
            for i in 0..60 {
                lab.sercom_line(i % 2, &format!("D,{},{}", 300 + 10 * i, 400));
                lab.sercom_line(0, if i % 4 == 0 { "W,160,0,1" } else { "W,160,0,0" });
                lab.advance(0.1);
                poses.push((
                    lab.world().robot_pose(0),
                    lab.world().robot_pose(1),
                    lab.world().beetle().map(|b| b.pose),
                ));
            }
            poses
        };
        assert_eq!(run(), run());
    }
}
