//! The `planner` binary's exit codes and files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_planner"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planner-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn gen_instance(dir: &Path, n: usize, density: f64, seed: u64) -> PathBuf {
    let f = dir.join(format!("i{n}_{seed}.json"));
    let st = bin()
        .args([
            "generate",
            "--objects",
            &n.to_string(),
            "--density",
            &density.to_string(),
        ])
        .args(["--robot", "mobile", "--seed", &seed.to_string(), "-o"])
        .arg(&f)
        .status()
        .unwrap();
    assert!(st.success());
    f
}

#[test]
fn solve_validate_render_round_trip() {
    let d = tmp("ok");
    let inst = gen_instance(&d, 15, 0.3, 1);
    let plan = d.join("plan.json");
    let out = bin()
        .args(["solve"])
        .arg(&inst)
        .args(["--algorithm", "trlb", "--seed", "2", "--timeout", "5", "-o"])
        .arg(&plan)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = bin()
        .arg("validate")
        .arg(&inst)
        .arg(&plan)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("valid"));
    let svg = d.join("plan.svg");
    assert!(
        bin()
            .arg("render")
            .arg(&inst)
            .arg(&plan)
            .arg("-o")
            .arg(&svg)
            .status()
            .unwrap()
            .success()
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert_eq!(
        text.matches("stroke-dasharray").count(),
        15,
        "one dashed goal per object"
    );
}

#[test]
fn generate_is_deterministic() {
    let d = tmp("gen");
    let a = std::fs::read(gen_instance(&d, 20, 0.3, 9)).unwrap();
    let b_path = d.join("again.json");
    assert!(
        bin()
            .args([
                "generate",
                "--objects",
                "20",
                "--density",
                "0.3",
                "--robot",
                "mobile",
                "--seed",
                "9",
                "-o"
            ])
            .arg(&b_path)
            .status()
            .unwrap()
            .success()
    );
    assert_eq!(a, std::fs::read(b_path).unwrap());
}

#[test]
fn invalid_instance_exits_2_without_plan_file() {
    let d = tmp("bad");
    let inst = d.join("bad.json");
    std::fs::write(&inst, "{\"table\": {\"width\": 1000, \"height\": 1000}, \"radius\": 50, \"robot\": {\"model\": \"mobile\", \"start\": [0,0]}, \"start\": [[100,100],[120,100]], \"goal\": [[500,500],[800,800]]}").unwrap();
    let plan = d.join("plan.json");
    let out = bin()
        .arg("solve")
        .arg(&inst)
        .arg("-o")
        .arg(&plan)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("objects 0 and 1 overlap"), "{err}");
    assert!(!plan.exists());
}

#[test]
fn no_plan_within_budget_exits_3_without_plan_file() {
    let d = tmp("budget");
    let inst = d.join("dense.json");
    assert!(
        bin()
            .args([
                "generate",
                "--objects",
                "120",
                "--density",
                "0.45",
                "--robot",
                "stationary",
                "--seed",
                "9",
                "-o"
            ])
            .arg(&inst)
            .status()
            .unwrap()
            .success()
    );
    let plan = d.join("plan.json");
    let out = bin()
        .arg("solve")
        .arg(&inst)
        .args(["--iterations", "0", "-o"])
        .arg(&plan)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("no plan found"));
    assert!(!plan.exists());
}

#[test]
fn invalid_plan_exits_1_naming_the_violation() {
    let d = tmp("inv");
    let inst = gen_instance(&d, 8, 0.2, 3);
    let plan = d.join("plan.json");
    assert!(
        bin()
            .arg("solve")
            .arg(&inst)
            .arg("-o")
            .arg(&plan)
            .status()
            .unwrap()
            .success()
    );
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    v["cost"] = serde_json::json!(1.0);
    std::fs::write(&plan, v.to_string()).unwrap();
    let out = bin()
        .arg("validate")
        .arg(&inst)
        .arg(&plan)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("reported cost"));
}

#[test]
fn import_trlb_builds_a_valid_instance() {
    let d = tmp("imp");
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benchmarks/trlb-disks/D=0.2/n=30");
    let out_path = d.join("t.json");
    let st = bin()
        .arg("import-trlb")
        .arg(src.join("4_30_0.2.json"))
        .arg(src.join("5_30_0.2.json"))
        .args(["--robot", "stationary", "-o"])
        .arg(&out_path)
        .status()
        .unwrap();
    assert!(st.success());
    let p = planner::Problem::from_json(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(p.len(), 30);
    assert!((p.radius() - planner::instances::radius_for_density(30, 0.2, p.table())).abs() < 1e-6);
}

#[test]
fn strap_ablation_flags_are_wired_and_refused_elsewhere() {
    let d = tmp("ablation");
    let inst = gen_instance(&d, 5, 0.3, 4);
    let plan = d.join("plan.json");
    let out = bin()
        .args(["solve", "--algorithm", "strap", "--no-goal-attempting"])
        .args([
            "--no-refinement",
            "--no-robot-in-state",
            "--buffer-samples",
            "5",
        ])
        .args(["--iterations", "20000", "-o"])
        .arg(&plan)
        .arg(&inst)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(v["stats"]["goal_attempts"], 0);
    assert_eq!(v["stats"]["buffer_samples"], 5);
    assert_eq!(
        v["stats"]["cost_before_refinement"],
        v["stats"]["cost_after_refinement"]
    );
    let st = bin()
        .arg("validate")
        .arg(&inst)
        .arg(&plan)
        .status()
        .unwrap();
    assert!(st.success());
    let out = bin()
        .args(["solve", "--algorithm", "trlb", "--no-refinement", "-o"])
        .arg(&plan)
        .arg(&inst)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("do not apply to trlb"));
}
