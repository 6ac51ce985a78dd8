//! The benchmark harness on a tiny config: results decode and hold validated costs, the
//! report's files exist and parse, and a rerun skips finished runs.

use planner::bench::{self, BenchConfig};

fn config() -> BenchConfig {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../benchmarks/trlb-disks/D=0.2");
    BenchConfig::from_json(&format!(
        r#"{{"name": "tiny",
            "algorithms": [{{"name": "trlb"}}, {{"name": "strap", "no_refinement": true}}],
            "robots": ["mobile"],
            "instances": {{"kind": "trlb", "dir": {dir:?}, "ns": [10], "pairs": [0, 1]}},
            "budgets_s": [0.2],
            "seeds": [3]}}"#
    ))
    .unwrap()
}

#[test]
fn runs_report_and_resume() {
    let tmp = std::env::temp_dir().join(format!("bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let results = tmp.join("results.jsonl");
    let cfg = config();
    assert_eq!(cfg.runs().len(), 4);
    assert_eq!(bench::run(&cfg, &results, 2).unwrap(), 4);
    let rs = bench::read_results(&results).unwrap();
    assert_eq!(rs.len(), 4);
    for r in &rs {
        assert!(r.success, "{r:?}");
        let c = r.cost.unwrap();
        assert!(c >= r.lower_bound - 1e-6, "{} below its bound", r.id);
        assert!(
            (r.trace.last().unwrap().1 - c).abs() < 1e-6 * c || r.algorithm.starts_with("strap")
        );
        assert!(r.time_to_first_s.unwrap() <= r.total_s);
    }
    assert!(rs.iter().any(|r| r.algorithm == "strap-noref"));
    // Resume: nothing left; then drop one line and exactly that run is redone.
    assert_eq!(bench::run(&cfg, &results, 2).unwrap(), 0);
    let text = std::fs::read_to_string(&results).unwrap();
    let kept: Vec<&str> = text.lines().skip(1).collect();
    std::fs::write(&results, kept.join("\n") + "\n").unwrap();
    assert_eq!(bench::run(&cfg, &results, 1).unwrap(), 1);
    assert_eq!(bench::read_results(&results).unwrap().len(), 4);
    // Report.
    let files =
        bench::report(&bench::read_results(&results).unwrap(), &tmp.join("report")).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "summary.md",
        "success.svg",
        "cost.svg",
        "actions.svg",
        "time.svg",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    let md = std::fs::read_to_string(tmp.join("report/summary.md")).unwrap();
    assert_eq!(
        md.lines()
            .filter(|l| l.starts_with("| strap") || l.starts_with("| trlb"))
            .count(),
        2
    );
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
    {
        let s = std::fs::read_to_string(f).unwrap();
        assert!(s.starts_with("<svg") && s.ends_with("</svg>"));
        assert_eq!(
            s.matches("<polyline").count(),
            2,
            "{}: one line per algorithm",
            f.display()
        );
    }
}

#[test]
fn bad_configs_are_refused_by_name() {
    let e = BenchConfig::from_json(
        r#"{"name": "x", "algorithms": [], "robots": ["mobile"],
        "instances": {"kind": "generated", "ns": [5], "density": 0.2, "seeds": [1]},
        "budgets_s": [1.0], "seeds": [0]}"#,
    )
    .unwrap_err();
    assert!(e.contains("non-empty"), "{e}");
    let e = BenchConfig::from_json(
        r#"{"name": "x", "algorithms": [{"name": "dijkstra"}], "robots": ["mobile"],
        "instances": {"kind": "generated", "ns": [5], "density": 0.2, "seeds": [1]},
        "budgets_s": [1.0], "seeds": [0]}"#,
    )
    .unwrap_err();
    assert!(e.contains("dijkstra"), "{e}");
    let e = BenchConfig::from_json(r#"{"name": "x", "colour": 1}"#).unwrap_err();
    assert!(e.contains("unknown field"), "{e}");
}
