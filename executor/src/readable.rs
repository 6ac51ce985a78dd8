//! Text for a person: poses and points as event details say them (`to (0.71, -0.35) m, yaw
//! 90 deg`; the structured fields ride beside them in `EventData` for tools), and the
//! status's metrics (`operator status --metrics`): where the task's time went, what was
//! recovered and why, how far the base walked, and the plan's cost against the cost of what
//! was carried out. The JSON beside it stays the record for tools.

use protocol::Pose2;
use protocol::operator::Status;
use std::fmt::Write;

/// A point on the table in metres, to the centimetre: `(0.71, -0.35) m`.
pub fn point(p: [f64; 2]) -> String {
    format!("({:.2}, {:.2}) m", p[0], p[1])
}

/// A base pose: its point and its heading in whole degrees, `(0.71, -0.35) m, yaw 90 deg`.
pub fn pose(p: &Pose2) -> String {
    format!("{}, yaw {:.0} deg", point([p.x, p.y]), p.yaw.to_degrees())
}

/// The order the step kinds are shown in; a kind not listed follows, by name.
const STEP_ORDER: [&str; 4] = ["observe", "navigate", "pick", "place"];

/// The metrics of `st` as lines of text; one line saying there are none when it carries
/// none (no task since the executor started).
pub fn metrics_text(st: &Status) -> String {
    let task = st.task_id.as_deref().unwrap_or("-");
    let Some(m) = &st.metrics else {
        return format!("task {task}: no metrics (no task has run)\n");
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "task {task} ({:?}): {:.1} s, {} of {} actions of the plan done, {} replans, {} \
         faults recovered",
        st.state, m.elapsed_s, st.done, st.total, st.replans, st.faults_recovered
    );
    let mut kinds: Vec<(&str, f64)> = STEP_ORDER
        .iter()
        .filter_map(|k| m.step_s.get(*k).map(|s| (*k, *s)))
        .collect();
    kinds.extend(
        m.step_s
            .iter()
            .filter(|(k, _)| !STEP_ORDER.contains(&k.as_str()))
            .map(|(k, s)| (k.as_str(), *s)),
    );
    let wait = m.plan_wait_s.unwrap_or(0.0);
    let accounted: f64 = kinds.iter().map(|(_, s)| s).sum::<f64>() + wait;
    let mut time: Vec<String> = kinds
        .iter()
        .map(|(k, s)| format!("{k} {s:.1} s ({:.0}%)", share(*s, m.elapsed_s)))
        .collect();
    time.push(format!(
        "waiting for a plan {wait:.1} s ({:.0}%)",
        share(wait, m.elapsed_s)
    ));
    time.push(format!(
        "the rest {:.1} s",
        (m.elapsed_s - accounted).max(0.0)
    ));
    let _ = writeln!(out, "  time: {}", time.join(", "));
    let by: Vec<String> = m
        .failed_by
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let _ = writeln!(
        out,
        "  robot goals: {} sent, {} failed{}",
        m.goals_sent,
        m.goals_failed,
        if by.is_empty() {
            String::new()
        } else {
            format!(" ({})", by.join(", "))
        }
    );
    if let Some(w) = m.base_walk_m {
        let _ = writeln!(out, "  base walk: {w:.2} m");
    }
    let cost = |c: Option<f64>| c.map_or("-".to_string(), |c| format!("{c:.0}"));
    let _ = writeln!(
        out,
        "  cost (planner units): plan in use {}, first plan {}, carried out {}",
        cost(m.plan_cost),
        cost(m.first_plan_cost),
        cost(m.executed_cost)
    );
    if m.counts.is_empty() {
        let _ = writeln!(out, "  recoveries and perception rules: none fired");
    } else {
        let rules: Vec<String> = m.counts.iter().map(|(k, n)| format!("{k} {n}")).collect();
        let _ = writeln!(
            out,
            "  recoveries and perception rules: {}",
            rules.join(", ")
        );
    }
    out
}

fn share(part: f64, whole: f64) -> f64 {
    if whole > 0.0 {
        100.0 * part / whole
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::operator::{Metrics, State};

    fn status(metrics: Option<Metrics>) -> Status {
        Status {
            task_id: Some("t-1".into()),
            state: State::Succeeded,
            done: 3,
            total: 3,
            replans: 1,
            metrics,
            ..Status::idle()
        }
    }

    #[test]
    fn the_time_is_split_by_step_kind_and_the_rest_is_what_no_step_took() {
        let mut m = Metrics {
            elapsed_s: 100.0,
            goals_sent: 9,
            goals_failed: 1,
            plan_wait_s: Some(5.0),
            base_walk_m: Some(3.456),
            executed_cost: Some(21000.4),
            plan_cost: Some(20000.0),
            ..Metrics::default()
        };
        for (k, s) in [
            ("place", 20.0),
            ("observe", 30.0),
            ("navigate", 10.0),
            ("pick", 25.0),
        ] {
            m.step_s.insert(k.into(), s);
        }
        m.step_s.insert("stow".into(), 2.0);
        m.counts.insert("grasp.turned".into(), 2);
        m.failed_by.insert("pick.grasp_missed".into(), 1);
        let text = metrics_text(&status(Some(m)));
        assert!(
            text.starts_with("task t-1 (Succeeded): 100.0 s, 3 of 3 actions"),
            "{text}"
        );
        assert!(
            text.contains(
                "time: observe 30.0 s (30%), navigate 10.0 s (10%), pick 25.0 s (25%), place \
                 20.0 s (20%), stow 2.0 s (2%), waiting for a plan 5.0 s (5%), the rest 8.0 s"
            ),
            "{text}"
        );
        assert!(
            text.contains("robot goals: 9 sent, 1 failed (pick.grasp_missed 1)"),
            "{text}"
        );
        assert!(text.contains("base walk: 3.46 m"), "{text}");
        assert!(
            text.contains("plan in use 20000, first plan -, carried out 21000"),
            "{text}"
        );
        assert!(text.contains("rules: grasp.turned 2"), "{text}");
    }

    #[test]
    fn poses_and_points_read_as_a_person_says_them() {
        let p = Pose2::new(0.705_568_074_558_296_2, -0.35, std::f64::consts::FRAC_PI_2);
        assert_eq!(pose(&p), "(0.71, -0.35) m, yaw 90 deg");
        assert_eq!(point([1.6, 0.104]), "(1.60, 0.10) m");
        assert_eq!(
            pose(&Pose2::new(0.0, 0.0, -3.0)),
            "(0.00, 0.00) m, yaw -172 deg"
        );
    }

    #[test]
    fn no_task_no_metrics() {
        let text = metrics_text(&Status::idle());
        assert_eq!(text, "task -: no metrics (no task has run)\n");
        let text = metrics_text(&status(Some(Metrics::default())));
        assert!(
            text.contains("none fired") && !text.contains("NaN"),
            "{text}"
        );
    }
}
