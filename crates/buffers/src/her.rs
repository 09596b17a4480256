//! Hindsight relabelling settings: the goal strategy and `replay_k` (docs/ddpg-her.md).

use crate::BufferError;

/// Where a relabelled goal comes from (HER, Andrychowicz et al.; SB3's `GoalSelectionStrategy`).
///
/// Indices refer to the `T + 1` achieved goals of a [`herd_core::Episode`]: `achieved_goal[0]`
/// is the state before the first action, `achieved_goal[t + 1]` the state after action `t`.
/// For a transition `t` (in `0..T`):
///
/// * `Future`: `achieved_goal[t']` with `t'` uniform in `t + 1 ..= T` (strictly after the
///   transition's own start, the reference's `future_offset` convention; `t' = t + 1` is the
///   goal the transition itself achieved).
/// * `Final`: `achieved_goal[T]`, the last achieved goal of the episode.
/// * `Episode`: `achieved_goal[t']` with `t'` uniform in `1 ..= T`.
/// * `None`: the goal is never replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum GoalStrategy {
    /// A goal achieved later in the same episode (the baselines default).
    #[default]
    Future,
    /// The goal achieved at the episode's end.
    Final,
    /// A goal achieved anywhere in the same episode.
    Episode,
    /// No relabelling: every row keeps its desired goal.
    None,
}

impl GoalStrategy {
    /// Lower-case name, as configs spell it.
    pub fn name(self) -> &'static str {
        match self {
            GoalStrategy::Future => "future",
            GoalStrategy::Final => "final",
            GoalStrategy::Episode => "episode",
            GoalStrategy::None => "none",
        }
    }
}

/// Hindsight relabelling options, applied when a batch is sampled.
///
/// With the `serde` feature a missing key takes its value from [`HerConfig::default`] and an
/// unknown key is refused; `relabel_only_if_object_moved` is spelt `relabel_only_if_moved`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct HerConfig {
    /// Goal source of relabelled rows. Default `Future` (docs/ddpg-her.md).
    pub strategy: GoalStrategy,
    /// Ratio of relabelled to original goals; relabel probability is
    /// `future_p = 1 - 1 / (1 + replay_k)`. Default 4 (future_p = 0.8).
    pub replay_k: f32,
    /// The student report's option (docs/experiments.md): relabel rows of an episode only if its achieved goal moved more than
    /// this distance (goal units, Euclidean) away from its initial value at some step of the
    /// episode. `None` (default): every episode is eligible.
    #[cfg_attr(feature = "serde", serde(rename = "relabel_only_if_moved"))]
    pub relabel_only_if_object_moved: Option<f32>,
}

impl Default for HerConfig {
    fn default() -> Self {
        HerConfig {
            strategy: GoalStrategy::Future,
            replay_k: 4.0,
            relabel_only_if_object_moved: None,
        }
    }
}

impl HerConfig {
    /// No relabelling at all (plain experience replay).
    pub fn none() -> Self {
        HerConfig {
            strategy: GoalStrategy::None,
            replay_k: 0.0,
            relabel_only_if_object_moved: None,
        }
    }

    /// The reference's `future` strategy with the given `replay_k`.
    pub fn future(replay_k: f32) -> Self {
        HerConfig {
            strategy: GoalStrategy::Future,
            replay_k,
            relabel_only_if_object_moved: None,
        }
    }

    /// Probability that a sampled row gets a new goal: `1 - 1 / (1 + replay_k)`, 0 for
    /// [`GoalStrategy::None`].
    pub fn future_p(&self) -> f32 {
        match self.strategy {
            GoalStrategy::None => 0.0,
            _ => 1.0 - 1.0 / (1.0 + self.replay_k),
        }
    }

    /// Whether any row can be relabelled under this configuration.
    pub fn relabels(&self) -> bool {
        self.future_p() > 0.0
    }

    /// Checks `replay_k >= 0` and a finite, non-negative movement threshold.
    pub fn validate(&self) -> Result<(), BufferError> {
        if !(self.replay_k.is_finite() && self.replay_k >= 0.0) {
            return Err(BufferError::InvalidConfig {
                config: "HerConfig",
                field: "replay_k",
                value: self.replay_k,
                expected: "a finite value >= 0",
            });
        }
        if let Some(threshold) = self.relabel_only_if_object_moved
            && !(threshold.is_finite() && threshold >= 0.0)
        {
            return Err(BufferError::InvalidConfig {
                config: "HerConfig",
                field: "relabel_only_if_object_moved",
                value: threshold,
                expected: "a finite distance >= 0",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn future_p_follows_replay_k() {
        assert_eq!(HerConfig::future(4.0).future_p(), 0.8);
        assert_eq!(HerConfig::future(0.0).future_p(), 0.0);
        assert_eq!(HerConfig::future(1.0).future_p(), 0.5);
        assert_eq!(
            HerConfig {
                strategy: GoalStrategy::None,
                ..HerConfig::future(4.0)
            }
            .future_p(),
            0.0
        );
    }

    #[test]
    fn invalid_configs_are_refused() {
        assert!(HerConfig::future(-1.0).validate().is_err());
        assert!(HerConfig::future(f32::NAN).validate().is_err());
        let moved = HerConfig {
            relabel_only_if_object_moved: Some(-0.1),
            ..HerConfig::default()
        };
        assert!(matches!(
            moved.validate(),
            Err(BufferError::InvalidConfig {
                field: "relabel_only_if_object_moved",
                ..
            })
        ));
        HerConfig::default().validate().unwrap();
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serde_fills_missing_keys_from_default_and_refuses_unknown_ones() {
        let her: HerConfig = serde_json::from_str(r#"{"strategy": "final"}"#).unwrap();
        assert_eq!(
            her,
            HerConfig {
                strategy: GoalStrategy::Final,
                ..HerConfig::default()
            }
        );
        let moved: HerConfig = serde_json::from_str(r#"{"relabel_only_if_moved": 0.5}"#).unwrap();
        assert_eq!(moved.relabel_only_if_object_moved, Some(0.5));
        let err = serde_json::from_str::<HerConfig>(r#"{"replay_kk": 2}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("replay_kk"), "{err}");
        let back: HerConfig =
            serde_json::from_str(&serde_json::to_string(&moved).unwrap()).unwrap();
        assert_eq!(back, moved);
    }
}
