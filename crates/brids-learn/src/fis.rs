//! The two fuzzy systems of the method: the reward FIS (docs/PAPER.md §6) and the expertise
//! FIS (docs/PAPER.md §8), wrapped so that variables are resolved by name once, at load
//! time.

use crate::config::{LearnerParams, RewardKind, SharingKind};
use crate::error::LearnError;
use crate::expertise::ExpertiseRecord;
use crate::reward::{RewardModel, Rewarded, SimpleReward};
use crate::sharing::{Average, Expertness, NoSharing, SharingStrategy, Wss};
use brids_fuzzy::{Defuzzified, Evaluator, FuzzySystem};
use std::path::Path;

/// Input and output names the reward FIS must have.
pub const REWARD_INPUTS: [&str; 2] = ["d", "e"];
/// Output name of the reward FIS.
pub const REWARD_OUTPUT: &str = "reward";
/// Input names the expertise FIS must have.
pub const EXPERTISE_INPUTS: [&str; 3] = ["avg", "pst", "cnt"];
/// Output name of the expertise FIS.
pub const EXPERTISE_OUTPUT: &str = "score";

/// Input positions (in the order of `names`) and the output position, or an error
/// naming the system and the missing or surplus variable.
fn resolve<const N: usize>(
    system: &FuzzySystem,
    origin: &str,
    names: [&str; N],
    output: &str,
    role: &'static str,
) -> Result<([usize; N], usize), LearnError> {
    let mut idx = [0usize; N];
    for (slot, name) in idx.iter_mut().zip(names) {
        *slot = system
            .input_index(name)
            .ok_or_else(|| LearnError::FisVariable {
                origin: origin.to_string(),
                kind: "input",
                name: name.to_string(),
                role,
            })?;
    }
    if let Some(extra) = system
        .inputs()
        .iter()
        .find(|v| !names.contains(&v.name.as_str()))
    {
        return Err(LearnError::Fis {
            origin: origin.to_string(),
            message: format!(
                "input `{}` cannot be fed by the {role}, which provides only {names:?}",
                extra.name
            ),
        });
    }
    let out = system
        .output_index(output)
        .ok_or_else(|| LearnError::FisVariable {
            origin: origin.to_string(),
            kind: "output",
            name: output.to_string(),
            role,
        })?;
    Ok((idx, out))
}

/// Reads an FCL file, from disk or built in (`brids_env::shipped`); errors name the path.
pub fn read_fcl(path: &Path) -> Result<FuzzySystem, brids_fuzzy::FuzzyError> {
    let text =
        brids_env::shipped::read_to_string(path).map_err(|source| brids_fuzzy::FuzzyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    FuzzySystem::from_fcl_text(&text, path)
}

fn load_system(path: &Path) -> Result<FuzzySystem, LearnError> {
    read_fcl(path).map_err(|e| LearnError::Fis {
        origin: path.display().to_string(),
        message: e.to_string(),
    })
}

/// The paper's reward: ρ = RewardFIS(d, e) (docs/PAPER.md §6). When no rule fires ρ is the
/// output's DEFAULT if the file sets one, else 0, and the step report says so.
#[derive(Debug, Clone)]
pub struct FuzzyReward {
    eval: Evaluator,
    origin: String,
    d: usize,
    e: usize,
    out: usize,
    inputs: [f64; 2],
    /// The largest |ρ|: results lie in the output's universe, or are its DEFAULT.
    max_abs: f64,
}

impl FuzzyReward {
    /// Wraps an already-loaded system (inputs `d`, `e`, output `reward`); `origin` names
    /// it in errors (its path, usually).
    pub fn new(system: FuzzySystem, origin: &str) -> Result<Self, LearnError> {
        let ([d, e], out) = resolve(
            &system,
            origin,
            REWARD_INPUTS,
            REWARD_OUTPUT,
            "reward model",
        )?;
        let o = &system.outputs()[out];
        let max_abs = [o.universe.min, o.universe.max, o.default.unwrap_or(0.0)]
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        Ok(Self {
            eval: Evaluator::new(system),
            origin: origin.to_string(),
            d,
            e,
            out,
            inputs: [0.0; 2],
            max_abs,
        })
    }

    /// Loads `path` (FCL) and wraps it.
    pub fn from_file(path: &Path) -> Result<Self, LearnError> {
        Self::new(load_system(path)?, &path.display().to_string())
    }
}

/// One evaluation, its error naming the system's file.
fn evaluate<'a>(
    eval: &'a mut Evaluator,
    inputs: &[f64],
    origin: &str,
) -> Result<&'a [Defuzzified], LearnError> {
    eval.evaluate(inputs).map_err(|err| LearnError::FisEval {
        origin: origin.to_string(),
        message: err.to_string(),
    })
}

