//! The one request -> planner call: warm starts and cancels, without Zenoh. Every plan is
//! checked with the validator.

use planner::validate::validate;
use planner::{Action, Plan, Problem, RobotModel};
use planner_service::answer;
use protocol::planning::{PlanErrorKind, PlanRequest, PlanResult};
use protocol::{Header, VERSION};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn problem(seed: u64) -> Problem {
    planner::instances::generate(&planner::instances::GenSpec {
        objects: 8,
        density: 0.3,
        table: planner::scene::Table {
            width: 1000.0,
            height: 1000.0,
        },
        robot: RobotModel::Mobile,
        robot_start: None,
        manipulation_cost: 1.0,
        seed,
        reach: None,
        stop_cost: None,
    })
    .expect("generate")
}

fn request(p: &Problem, algorithm: &str, iterations: Option<u64>) -> PlanRequest {
    PlanRequest {
        v: VERSION,
        request_id: "r".into(),
        header: Header::table(),
        problem: p.to_instance(),
        algorithm: algorithm.into(),
        timeout_s: 5.0,
        iterations,
        seed: 1,
        warm_start: None,
    }
}

fn solved(req: &PlanRequest) -> Plan {
    match answer(req, None, &mut |_| {}).result {
        PlanResult::Solved { plan } => plan,
        other => panic!("{other:?}"),
    }
}

/// A valid warm start bounds the answer: with a budget too small to match it, the answer
/// is the warm start itself, never worse; the statistic says so.
#[test]
fn a_valid_warm_start_is_never_beaten_by_a_worse_answer() {
    let p = problem(3);
    let good = solved(&request(&p, "strap", Some(4000)));
    let good_cost = validate(&p, &good).unwrap();
    let mut req = request(&p, "trlb", Some(1));
    let alone = solved(&req);
    req.warm_start = Some(good.clone());
    let with = solved(&req);
    let cost = validate(&p, &with).expect("a valid answer");
    assert!(cost <= good_cost + 1e-9, "{cost} > warm start {good_cost}");
    assert!(cost <= validate(&p, &alone).unwrap() + 1e-9);
    // The case this test is about: the search alone does worse than the warm start.
    assert!(
        alone.cost > good_cost + 1e-9,
        "precondition: one TRLB iteration ({}) is worse than the warm start ({good_cost})",
        alone.cost
    );
    assert_eq!(
        with.actions, good.actions,
        "the cheaper warm start is returned"
    );
    let note = with.stats["warm_start"].as_str().unwrap().to_string();
    assert!(note.starts_with("returned:"), "{note}");
}

/// A valid warm start worse than what the search finds is not returned; the statistic
/// says it was not better.
#[test]
fn a_worse_warm_start_gives_way_to_a_better_answer() {
    let p = problem(3);
    let worse = solved(&request(&p, "trlb", Some(1)));
    let worse_cost = validate(&p, &worse).unwrap();
    let mut req = request(&p, "strap", Some(4000));
    req.warm_start = Some(worse.clone());
    let with = solved(&req);
    let cost = validate(&p, &with).expect("a valid answer");
    assert!(
        cost < worse_cost - 1e-9,
        "precondition: STRAP ({cost}) beats one TRLB iteration ({worse_cost})"
    );
    assert_ne!(with.actions, worse.actions);
    let note = with.stats["warm_start"].as_str().unwrap().to_string();
    assert!(note.starts_with("not better"), "{note}");
}

/// An invalid warm start (an object that does not exist) is ignored, with the reason.
#[test]
fn an_invalid_warm_start_is_ignored_and_named() {
    let p = problem(4);
    let mut req = request(&p, "strap", Some(2000));
    let mut bad = solved(&req);
    bad.actions
        .push(Action::new(99, bad.actions[0].pick, bad.actions[0].place));
    req.warm_start = Some(bad);
    let plan = solved(&req);
    validate(&p, &plan).expect("a valid answer");
    let note = plan.stats["warm_start"].as_str().unwrap();
    assert!(note.starts_with("ignored:"), "{note}");
    assert!(note.contains("99"), "the bad object is named: {note}");
}

/// A request cancelled before it starts finds no plan and says `cancelled`; with a valid
/// warm start it answers the warm start instead.
#[test]
fn a_cancelled_request_answers_cancelled_or_its_warm_start() {
    let p = problem(5);
    let warm = solved(&request(&p, "strap", Some(2000)));
    let req = request(&p, "strap", None);
    let flag = Arc::new(AtomicBool::new(true));
    match answer(&req, Some(flag.clone()), &mut |_| {}).result {
        PlanResult::Error { kind, message } => {
            assert_eq!(kind, PlanErrorKind::Cancelled, "{message}")
        }
        PlanResult::Solved { plan } => panic!("planned despite the cancel: {plan:?}"),
    }
    let req = PlanRequest {
        warm_start: Some(warm.clone()),
        ..req
    };
    let PlanResult::Solved { plan } = answer(&req, Some(flag), &mut |_| {}).result else {
        panic!("the warm start is answered")
    };
    assert_eq!(plan.actions, warm.actions);
    validate(&p, &plan).unwrap();
}

/// The limits of `protocol::limits` are refused as bad requests naming the limit, before any
/// planning: budgets over the cap, and more objects than a task may have.
#[test]
fn requests_over_the_limits_are_refused_naming_them() {
    use protocol::limits::{MAX_OBJECTS, MAX_PLAN_ITERATIONS, MAX_PLAN_TIMEOUT_S};
    let refused = |req: &PlanRequest| match answer(req, None, &mut |_| {}).result {
        PlanResult::Error {
            kind: PlanErrorKind::BadRequest,
            message,
        } => message,
        other => panic!("not refused: {other:?}"),
    };
    let p = problem(3);
    let mut req = request(&p, "trlb", None);
    req.timeout_s = MAX_PLAN_TIMEOUT_S + 1.0;
    assert!(refused(&req).contains("timeout_s"), "{}", refused(&req));
    req.timeout_s = 5.0;
    req.iterations = Some(MAX_PLAN_ITERATIONS + 1);
    assert!(refused(&req).contains("iterations"));
    req.iterations = None;
    let many = MAX_OBJECTS + 1;
    req.problem.start = (0..many)
        .map(|i| planner::Point {
            x: i as f64,
            y: 0.0,
        })
        .collect();
    req.problem.goal = req.problem.start.clone();
    let m = refused(&req);
    assert!(m.contains(&format!("{many} objects")), "{m}");
    // At the limits themselves, a request is planned.
    let mut ok = request(&p, "trlb", Some(MAX_PLAN_ITERATIONS));
    ok.timeout_s = MAX_PLAN_TIMEOUT_S;
    validate(&p, &solved(&ok)).unwrap();
}
