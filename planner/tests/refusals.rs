//! Instance loading refuses bad input with a message naming the field and object, and
//! never panics.

use planner::{Problem, ProblemError};
use serde_json::{Value, json};

fn base() -> Value {
    json!({
        "table": {"width": 1000.0, "height": 1000.0},
        "radius": 50.0,
        "manipulation_cost": 1.0,
        "robot": {"model": "mobile", "start": [500.0, 0.0]},
        "start": [[100.0, 100.0], [300.0, 100.0], [500.0, 500.0]],
        "goal": [[900.0, 900.0], [700.0, 900.0], [500.0, 700.0]],
        "provenance": "extra fields are allowed"
    })
}

fn refuse(v: &Value) -> String {
    let err = Problem::from_json(&v.to_string()).expect_err("must be refused");
    err.to_string()
}

#[test]
fn a_good_instance_loads_and_round_trips() {
    let p = Problem::from_json(&base().to_string()).unwrap();
    assert_eq!(p.len(), 3);
    let again = Problem::from_json(&p.to_json()).unwrap();
    assert_eq!(p, again);
}

#[test]
fn malformed_json() {
    let err = Problem::from_json("{\"table\": ").unwrap_err();
    assert!(matches!(err, ProblemError::Json(_)));
    assert!(err.to_string().contains("malformed"));
    // NaN is not JSON; serde refuses it as malformed.
    let err = Problem::from_json(&base().to_string().replace("50.0", "NaN")).unwrap_err();
    assert!(matches!(err, ProblemError::Json(_)));
}

#[test]
fn missing_field() {
    let mut v = base();
    v.as_object_mut().unwrap().remove("radius");
    assert!(refuse(&v).contains("radius"));
}

#[test]
fn not_finite_numbers() {
    // JSON cannot spell infinity, but an out-of-range literal or the API can.
    let text = base()
        .to_string()
        .replace("\"radius\":50.0", "\"radius\":1e999");
    assert!(Problem::from_json(&text).is_err());
    let mut inst: planner::Instance = serde_json::from_value(base()).unwrap();
    inst.start[1].y = f64::INFINITY;
    let msg = Problem::new(inst).unwrap_err().to_string();
    assert!(msg.contains("start[1].y"), "{msg}");
    let mut inst: planner::Instance = serde_json::from_value(base()).unwrap();
    inst.radius = f64::NAN;
    assert!(
        Problem::new(inst)
            .unwrap_err()
            .to_string()
            .contains("radius")
    );
}

#[test]
fn non_positive_radius_or_table() {
    let mut v = base();
    v["radius"] = json!(0.0);
    assert!(refuse(&v).contains("radius must be positive"));
    let mut v = base();
    v["table"]["width"] = json!(-5.0);
    assert!(refuse(&v).contains("table.width"));
    let mut v = base();
    v["table"]["height"] = json!(0.0);
    assert!(refuse(&v).contains("table.height"));
}

#[test]
fn length_mismatch() {
    let mut v = base();
    v["goal"].as_array_mut().unwrap().pop();
    let msg = refuse(&v);
    assert!(
        msg.contains("start has 3") && msg.contains("goal has 2"),
        "{msg}"
    );
}

#[test]
fn disk_not_wholly_on_table() {
    let mut v = base();
    v["goal"][2] = json!([980.0, 500.0]);
    let msg = refuse(&v);
    assert!(
        msg.contains("goal[2]") && msg.contains("not wholly on"),
        "{msg}"
    );
    let mut v = base();
    v["start"][0] = json!([49.0, 500.0]);
    assert!(refuse(&v).contains("start[0]"));
}

#[test]
fn overlapping_disks_within_start_or_goal() {
    let mut v = base();
    v["start"][1] = json!([190.0, 100.0]);
    let msg = refuse(&v);
    assert!(
        msg.contains("start") && msg.contains("objects 0 and 1 overlap"),
        "{msg}"
    );
    let mut v = base();
    v["goal"][2] = json!([700.0, 850.0]);
    let msg = refuse(&v);
    assert!(
        msg.contains("goal") && msg.contains("objects 1 and 2"),
        "{msg}"
    );
    // Touching (exactly 2R) is allowed.
    let mut v = base();
    v["start"][1] = json!([200.0, 100.0]);
    assert!(Problem::from_json(&v.to_string()).is_ok());
}

#[test]
fn unknown_robot_model() {
    let mut v = base();
    v["robot"]["model"] = json!("legged");
    let msg = refuse(&v);
    assert!(
        msg.contains("legged") && msg.contains("stationary"),
        "{msg}"
    );
}

#[test]
fn robot_start_off_table_and_negative_mc() {
    let mut v = base();
    v["robot"]["start"] = json!([500.0, -10.0]);
    assert!(refuse(&v).contains("robot.start"));
    let mut v = base();
    v["manipulation_cost"] = json!(-1.0);
    assert!(refuse(&v).contains("manipulation_cost"));
}

#[test]
fn manipulation_cost_defaults_to_one() {
    let mut v = base();
    v.as_object_mut().unwrap().remove("manipulation_cost");
    assert_eq!(
        Problem::from_json(&v.to_string())
            .unwrap()
            .manipulation_cost(),
        1.0
    );
}

#[test]
fn garbage_never_panics() {
    for text in [
        "",
        "null",
        "[]",
        "{}",
        "{\"start\": 5}",
        "\u{0}",
        "{\"table\": {\"width\": \"wide\"}}",
    ] {
        assert!(Problem::from_json(text).is_err(), "{text:?}");
    }
}
