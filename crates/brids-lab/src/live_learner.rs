//! [`Watched`]: an [`Actor`] wrapping the real one that, after each choice and each
//! learning step, writes what the console shows of the learner (each robot's state,
//! chosen action and Q of that action; the last reward) into the live world's
//! [`LearnerSlot`], so that the world shows them without depending on the learner.
//!
//! The paper's [`brids_learn::Team`] reports its states, rewards ρ and Q values, and
//! whether each choice was the ε coin's exploration; the bandit
//! ([`brids_learn::BanditTeam`]) its bearing state, the rewards credited (cm), as "Q"
//! the posterior mean reward of each chosen action (cm per iteration), and whether a
//! choice explored (its posterior mean was not the highest allowed).
//! For scripted actors the slot stays empty (the console shows `-`, and the targets).

use crate::checkpoint::Checkpointed;
use brids_env::{Actor, ActorEpisode, Observation, Step};
use brids_live::operator::{LearnerReport, LearnerSlot, LearnerStatus};

/// Passes `inner`'s reports to `slot`.
pub struct Watched<'a, A> {
    inner: &'a mut A,
    slot: LearnerSlot,
    /// The bandit's (field, state) at the last choice, for its report after learning.
    bandit_choice: Option<(usize, usize)>,
}

impl<'a, A> Watched<'a, A> {
    /// Wraps `inner`, writing into `slot`.
    pub fn new(inner: &'a mut A, slot: LearnerSlot) -> Self {
        Watched {
            inner,
            slot,
            bandit_choice: None,
        }
    }

    /// Robot k's `explored` from the report written at the choice.
    fn explored_at_choice(&self, k: usize) -> Option<bool> {
        let slot = self.slot.lock().ok()?;
        slot.robots.get(k).copied().flatten()?.explored
    }

    fn write(&self, report: LearnerReport) {
        // A poisoned slot only costs the console its learner fields.
        if let Ok(mut slot) = self.slot.lock() {
            *slot = report;
        }
    }
}

impl<A: Actor + Checkpointed> Actor for Watched<'_, A> {
    type Error = A::Error;

    fn start_episode(&mut self, seed: u64) -> Result<(), A::Error> {
        self.write(LearnerReport::default());
        self.inner.start_episode(seed)
    }

    /// After the choice: each robot's state (encoded now) and action; Q comes with
    /// the learning step.
    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), A::Error> {
        self.inner.act(observation, actions)?;
        let Some(beetle) = observation.now.beetles.first() else {
            return Ok(());
        };
        let (state, explored) = match (self.inner.learner(), self.inner.bandit()) {
            (Some(team), _) => (team.encode(beetle), team.last_explored().to_vec()),
            (None, Some(bandit)) => {
                let s = bandit.state_of(beetle);
                self.bandit_choice = Some((beetle.field, s));
                (s, bandit.last_explored().to_vec())
            }
            (None, None) => return Ok(()),
        };
        let last_reward = self.slot.lock().ok().and_then(|s| s.last_reward);
        self.write(LearnerReport {
            robots: actions
                .iter()
                .enumerate()
                .map(|(k, &action)| {
                    Some(LearnerStatus {
                        state,
                        action,
                        explored: explored.get(k).copied(),
                        q: None,
                    })
                })
                .collect(),
            last_reward,
        });
        Ok(())
    }

    /// After the learning step: the iteration's state, the updated Q of each chosen
    /// action, and the mean of the robots' rewards ρ.
    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), A::Error> {
        self.inner.observe(step, actions)?;
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        if let (Some(bandit), Some((field, state))) = (self.inner.bandit(), self.bandit_choice) {
            let robots = actions
                .iter()
                .enumerate()
                .map(|(k, &action)| {
                    Some(LearnerStatus {
                        state,
                        action,
                        explored: self.explored_at_choice(k),
                        q: Some(bandit.mean_reward_cm(k, field, state, action)),
                    })
                })
                .collect();
            let last_reward = mean(bandit.last_rewards());
            self.write(LearnerReport {
                robots,
                last_reward,
            });
            return Ok(());
        }
        let Some(team) = self.inner.learner() else {
            return Ok(());
        };
        let r = team.last_report();
        self.write(LearnerReport {
            robots: actions
                .iter()
                .enumerate()
                .map(|(k, &action)| {
                    Some(LearnerStatus {
                        state: r.state,
                        action,
                        explored: self.explored_at_choice(k),
                        q: r.q_updated.get(k).copied(),
                    })
                })
                .collect(),
            last_reward: mean(&r.rewards),
        });
        Ok(())
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, A::Error> {
        self.inner.end_episode()
    }
}