impl RewardModel for FuzzyReward {
    fn name(&self) -> &str {
        "fuzzy"
    }
    fn reward(&mut self, d_cm: f64, e_cm: f64) -> Result<Rewarded, LearnError> {
        self.inputs[self.d] = d_cm;
        self.inputs[self.e] = e_cm;
        let r = evaluate(&mut self.eval, &self.inputs, &self.origin)?;
        Ok(match r[self.out] {
            Defuzzified::Value(v) => Rewarded {
                reward: v,
                fired: true,
            },
            Defuzzified::Default(v) => Rewarded {
                reward: v,
                fired: false,
            },
            Defuzzified::NoRuleFired => Rewarded {
                reward: 0.0,
                fired: false,
            },
        })
    }
    fn max_abs_reward(&self) -> f64 {
        self.max_abs
    }
}

/// The expertise FIS: S = ExpertiseFIS(avg, pst_avg, cnt_avg) (docs/PAPER.md §8).
#[derive(Debug, Clone)]
pub struct ExpertiseFis {
    eval: Evaluator,
    origin: String,
    idx: [usize; 3],
    out: usize,
    inputs: [f64; 3],
}

impl ExpertiseFis {
    /// Wraps an already-loaded system (inputs `avg`, `pst`, `cnt`, output `score`).
    pub fn new(system: FuzzySystem, origin: &str) -> Result<Self, LearnError> {
        let (idx, out) = resolve(
            &system,
            origin,
            EXPERTISE_INPUTS,
            EXPERTISE_OUTPUT,
            "expertise score",
        )?;
        Ok(Self {
            eval: Evaluator::new(system),
            origin: origin.to_string(),
            idx,
            out,
            inputs: [0.0; 3],
        })
    }

    /// Loads `path` (FCL) and wraps it.
    pub fn from_file(path: &Path) -> Result<Self, LearnError> {
        Self::new(load_system(path)?, &path.display().to_string())
    }

    /// The score for averages (avg, pst_avg, cnt_avg); 0 when no rule fires and the file
    /// sets no DEFAULT. Never negative.
    pub fn score(&mut self, avg: f64, pst_avg: f64, cnt_avg: f64) -> Result<f64, LearnError> {
        for (i, v) in [avg, pst_avg, cnt_avg].into_iter().enumerate() {
            self.inputs[self.idx[i]] = v;
        }
        let r = evaluate(&mut self.eval, &self.inputs, &self.origin)?;
        Ok(r[self.out].value().unwrap_or(0.0).max(0.0))
    }

    /// The score of one robot's record in one field: 0 without experience (M = 0).
    pub fn score_record(&mut self, record: &ExpertiseRecord) -> Result<f64, LearnError> {
        match record.averages() {
            Some((a, p, c)) => self.score(a, p, c),
            None => Ok(0.0),
        }
    }
}

/// The paper's sharing (Experiment B, eqs. 15–23): S^{k,l} from the expertise FIS.
#[derive(Debug, Clone)]
pub struct FuzzyExpertise {
    fis: ExpertiseFis,
}

impl FuzzyExpertise {
    /// Sharing weighted by `fis`.
    pub fn new(fis: ExpertiseFis) -> Self {
        Self { fis }
    }
}

impl SharingStrategy for FuzzyExpertise {
    fn name(&self) -> &str {
        "fuzzy_expertise"
    }
    fn score(
        &mut self,
        _field: usize,
        records: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError> {
        for (s, r) in scores.iter_mut().zip(records) {
            *s = self.fis.score_record(r)?;
        }
        Ok(())
    }
}

/// The fuzzy systems a team needs, loaded once and shared by any number of teams (the
/// lab loads them once and builds hundreds of teams from them, on any thread).
#[derive(Debug, Clone, Default)]
pub struct FisModels {
    reward: Option<(FuzzySystem, String)>,
    expertise: Option<(FuzzySystem, String)>,
}

impl FisModels {
    /// No systems (enough for the simple reward without fuzzy expertise sharing).
    pub fn none() -> Self {
        Self::default()
    }

