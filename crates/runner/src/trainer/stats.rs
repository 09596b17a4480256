//! What an epoch accumulates between its cycles: update figures and training-episode
//! outcomes. Part of the trainer's state (a run stopped mid-epoch resumes with them).

use crate::agent::StepStats;

/// Sum and count of an optional figure.
pub type SumCount = (f64, u64);

/// Running sums of update figures over an epoch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateMeans {
    /// Updates summed.
    pub n: u64,
    /// Sum of critic losses.
    pub critic: f64,
    /// Sum of mean Q values.
    pub q: f64,
    /// Actor losses (summed over the updates that trained the actor).
    pub actor: SumCount,
    /// Behaviour-cloning losses.
    pub bc: SumCount,
    /// Q-filter acceptance rates.
    pub qf: SumCount,
    /// Supervised critic losses.
    pub sup: SumCount,
}

impl UpdateMeans {
    /// Adds one update's figures.
    pub fn add(&mut self, s: &StepStats) {
        self.n += 1;
        self.critic += s.critic_loss as f64;
        self.q += s.mean_q as f64;
        for (acc, v) in [
            (&mut self.actor, s.actor_loss),
            (&mut self.bc, s.bc_loss),
            (&mut self.qf, s.q_filter_accept),
            (&mut self.sup, s.supervised_loss),
        ] {
            if let Some(v) = v {
                acc.0 += v as f64;
                acc.1 += 1;
            }
        }
    }

    /// Mean of an optional figure; `None` when it was never measured.
    pub fn mean(acc: SumCount) -> Option<f64> {
        (acc.1 > 0).then(|| acc.0 / acc.1 as f64)
    }

    /// Mean of an always-measured figure over the epoch's updates; `None` without updates.
    pub fn mean_of(&self, sum: f64) -> Option<f64> {
        (self.n > 0).then(|| sum / self.n as f64)
    }
}

/// Outcomes of the epoch's training episodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeSums {
    /// Successful episodes.
    pub success: f64,
    /// Sum of returns.
    pub ret: f64,
    /// Episodes summed.
    pub n: u64,
}

impl EpisodeSums {
    /// Share of successful episodes; `None` for no episode.
    pub fn success_rate(&self) -> Option<f64> {
        (self.n > 0).then(|| self.success / self.n as f64)
    }
    /// Mean return; `None` for no episode.
    pub fn mean_return(&self) -> Option<f64> {
        (self.n > 0).then(|| self.ret / self.n as f64)
    }
}

/// What one epoch has gathered so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpochSums {
    /// The epoch's update figures.
    pub updates: UpdateMeans,
    /// The epoch's training episodes.
    pub train: EpisodeSums,
}

/// The deterministic test episodes of one epoch, summed over every worker.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TestOutcome {
    /// Successful test episodes.
    pub success: f64,
    /// Sum of test returns.
    pub ret: f64,
    /// Test episodes.
    pub n: f64,
    /// Sum over rounds of each round's mean Q, and the number of rounds.
    pub q: f64,
    /// Number of rounds summed in `q`.
    pub rounds: f64,
}

impl TestOutcome {
    /// Success rate; `None` ("no data") without test episodes.
    pub fn success_rate(&self) -> Option<f64> {
        (self.n > 0.0).then(|| self.success / self.n)
    }
    /// Mean test return; `None` for no test episode.
    pub fn mean_return(&self) -> Option<f64> {
        (self.n > 0.0).then(|| self.ret / self.n)
    }
    /// Mean Q over the rounds; `None` for no round.
    pub fn mean_q(&self) -> Option<f64> {
        (self.rounds > 0.0).then(|| self.q / self.rounds)
    }
}
