//! The benchmark harness on a tiny config: results decode and hold validated costs, the
//! report's files exist and parse, and a rerun skips finished runs.

use planner_cli::bench::{self, BenchConfig, ReportOptions};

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

/// ORLA* against STRAP on small generated scenes: enough for every report section.
fn relative_config() -> BenchConfig {
    BenchConfig::from_json(
        r#"{"name": "tiny-relative",
            "algorithms": [{"name": "orla"}, {"name": "strap"}],
            "robots": ["stationary"],
            "instances": {"kind": "generated", "ns": [5], "density": 0.2, "seeds": [0, 1]},
            "budgets_s": [0.5],
            "seeds": [0]}"#,
    )
    .unwrap()
}

fn tmp_dir(tag: &str) -> std::path::PathBuf {
    let tmp = std::env::temp_dir().join(format!("bench-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    tmp
}

fn file_names(files: &[std::path::PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn runs_report_and_resume() {
    let tmp = tmp_dir("resume");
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
        let lbt = r
            .lower_bound_transit
            .expect("the transit bound is reported");
        assert!(
            lbt >= r.lower_bound - 1e-9,
            "{}: transit bound below Eq. A.2",
            r.id
        );
        assert!(c >= lbt - 1e-6 * lbt, "{} below its transit bound", r.id);
        let lbc = r.lower_bound_cycles.expect("the cycle bound is reported");
        assert!(
            lbc >= lbt - 1e-9,
            "{}: cycle bound below the transit bound",
            r.id
        );
        assert!(c >= lbc - 1e-6 * lbc, "{} below its cycle bound", r.id);
        assert!(
            (r.trace.last().unwrap().1 - c).abs() < 1e-6 * c,
            "{}: the trace ends at the returned cost",
            r.id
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
    let files = bench::report(
        &bench::read_results(&results).unwrap(),
        &tmp.join("report"),
        &ReportOptions::default(),
    )
    .unwrap();
    let names = file_names(&files);
    for want in [
        "summary.md",
        "success.svg",
        "cost.svg",
        "cost_over_lb.svg",
        "actions.svg",
        "time.svg",
        "anytime-mobile-n10.svg",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    // No ORLA* in these results: no relative section.
    assert!(
        !names.iter().any(|n| n.starts_with("relative")),
        "{names:?}"
    );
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
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        // Anytime curves exist only for algorithms that solved every instance; the plots
        // against n have a legend entry per (algorithm, robot).
        let name = f.file_name().unwrap().to_string_lossy();
        if !name.starts_with("anytime") {
            for legend in ["strap-noref (mobile)", "trlb (mobile)"] {
                assert!(s.contains(legend), "{name}: no legend entry {legend}");
            }
        }
        assert!(
            s.contains("objects n") || s.contains("time (s)"),
            "{name}: x axis label"
        );
    }
}

/// Fig. 6: costs at multiples of the reference's mean time, read from the traces.
#[test]
fn relative_report_reads_traces_at_the_reference_time() {
    let tmp = tmp_dir("relative");
    let results = tmp.join("results.jsonl");
    let cfg = relative_config();
    assert_eq!(bench::run(&cfg, &results, 2).unwrap(), 4);
    let rs = bench::read_results(&results).unwrap();
    assert!(rs.iter().all(|r| r.success), "{rs:?}");
    let orla: Vec<_> = rs.iter().filter(|r| r.algorithm == "orla").collect();
    let strap: Vec<_> = rs.iter().filter(|r| r.algorithm == "strap").collect();
    let t_ref = orla.iter().map(|r| r.time_best_s.unwrap()).sum::<f64>() / 2.0;
    // Factor 1 reads the traces wherever ORLA*'s mean time falls, which on a loaded machine
    // may be before STRAP's first plan; a second factor, taken from the runs, falls after
    // every STRAP run's first plan, so at least one row is a mean over both instances.
    let first = strap
        .iter()
        .map(|r| r.time_to_first_s.unwrap())
        .fold(0.0, f64::max);
    let covering = 1.5 * first / t_ref;
    assert!(
        covering * t_ref <= 0.5,
        "STRAP's first plan came after the budget: {first} s"
    );
    let opts = ReportOptions {
        reference: "orla".into(),
        factors: vec![1.0, covering, 1e6],
    };
    let files = bench::report(&rs, &tmp.join("report"), &opts).unwrap();
    let names = file_names(&files);
    assert!(
        names.iter().any(|n| n == "relative-stationary.svg"),
        "{names:?}"
    );
    let table = std::fs::read_to_string(tmp.join("report/relative.md")).unwrap();
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(2)
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    // A factor of 10^6 is past the 0.5 s budget: not evaluated, so two rows.
    assert_eq!(rows.len(), 2, "{table}");
    for (row, f) in rows.iter().zip([1.0, covering]) {
        assert_eq!((row[0], row[1], row[3]), ("stationary", "5", "strap"));
        assert_eq!(row[4].parse::<f64>().unwrap(), f, "{table}");
        let reported: f64 = row[2].parse().unwrap();
        assert!((reported - t_ref).abs() < 1e-5, "{reported} vs {t_ref}");
        // The mean ratio at f T, recomputed from the traces by hand.
        let t = f * t_ref;
        let mut ratios = Vec::new();
        for o in &orla {
            let s = strap.iter().find(|r| r.instance == o.instance).unwrap();
            let at = if t >= s.total_s {
                s.cost
            } else {
                s.trace.iter().take_while(|p| p.0 <= t).last().map(|p| p.1)
            };
            if let Some(c) = at {
                ratios.push(c / o.cost.unwrap());
            }
        }
        assert_eq!(row[6], format!("{}/2", ratios.len()), "{table}");
        if f == covering {
            assert_eq!(ratios.len(), 2, "{table}");
        }
        let m = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let expected = if ratios.is_empty() {
            "-".to_string()
        } else {
            format!("{m:.3}")
        };
        assert_eq!(row[7], expected, "{table}");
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
    let missing = BenchConfig::from_json(
        r#"{"name": "x", "algorithms": [{"name": "trlb"}], "robots": ["mobile"],
        "instances": {"kind": "trlb", "dir": "no/such/folder", "ns": [10], "pairs": [0]},
        "budgets_s": [1.0], "seeds": [0]}"#,
    )
    .unwrap();
    let results = std::env::temp_dir().join(format!("bench-missing-{}.jsonl", std::process::id()));
    let e = bench::run(&missing, &results, 1).unwrap_err();
    assert!(e.contains("no/such/folder"), "{e}");
    assert!(!results.exists(), "nothing written for a refused config");
}

/// Every committed config (the figures, the scaling runs, the former example programs)
/// loads, names existing instance folders, and expands to the runs it promises.
#[test]
fn every_committed_config_loads() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut names = Vec::new();
    for entry in std::fs::read_dir(root.join("configs")).unwrap() {
        let path = entry.unwrap().path();
        let cfg = BenchConfig::from_json(&std::fs::read_to_string(&path).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(
            path.file_stem().unwrap().to_str().unwrap(),
            cfg.name,
            "a config's file is named after it"
        );
        // A reach runs the mobile robot once more per instance.
        let robots = cfg.robots.len() + usize::from(cfg.reach.is_some());
        let per_instance = cfg.algorithms.len() * robots * cfg.budgets_s.len();
        let instances = match &cfg.instances {
            bench::InstanceSource::Trlb { dir, ns, pairs } => {
                for n in ns {
                    let d = root.join("..").join(dir).join(format!("n={n}"));
                    assert!(d.is_dir(), "{}: {} is missing", cfg.name, d.display());
                }
                ns.len() * pairs.len()
            }
            bench::InstanceSource::Generated { ns, seeds, .. } => ns.len() * seeds.len(),
        };
        assert_eq!(
            cfg.runs().len(),
            per_instance * instances * cfg.seeds.len(),
            "{}",
            cfg.name
        );
        names.push(cfg.name);
    }
    names.sort();
    for expected in ["fig5", "fig6", "quick", "strap-vs-trlb", "trlb-scaling"] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing: {names:?}"
        );
    }
}

/// A config with a reach (#32) runs each instance closest-edge and with the reach: the
/// reach runs' plans are valid under the reach model (the harness validates every plan),
/// name their stands through the report's table, are never dearer than the closest-edge
/// run of the same instance, and the report compares the two.
#[test]
fn a_reach_config_compares_the_reach_model_with_closest_edge_on_the_same_instances() {
    let cfg = BenchConfig::from_json(
        r#"{"name": "tiny-stands",
            "algorithms": [{"name": "trlb"}, {"name": "strap"},
                           {"name": "strap", "no_stand_in_state": true}],
            "robots": ["mobile"],
            "instances": {"kind": "generated", "table": [1200.0, 800.0], "radius": 40.0,
                          "ns": [8], "seeds": [0, 1]},
            "budgets_s": [0.3],
            "seeds": [0],
            "reach": 417.0}"#,
    )
    .unwrap();
    let runs = cfg.runs();
    assert_eq!(runs.len(), 12);
    assert_eq!(runs.iter().filter(|r| r.reach == Some(417.0)).count(), 6);
    assert!(runs.iter().any(|r| r.id.contains("/mobile-reach417/")));
    let tmp = tmp_dir("stands");
    let results = tmp.join("results.jsonl");
    assert_eq!(bench::run(&cfg, &results, 2).unwrap(), 12);
    let rs = bench::read_results(&results).unwrap();
    let mut walks = Vec::new();
    for r in rs.iter().filter(|r| r.reach.is_some()) {
        assert!(r.success, "{r:?}");
        let e = rs
            .iter()
            .find(|e| {
                e.reach.is_none()
                    && e.instance == r.instance
                    && e.algorithm == r.algorithm
                    && e.seed == r.seed
            })
            .expect("the closest-edge run of the same instance");
        // The reach model's bound (manipulations and the covering walk) holds; the same
        // plan length for TRLB (the same order, its stands chosen after).
        assert!(r.lower_bound <= r.cost.unwrap() + 1e-6, "{}", r.id);
        let (rw, ew) = (r.walk.unwrap(), e.walk.unwrap());
        walks.push(rw / ew);
        // A planner that searches closest-edge and gets its stands afterwards walks no more
        // than the closest-edge plan of its order (STRAP with the stand in its state
        // searches another model, so its plan is another one).
        if r.algorithm != "strap" {
            assert!(rw <= ew + 1e-6, "{}: walk {rw} > closest-edge {ew}", r.id);
        }
        if r.algorithm == "trlb" {
            assert_eq!(r.actions, e.actions, "{}", r.id);
            assert!(r.cost.unwrap() <= e.cost.unwrap() + 1e-6, "{}", r.id);
        }
        assert!(
            (r.trace.last().unwrap().1 - r.cost.unwrap()).abs() < 1e-6,
            "{}: the trace is in the reach model's cost",
            r.id
        );
    }
    // The closest-edge runs walk to the closest edge point of every pick and place: the
    // reach model walks less (its stands are chosen for the order, #32's whole point).
    assert!(
        walks.iter().sum::<f64>() / (walks.len() as f64) < 0.9,
        "walk ratios {walks:?}"
    );
    let files = bench::report(&rs, &tmp.join("report"), &ReportOptions::default()).unwrap();
    assert!(file_names(&files).iter().any(|n| n == "stands.md"));
    let table = std::fs::read_to_string(tmp.join("report/stands.md")).unwrap();
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| trlb") || l.starts_with("| strap"))
        .collect();
    // Three reach-against-closest-edge rows, and STRAP's stand in its state against its
    // stands afterwards on both instances.
    assert_eq!(rows.len(), 4, "{table}");
    assert_eq!(
        rows.iter()
            .filter(|l| l.contains("mobile-reach417") && l.contains("| 2 / 2 |"))
            .count(),
        3,
        "{table}"
    );
    let twin = rows.last().unwrap();
    assert!(
        table.contains("The stand in the search's state")
            && twin.starts_with("| strap | mobile-reach417 | 8 | 0.3 | 2 |"),
        "{table}"
    );
}

/// Each run in a process of its own (`planner bench`'s default): the same results as in
/// this process for a planner whose plan the budget does not decide (TRLB, seeded), each
/// with its own peak memory, reported by `report`; a process that fails is its run's
/// error, named.
#[test]
fn isolated_runs_report_their_own_peak_memory() {
    let tmp = tmp_dir("isolated");
    let mut cfg = config();
    cfg.algorithms.retain(|a| a.name == "trlb");
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_planner"));
    let (inside, apart) = (tmp.join("in.jsonl"), tmp.join("apart.jsonl"));
    assert_eq!(bench::run(&cfg, &inside, 1).unwrap(), 2);
    assert_eq!(bench::run_isolated(&cfg, &apart, 2, exe).unwrap(), 2);
    let by_id = |p: &std::path::Path| {
        let mut v = bench::read_results(p).unwrap();
        v.sort_by(|a, b| a.id.cmp(&b.id));
        v
    };
    let (a, b) = (by_id(&inside), by_id(&apart));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.id, y.id);
        assert!(y.success, "{y:?}");
        assert_eq!(x.cost, y.cost, "{}: same seed, same plan", x.id);
        assert_eq!(x.actions, y.actions, "{}", x.id);
        assert_eq!(
            x.peak_rss_kib, None,
            "in-process runs claim no memory of their own"
        );
        let kib = y.peak_rss_kib.expect("an isolated run's peak memory");
        // A planner process holds at least its binary's pages and at most what this
        // machine could give it.
        assert!(
            (1024..8 * 1024 * 1024).contains(&kib),
            "{}: {kib} KiB",
            y.id
        );
    }
    let files = bench::report(&b, &tmp.join("report"), &ReportOptions::default()).unwrap();
    assert!(file_names(&files).contains(&"memory.md".to_string()));
    let table = std::fs::read_to_string(tmp.join("report/memory.md")).unwrap();
    assert!(table.contains("| trlb | mobile | 10 |"), "{table}");
    // No memory section from in-process results.
    let files = bench::report(&a, &tmp.join("report-in"), &ReportOptions::default()).unwrap();
    assert!(!file_names(&files).contains(&"memory.md".to_string()));
    // A child that fails: every run records why.
    let failing = tmp.join("failing.jsonl");
    assert_eq!(
        bench::run_isolated(&cfg, &failing, 1, std::path::Path::new("/bin/false")).unwrap(),
        2
    );
    for r in bench::read_results(&failing).unwrap() {
        assert!(!r.success);
        let e = r.error.unwrap_or_default();
        assert!(e.contains("the run's process ended with"), "{e}");
    }
}