    /// Reads the systems `params` needs from their paths (relative to the working
    /// directory): the reward FIS if the reward is `fuzzy`, the expertise FIS if sharing is
    /// `fuzzy_expertise`. Variables are checked here, so errors surface at load time.
    pub fn load(params: &LearnerParams) -> Result<Self, LearnError> {
        let mut m = Self::none();
        if params.reward_kind() == RewardKind::Fuzzy {
            let p = params.reward_fis();
            m = m.with_reward(load_system(p)?, &p.display().to_string())?;
        }
        if params.sharing() == SharingKind::FuzzyExpertise {
            let p = params.expertise_fis();
            m = m.with_expertise(load_system(p)?, &p.display().to_string())?;
        }
        Ok(m)
    }

    /// Adds an already-loaded reward FIS; checks its variables. `origin` names it in errors.
    pub fn with_reward(mut self, system: FuzzySystem, origin: &str) -> Result<Self, LearnError> {
        resolve(
            &system,
            origin,
            REWARD_INPUTS,
            REWARD_OUTPUT,
            "reward model",
        )?;
        self.reward = Some((system, origin.to_string()));
        Ok(self)
    }

    /// Adds an already-loaded expertise FIS; checks its variables.
    pub fn with_expertise(mut self, system: FuzzySystem, origin: &str) -> Result<Self, LearnError> {
        resolve(
            &system,
            origin,
            EXPERTISE_INPUTS,
            EXPERTISE_OUTPUT,
            "expertise score",
        )?;
        self.expertise = Some((system, origin.to_string()));
        Ok(self)
    }

    /// The reward FIS, if loaded.
    pub fn reward_system(&self) -> Option<&FuzzySystem> {
        self.reward.as_ref().map(|(s, _)| s)
    }

    /// The expertise FIS, if loaded.
    pub fn expertise_system(&self) -> Option<&FuzzySystem> {
        self.expertise.as_ref().map(|(s, _)| s)
    }

    /// The reward model `params` asks for.
    pub fn reward_model(&self, params: &LearnerParams) -> Result<Box<dyn RewardModel>, LearnError> {
        match params.reward_kind() {
            RewardKind::Simple => Ok(Box::new(
                SimpleReward::new(params.reward_threshold_cm()).expect("validated"),
            )),
            RewardKind::Fuzzy => {
                let (sys, origin) = self.reward.as_ref().ok_or_else(|| LearnError::Fis {
                    origin: params.reward_fis().display().to_string(),
                    message: "reward model `fuzzy` needs the reward FIS, but it was not loaded"
                        .into(),
                })?;
                Ok(Box::new(FuzzyReward::new(sys.clone(), origin)?))
            }
        }
    }

    /// The sharing strategy `params` asks for.
    pub fn sharing_strategy(
        &self,
        params: &LearnerParams,
    ) -> Result<Box<dyn SharingStrategy>, LearnError> {
        Ok(match params.sharing() {
            SharingKind::None => Box::new(NoSharing),
            SharingKind::Average => Box::new(Average),
            SharingKind::WssNormal => Box::new(Wss::new(Expertness::Normal)),
            SharingKind::WssAbsolute => Box::new(Wss::new(Expertness::Absolute)),
            SharingKind::WssPositive => Box::new(Wss::new(Expertness::Positive)),
            SharingKind::WssNegative => Box::new(Wss::new(Expertness::Negative)),
            SharingKind::FuzzyExpertise => {
                let (sys, origin) = self.expertise.as_ref().ok_or_else(|| LearnError::Fis {
                    origin: params.expertise_fis().display().to_string(),
                    message:
                        "sharing strategy `fuzzy_expertise` needs the expertise FIS, but it was not loaded"
                            .into(),
                })?;
                Box::new(FuzzyExpertise::new(ExpertiseFis::new(sys.clone(), origin)?))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qtable::{QTable, Shape};
    use crate::sharing::{ShareScratch, share_round};

    #[test]
    fn robot_without_experience_gets_weight_zero() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/fis/expertise.fcl");
        let mut strategy = FuzzyExpertise::new(ExpertiseFis::from_file(&path).unwrap());
        let shape = Shape {
            robots: 2,
            fields: 1,
            states: 1,
            actions: 3,
        };
        let mut q = QTable::from_vec(shape, vec![0.1, 0.2, 0.3, 9.0, 9.0, 9.0]).unwrap();
        let mut good = ExpertiseRecord::default();
        good.record(0.9, 0.1);
        let records = [good, ExpertiseRecord::default()];
        let rep = share_round(
            &mut strategy,
            &mut q,
            &records,
            &mut ShareScratch::default(),
        )
        .unwrap();
        assert_eq!(rep.fields[0].scores[1], 0.0);
        assert_eq!(rep.fields[0].weights, Some(vec![1.0, 0.0]));
        assert_eq!(q.block(1, 0), &[0.1, 0.2, 0.3]);
    }
}
