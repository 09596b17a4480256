//! The JSON messages of the `/herd/step` and `/herd/episode` channels and their schemas.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// Topic of the per-step messages.
pub const STEP_TOPIC: &str = "/herd/step";
/// Topic of the per-episode summaries.
pub const EPISODE_TOPIC: &str = "/herd/episode";
/// Topic of the optional `foxglove.SceneUpdate` messages.
pub const SCENE_TOPIC: &str = "/herd/scene";

/// Fixed channel ids the writer uses (a reader falls back to them when every channel record
/// was lost in a damaged chunk).
pub const STEP_CHANNEL_ID: u16 = 1;
pub const EPISODE_CHANNEL_ID: u16 = 2;
pub const SCENE_CHANNEL_ID: u16 = 3;

pub const STEP_SCHEMA_NAME: &str = "herd.Step";
pub const EPISODE_SCHEMA_NAME: &str = "herd.EpisodeSummary";

/// One message of `/herd/step`.
///
/// Message `step = t < T` holds the state `s_t` (`observation`, `achieved_goal`,
/// `desired_goal`), the action `a_t` and what applying it gave: `reward`, `is_success` (the
/// info after the step), `terminated`, `truncated`. Message `step = T` has
/// `final_state = true` and holds only the state after the last action; its `desired_goal`
/// repeats the last step's goal and the step fields are absent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct StepMessage {
    pub episode: u64,
    pub step: u64,
    pub final_state: bool,
    pub observation: Vec<f32>,
    pub achieved_goal: Vec<f32>,
    pub desired_goal: Vec<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action: Option<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_success: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminated: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncated: Option<bool>,
}

/// One message of `/herd/episode`, written after the episode's final state. Its presence
/// marks the episode as complete.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EpisodeMessage {
    pub episode: u64,
    /// Number of steps `T`.
    pub length: u64,
    /// Sum of the rewards.
    #[serde(rename = "return")]
    pub episode_return: f32,
    /// `is_success` of the last step.
    pub success: bool,
    /// Seed the environment was reset with, if known.
    pub seed: Option<u64>,
    pub truncated: bool,
}

fn number_array(description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "description": description})
}

/// JSON schema of [`StepMessage`] (encoding `jsonschema`).
pub(crate) fn step_schema() -> Value {
    json!({
        "title": STEP_SCHEMA_NAME,
        "description": "One environment step of a herd episode: state s_t, action a_t and its result; the message with final_state = true holds s_T only",
        "type": "object",
        "properties": {
            "episode": {"type": "integer", "minimum": 0, "description": "Episode index in the file, from 0"},
            "step": {"type": "integer", "minimum": 0, "description": "Step index t, from 0; T on the final state"},
            "final_state": {"type": "boolean", "description": "True on the message holding the state after the last action"},
            "observation": number_array("Observation of s_t"),
            "achieved_goal": number_array("Achieved goal of s_t"),
            "desired_goal": number_array("Desired goal of s_t"),
            "action": number_array("Action a_t (absent on the final state)"),
            "reward": {"type": "number", "description": "Reward of applying a_t"},
            "is_success": {"type": "boolean", "description": "info.is_success after the step"},
            "terminated": {"type": "boolean", "description": "The step reached a terminal state"},
            "truncated": {"type": "boolean", "description": "The step was cut by the time limit or the simulator"}
        },
        "required": ["episode", "step", "final_state", "observation", "achieved_goal", "desired_goal"]
    })
}

/// JSON schema of [`EpisodeMessage`] (encoding `jsonschema`).
pub(crate) fn episode_schema() -> Value {
    json!({
        "title": EPISODE_SCHEMA_NAME,
        "description": "Summary of one herd episode, written after its final state",
        "type": "object",
        "properties": {
            "episode": {"type": "integer", "minimum": 0},
            "length": {"type": "integer", "minimum": 1, "description": "Number of steps T"},
            "return": {"type": "number", "description": "Sum of rewards"},
            "success": {"type": "boolean", "description": "is_success of the last step"},
            "seed": {"type": ["integer", "null"], "minimum": 0, "description": "Reset seed, if known"},
            "truncated": {"type": "boolean"}
        },
        "required": ["episode", "length", "return", "success", "seed", "truncated"]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_values_survive_json_exactly() {
        let values = [
            0.1f32,
            -1.0,
            1e-38,
            3.4028235e38,
            0.333_333_34,
            -0.0,
            12345.679,
        ];
        let message = StepMessage {
            episode: 0,
            step: 0,
            final_state: false,
            observation: values.to_vec(),
            achieved_goal: vec![],
            desired_goal: vec![],
            action: Some(vec![f32::MIN_POSITIVE]),
            reward: Some(-1.0),
            is_success: Some(false),
            terminated: Some(false),
            truncated: Some(false),
        };
        let text = serde_json::to_string(&message).unwrap();
        let back: StepMessage = serde_json::from_str(&text).unwrap();
        for (a, b) in values.iter().zip(&back.observation) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} came back as {b}");
        }
        assert_eq!(back, message);
    }

    #[test]
    fn final_state_omits_step_fields() {
        let message = StepMessage {
            episode: 1,
            step: 50,
            final_state: true,
            observation: vec![1.0],
            achieved_goal: vec![2.0],
            desired_goal: vec![3.0],
            action: None,
            reward: None,
            is_success: None,
            terminated: None,
            truncated: None,
        };
        let value = serde_json::to_value(&message).unwrap();
        assert!(value.get("action").is_none());
        let schema = step_schema();
        for key in schema["required"].as_array().unwrap() {
            assert!(
                value.get(key.as_str().unwrap()).is_some(),
                "required {key} missing"
            );
        }
    }
}
