//! What the fixture tests and the decoder fuzz tests share: where the fixtures are, their
//! names, and the message type each one decodes as.

#![allow(dead_code)] // each test crate uses part of it

use protocol::operator::*;
use protocol::planning::{
    PlanCancel, PlanCancelAck, PlanReply, PlanRequest, PlanUpdate, PlannerLoad,
};
use protocol::robot::*;
use protocol::{CodecError, decode};
use serde::de::DeserializeOwned;
use std::path::PathBuf;

pub fn dir(version: u32) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("fixtures/v{version}"))
}

/// Decodes fixture bytes as the message type of fixture `name`.
pub fn decode_as(name: &str, bytes: &[u8]) -> Result<(), CodecError> {
    fn d<T: DeserializeOwned>(b: &[u8]) -> Result<(), CodecError> {
        decode::<T>("fixture", b).map(|_| ())
    }
    match name {
        "plan_request" => d::<PlanRequest>(bytes),
        "plan_reply_solved" | "plan_reply_error" => d::<PlanReply>(bytes),
        "plan_update" => d::<PlanUpdate>(bytes),
        "plan_cancel" => d::<PlanCancel>(bytes),
        "plan_cancel_ack" => d::<PlanCancelAck>(bytes),
        "planner_load" => d::<PlannerLoad>(bytes),
        "action_goal_navigate" | "action_goal_pick" | "action_goal_place" => d::<ActionGoal>(bytes),
        "goal_ack" => d::<GoalAck>(bytes),
        "cancel_request" => d::<CancelRequest>(bytes),
        "cancel_ack" => d::<CancelAck>(bytes),
        "action_feedback" => d::<ActionFeedback>(bytes),
        "action_result_succeeded" | "action_result_failed" => d::<ActionResult>(bytes),
        "observe_request" | "observe_request_looking" => d::<ObserveRequest>(bytes),
        "robot_status_request" => d::<RobotStatusRequest>(bytes),
        "robot_status" => d::<RobotStatus>(bytes),
        "heartbeat" => d::<protocol::Heartbeat>(bytes),
        "observation" | "observation_unseen" => d::<Observation>(bytes),
        "ground_truth_request" => d::<GroundTruthRequest>(bytes),
        "ground_truth" => d::<GroundTruth>(bytes),
        "operator_submit" | "operator_pause" | "operator_stop" => d::<OperatorCommand>(bytes),
        "operator_reply" => d::<OperatorReply>(bytes),
        "status" => d::<Status>(bytes),
        "event" => d::<Event>(bytes),
        other => panic!("fixture `{other}` has no message type here"),
    }
}

pub fn stems(version: u32) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir(version))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            p.file_stem().unwrap().to_string_lossy().into_owned()
        })
        .collect();
    files.sort();
    files
}