impl<A: Checkpointed> Checkpointed for Watched<'_, A> {
    fn learner(&self) -> Option<&brids_learn::Team> {
        self.inner.learner()
    }
    fn bandit(&self) -> Option<&brids_learn::BanditTeam> {
        self.inner.bandit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_env::{BeetleObs, Snapshot, Status};
    use brids_geom::{Pose, Vec2};
    use brids_learn::{BanditConfig, BanditTeam, LearnerParams};

    fn snap(beetle_x: f64, robots: [Vec2; 2]) -> Snapshot {
        Snapshot {
            time_s: 0.0,
            beetles: vec![BeetleObs {
                pose: Pose::new(beetle_x, 50.0, 0.0),
                field: 0,
                subgoal: Vec2::new(100.0, 50.0),
            }],
            robots: robots.iter().map(|p| Pose::new(p.x, p.y, 0.0)).collect(),
        }
    }

    /// Robot 0 ahead of a beetle at (50, 50) facing +x, robot 1 behind.
    const ROBOTS: [Vec2; 2] = [Vec2::new(76.0, 50.0), Vec2::new(24.0, 50.0)];

    /// `watched`'s first choice in an episode, with every action allowed.
    fn first_choice<A: Actor + Checkpointed>(watched: &mut Watched<'_, A>) {
        let obs = Observation {
            now: snap(50.0, ROBOTS),
            feasible: vec![vec![true; 24]; 2],
            iteration: 0,
        };
        watched.start_episode(1).unwrap();
        let mut out = [0; 2];
        watched.act(&obs, &mut out).unwrap();
    }

    #[test]
    fn a_bandits_state_credit_and_posterior_mean_reach_the_console() {
        let params = BanditConfig::default().validate("test").unwrap();
        let mut bandit = BanditTeam::new(&LearnerParams::paper(), params, 7);
        let slot = LearnerSlot::default();
        let mut watched = Watched::new(&mut bandit, slot.clone());
        let robots = ROBOTS;
        first_choice(&mut watched);
        // The sub-goal (100, 50) lies straight ahead of a beetle facing +x: state 0.
        let report = slot.lock().unwrap().clone();
        assert_eq!(report.robots.len(), 2);
        assert!(report.robots.iter().all(|r| r.unwrap().state == 0));
        // A fresh table: every posterior mean is the prior's 2 cm, so no choice had a
        // mean below the best: neither explored.
        assert!(
            report
                .robots
                .iter()
                .all(|r| r.unwrap().explored == Some(false))
        );
        // It walks 3 cm toward the sub-goal and robot 0 (ahead, action 1): robot 0 is
        // credited d = 3, robot 1 (behind, action 13) 0; mean 1.5. Posterior means as
        // in brids-learn's `posterior_means_by_hand…`: (3 + 2)/2 = 2.5 and (0 + 2)/2 = 1.
        let step = brids_env::Step {
            t_s: snap(50.0, robots),
            observation: Observation {
                now: snap(53.0, robots),
                feasible: vec![vec![true; 24]; 2],
                iteration: 1,
            },
            status: Status::Running,
            travel_s: 1.0,
            spray_s: 8.0,
            targets: robots.to_vec(),
            clamped: vec![false; 2],
            arrived: vec![true; 2],
            shocks: 0,
        };
        watched.observe(&step, &[1, 13]).unwrap();
        let report = slot.lock().unwrap().clone();
        assert_eq!(report.last_reward, Some(1.5));
        let [r0, r1] = [report.robots[0].unwrap(), report.robots[1].unwrap()];
        assert_eq!((r0.state, r0.action, r1.action), (0, 1, 13));
        assert!((r0.q.unwrap() - 2.5).abs() < 1e-12, "{r0:?}");
        assert!((r1.q.unwrap() - 1.0).abs() < 1e-12, "{r1:?}");
        // What the choice said stays with the learning step's report.
        assert_eq!((r0.explored, r1.explored), (Some(false), Some(false)));
    }

    #[test]
    fn the_paper_teams_exploration_reaches_the_console() {
        use brids_learn::{FisModels, LearnerConfig, RewardKind, SharingKind, Team};
        // ε = 1 at the start: every choice is the coin's exploration.
        let mut c = LearnerConfig::default();
        c.reward.model = RewardKind::Simple;
        c.sharing.strategy = SharingKind::Average;
        c.epsilon.start = 1.0;
        let mut team = Team::new(c.validate("test").unwrap(), &FisModels::none(), 3).unwrap();
        let slot = LearnerSlot::default();
        first_choice(&mut Watched::new(&mut team, slot.clone()));
        let report = slot.lock().unwrap().clone();
        assert!(
            report
                .robots
                .iter()
                .all(|r| r.unwrap().explored == Some(true))
        );
    }
}