/// The warm-up before each run in its process tells the run nothing: warm or cold, every
/// run of ORLA* and STRAP on these scenes (whose searches end before their budget, so time
/// does not decide their plans) returns the same plan at the same cost.
#[test]
fn a_warmed_up_run_returns_what_a_cold_one_does() {
    let cfg = relative_config();
    let cold = BenchConfig {
        cold_start: true,
        ..cfg.clone()
    };
    assert!(BenchConfig::from_json(r#"{"name": "x", "algorithms": [{"name": "trlb"}], "robots": ["mobile"], "instances": {"kind": "generated", "ns": [5], "density": 0.2, "seeds": [0]}, "budgets_s": [1], "seeds": [0], "cold_start": true}"#).unwrap().cold_start);
    let runs = cfg.runs();
    assert_eq!(runs.len(), 4);
    for r in runs {
        let job = |config: &BenchConfig| bench::ChildRun {
            config: config.clone(),
            run: r.clone(),
        };
        let (w, c) = (
            bench::execute_child(&job(&cfg)),
            bench::execute_child(&job(&cold)),
        );
        assert!(w.success && c.success, "{w:?} {c:?}");
        assert_eq!(
            (w.cost, w.actions, w.buffer_moves),
            (c.cost, c.actions, c.buffer_moves),
            "{}",
            r.id
        );
    }
}
