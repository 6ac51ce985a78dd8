//! One broken plan per validator rule: each must be caught, and named.

mod common;

use common::*;
use planner::validate::{Violation, validate};
use planner::{Budget, Plan, Planner, Point, RobotModel, trlb::Trlb};

fn good() -> (planner::Problem, Plan) {
    let p = generated(12, 0.3, RobotModel::Stationary, 42);
    let plan = Trlb::default()
        .solve(&p, &Budget::unlimited().with_iterations(100))
        .into_plan()
        .unwrap();
    assert!(validate(&p, &plan).is_ok());
    (p, plan)
}

fn recost(p: &planner::Problem, plan: &mut Plan) {
    plan.cost = p.cost_model().plan_cost(p.robot().start, &plan.actions);
}

#[test]
fn unknown_object() {
    let (p, mut plan) = good();
    plan.actions[0].object = 99;
    assert!(matches!(
        validate(&p, &plan),
        Err(Violation::UnknownObject {
            index: 0,
            object: 99,
            ..
        })
    ));
}

#[test]
fn pick_not_where_the_object_lies() {
    let (p, mut plan) = good();
    plan.actions[0].pick.x += 1.0;
    recost(&p, &mut plan);
    assert!(matches!(
        validate(&p, &plan),
        Err(Violation::PickMismatch { index: 0, .. })
    ));
}

#[test]
fn place_off_the_table() {
    let (p, mut plan) = good();
    plan.actions[0].place = Point::new(p.radius() * 0.5, 500.0);
    recost(&p, &mut plan);
    assert!(matches!(
        validate(&p, &plan),
        Err(Violation::PlaceOffTable { index: 0, .. })
    ));
}

#[test]
fn place_colliding_with_another_disk() {
    let (p, mut plan) = good();
    let a = plan.actions[0];
    let other = (0..p.len()).find(|&j| j != a.object).unwrap();
    let near = p.start()[other];
    plan.actions[0].place = Point::new(near.x + p.radius(), near.y);
    recost(&p, &mut plan);
    let v = validate(&p, &plan);
    assert!(
        matches!(
            v,
            Err(Violation::Collision { index: 0, .. }) | Err(Violation::PlaceOffTable { .. })
        ),
        "{v:?}"
    );
    // A clearly on-table collision: put object a exactly onto another object's start.
    plan.actions[0].place = near;
    recost(&p, &mut plan);
    assert!(
        matches!(validate(&p, &plan), Err(Violation::Collision { index: 0, other: o, .. }) if o == other)
    );
}

#[test]
fn final_arrangement_not_the_goal() {
    let (p, mut plan) = good();
    let last = plan.actions.pop().unwrap();
    recost(&p, &mut plan);
    assert!(
        matches!(validate(&p, &plan), Err(Violation::NotAtGoal { object, .. }) if object == last.object)
    );
}

#[test]
fn reported_cost_differs() {
    let (p, mut plan) = good();
    plan.cost += 1.0;
    assert!(matches!(
        validate(&p, &plan),
        Err(Violation::CostMismatch { .. })
    ));
    plan.cost = f64::NAN;
    assert!(matches!(
        validate(&p, &plan),
        Err(Violation::CostMismatch { .. })
    ));
}

#[test]
fn messages_name_what_is_wrong() {
    let (p, mut plan) = good();
    plan.actions[1].object = 77;
    let msg = validate(&p, &plan).unwrap_err().to_string();
    assert!(msg.contains("action 1") && msg.contains("77"), "{msg}");
}
