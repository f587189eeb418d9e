//! The command line as a user meets it: documents to a file or to standard output, the
//! configuration a run records, exit statuses (2 for usage errors, 1 for run-time failures) and
//! one-line messages that name the file or value at fault.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `host-sim` with `args`.
fn host_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .expect("host-sim starts")
}

/// A fresh folder for this test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("host-sim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A short run: 20 trials, 2 runs, blocks of 10.
const SHORT: [&str; 9] = [
    "run", "--trials", "20", "--runs", "2", "--block", "10", "--quiet", "--seed",
];

fn json_of(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn run_json_goes_to_stdout_with_a_dash_and_records_its_provenance() {
    let out = host_sim(&[&SHORT[..], &["3", "--json", "-"]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is the JSON");
    let config = &doc["config"];
    assert_eq!(config["schema_version"], 2);
    assert_eq!(config["version"], env!("CARGO_PKG_VERSION"));
    assert!(
        config["command_line"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "--json")
    );
    assert_eq!(config["params"]["overwrite_on_perfect_state_match"], false);
    let blocks = doc["blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), 2);
    for b in blocks {
        // Two runs: an interval of the mean success, around it.
        let (lo, hi, mean) = (
            b["success_ci95_low"].as_f64().unwrap(),
            b["success_ci95_high"].as_f64().unwrap(),
            b["success"].as_f64().unwrap(),
        );
        assert!(lo <= mean && mean <= hi, "{b}");
        assert!((hi - lo - 2.0 * b["success_ci95"].as_f64().unwrap()).abs() < 1e-12);
    }
    // The readable table went to stderr, with the interval's column.
    assert!(
        text(&out.stderr).contains("±95% CI"),
        "{}",
        text(&out.stderr)
    );
    assert!(!text(&out.stdout).contains("±95% CI"));
}

#[test]
fn options_that_change_a_run_change_its_configuration() {
    let dir = scratch("options");
    let (plain, overwrite) = (dir.join("plain.json"), dir.join("overwrite.json"));
    for (path, extra) in [(&plain, None), (&overwrite, Some("--overwrite"))] {
        let mut args: Vec<&str> = [&SHORT[..], &["1", "--json", path.to_str().unwrap()]].concat();
        args.extend(extra);
        let out = host_sim(&args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        // Without a document on stdout, the table is printed there.
        assert!(text(&out.stdout).contains("±95% CI"));
    }
    let (a, b) = (json_of(&plain), json_of(&overwrite));
    assert_ne!(a["config"]["params"], b["config"]["params"]);
    assert_eq!(
        b["config"]["params"]["overwrite_on_perfect_state_match"],
        true
    );
}

#[test]
fn eval_writes_its_json_to_a_file() {
    let dir = scratch("eval");
    let snap = dir.join("net.bin");
    let out = host_sim(&[&SHORT[..], &["1", "--save", snap.to_str().unwrap()]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let json = dir.join("eval.json");
    let args = [
        "eval",
        "--load",
        snap.to_str().unwrap(),
        "--trials",
        "20",
        "--json",
        json.to_str().unwrap(),
    ];
    let out = host_sim(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc = json_of(&json);
    assert_eq!(doc["trials"], 20);
    assert_eq!(doc["agent"], "BQ-FALCON");
    assert_eq!(doc["schema_version"], 2);
    assert!(doc["params"]["td"].is_object());
    // The pooled rate's Wilson interval holds it.
    let w = doc["success_wilson95"].as_array().unwrap();
    let s = doc["success"].as_f64().unwrap();
    assert!(
        w[0].as_f64().unwrap() <= s && s <= w[1].as_f64().unwrap(),
        "{doc}"
    );
    assert!(text(&out.stdout).contains("greedy trials"));
}

#[test]
fn a_missing_snapshot_is_a_runtime_error_that_names_it() {
    let dir = scratch("missing");
    let missing = dir.join("no-such.bin");
    let out = host_sim(&["eval", "--load", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains(missing.to_str().unwrap()),
        "{err}"
    );
    let out = host_sim(&["inspect", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains(missing.to_str().unwrap()));
}

#[test]
fn an_unwritable_output_fails_before_the_run_and_names_the_path() {
    let dir = scratch("unwritable");
    // A path below a regular file cannot be made, whoever runs the test.
    let blocker = dir.join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let bad = blocker.join("out.json");
    for option in ["--json", "--csv", "--save", "--plot"] {
        let target = if option == "--plot" {
            blocker.join("out.svg")
        } else {
            bad.clone()
        };
        let args = [
            "run",
            "--trials",
            "100000",
            "--quiet",
            option,
            target.to_str().unwrap(),
        ];
        let started = std::time::Instant::now();
        let out = host_sim(&args);
        assert_eq!(out.status.code(), Some(1), "{option}");
        let err = text(&out.stderr);
        assert!(err.contains(target.to_str().unwrap()), "{option}: {err}");
        assert!(err.contains("is a file, not a folder"), "{option}: {err}");
        assert_eq!(err.lines().count(), 1, "{option}: {err}");
        // 100,000 trials x 10 runs would take minutes: the check came first.
        assert!(started.elapsed().as_secs() < 60, "{option}");
    }
}

#[test]
fn usage_errors_exit_with_status_two() {
    for args in [
        &["run", "--agent", "nope"][..],
        &["run", "--capacity", "65"],
        &["run", "--trials", "0"],
        &["run", "--discount", "2"],
        &["compare", "--agent", "bpq"],
        &["eval"],
        &["no-such-command"],
    ] {
        let out = host_sim(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(text(&out.stderr).contains("error"), "{args:?}");
    }
}

#[test]
fn compare_and_bench_write_json_to_stdout() {
    let out = host_sim(&[
        "compare",
        "--trials",
        "3",
        "--capacity",
        "64",
        "--json",
        "-",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["unexplained"], 0);
    assert_eq!(doc["config"]["schema_version"], 2);
    let out = host_sim(&["bench", "--nodes", "8", "--steps", "200", "--json", "-"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["nodes"], 8);
}

/// `host-sim args`, expected to be refused as a usage error (status 2) before any work, with a
/// message that contains every one of `says`.
fn refused(args: &[&str], says: &[&str]) {
    let started = std::time::Instant::now();
    let out = host_sim(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?}: {err:?} does not say {s:?}");
    }
    // Every one of them asks for minutes of work: the refusal came first.
    assert!(started.elapsed().as_secs() < 60, "{args:?}");
}

#[test]
fn counts_out_of_range_name_the_option_and_the_limit() {
    let long = ["--trials", "100000"];
    refused(&["run", "--trials", "-5"], &["'-5'", "--trials"]);
    refused(&["run", "--trials", "0"], &["'0'", "--trials"]);
    refused(
        &[&["run"][..], &long, &["--runs", "0"]].concat(),
        &["--runs"],
    );
    refused(
        &[&["run"][..], &long, &["--block", "0"]].concat(),
        &["--block"],
    );
    refused(
        &["eval", "--load", "x.bin", "--trials", "-1"],
        &["--trials"],
    );
    refused(&["compare", "--trials", "0"], &["--trials"]);
    refused(
        &[&["run"][..], &long, &["--mines", "1000"]].concat(),
        &["1000", "16 x 16", "at most 254"],
    );
    refused(&["bench", "--steps", "0"], &["'0'", "--steps"]);
}

#[test]
fn outputs_are_refused_before_the_run() {
    let dir = scratch("outputs");
    let jpg = dir.join("out.jpg");
    refused(
        &["run", "--trials", "100000", "--plot", jpg.to_str().unwrap()],
        &["out.jpg", ".svg or .png"],
    );
    refused(
        &[
            "run", "--agent", "bpq", "--trials", "100000", "--save", "x.bin",
        ],
        &["BP-Q has no snapshot format"],
    );
    refused(
        &["compare", "--agent", "bpq", "--trials", "100000"],
        &["compare runs the FALCON agents only, not BP-Q"],
    );
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing written"
    );
}

#[test]
fn capacity_sweep_takes_spaces_and_refuses_agents_without_a_capacity() {
    refused(
        &["capacity-sweep", "--agent", "tabular", "--capacities", "16"],
        &["Tabular Q has no capacity"],
    );
    refused(
        &["capacity-sweep", "--capacities", "16 17"],
        &["\"17\" is not compiled in"],
    );
    let dir = scratch("sweep");
    let md = dir.join("sweep.md");
    let out = host_sim(&[
        "capacity-sweep",
        "--capacities",
        "16 32",
        "--scalars",
        "f32",
        "--trials",
        "10",
        "--runs",
        "1",
        "--block",
        "10",
        "--quiet",
        "--out",
        md.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let rows = json_of(&md.with_extension("json"))["rows"].clone();
    let capacities: Vec<_> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["capacity"].clone())
        .collect();
    assert_eq!(capacities, [16, 32], "{rows}");
}

#[test]
fn inspect_describes_a_snapshot_of_any_shape_and_eval_says_what_it_needs() {
    use falcon_core::{ActionSet, Next, Params, Snapshot, TdFalcon};
    use rand_core::SeedableRng;

    // A corridor-like agent: 2 state values, 2 actions.
    let mut agent = TdFalcon::<f32, 2, 2, 16>::new(&Params::delayed_reward().check().unwrap());
    let mut rng = rand_pcg::Pcg32::seed_from_u64(2);
    for x in [0.0f32, 0.5, 1.0] {
        agent
            .act(&[x, 1.0 - x], ActionSet::all(2), &mut rng)
            .unwrap();
        agent.learn(1.0, Next::Success, &mut rng).unwrap();
        agent.end_trial();
    }
    let nodes = agent.network().len();
    let dir = scratch("shape");
    let path = dir.join("corridor.bin");
    let mut buf = vec![0; agent.snapshot_len()];
    std::fs::write(&path, agent.save(&mut buf).unwrap()).unwrap();

    let out = host_sim(&["inspect", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let report = text(&out.stdout);
    assert!(
        report.contains("2 state values, 2 actions, capacity 16"),
        "{report}"
    );
    assert!(
        report.contains("agent: 3 trials, 3 learning steps"),
        "{report}"
    );
    assert!(
        report.contains(&format!("rules ({nodes} of {nodes}): IF state template")),
        "{report}"
    );
    assert!(
        report.contains("IF state [0.00 1.00] THEN action "),
        "{report}"
    );

    let out = host_sim(&["eval", "--load", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains(path.to_str().unwrap()), "{err}");
    assert!(err.contains("2 state values and 2 actions"), "{err}");
    assert!(err.contains("inspect describes"), "{err}");
}

/// A named pipe (or a device such as `/dev/null`) is written in place: renaming a temporary
/// file over it, as a file is written, would replace it with a regular file.
#[cfg(unix)]
#[test]
fn a_pipe_is_written_in_place_and_stays_a_pipe() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("pipe");
    let fifo = dir.join("blocks.json");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = fifo.clone();
    std::thread::spawn(move || {
        let _ = tx.send(std::fs::read(&reader));
    });
    let out = host_sim(&[&SHORT[..], &["1", "--json", fifo.to_str().unwrap()]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let got = rx
        .recv_timeout(std::time::Duration::from_secs(30))
        .expect("the JSON went through the pipe")
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&got).expect("the pipe carried the JSON");
    assert_eq!(doc["blocks"].as_array().map(Vec::len), Some(2));
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the pipe was replaced: {kind:?}");
}

/// The run document keeps what a reader needs to check a claim: each run's seed and blocks,
/// the blocks over runs as their means, the mean return, and each run's greedy evaluation.
#[test]
fn run_json_keeps_each_run_and_its_evaluation() {
    let out = host_sim(&[&SHORT[..], &["4", "--eval-trials", "7", "--json", "-"]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["config"]["task"], "minefield");
    assert_eq!(doc["config"]["eval_trials"], 7);
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    let blocks = doc["blocks"].as_array().unwrap();
    for (b, block) in blocks.iter().enumerate() {
        for key in ["success", "failure", "timeout", "mean_return"] {
            let mean = runs
                .iter()
                .map(|r| r["blocks"][b][key].as_f64().unwrap())
                .sum::<f64>()
                / 2.0;
            assert!((block[key].as_f64().unwrap() - mean).abs() < 1e-12, "{key}");
        }
        // The minefield's failure is a hit mine, and the rates add up to one.
        assert_eq!(block["hit_mine"], block["failure"]);
        let sum: f64 = ["success", "failure", "timeout"]
            .iter()
            .map(|k| block[*k].as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 1e-12);
        // With delayed reward a trial returns 1 on the target and 0 otherwise.
        assert_eq!(block["mean_return"], block["success"]);
    }
    // The runs' seeds are run_seeds(4, k).
    assert_eq!(runs[0]["seed"], 4);
    assert_eq!(runs[1]["seed"], 4u64.wrapping_add(0x9E37_79B9_7F4A_7C15));
    let eval = doc["eval"].as_array().unwrap();
    assert_eq!(eval.len(), 2);
    for (k, e) in eval.iter().enumerate() {
        assert_eq!(e["run"], k);
        assert_eq!(e["episodes"], 7);
        let success = e["success"].as_f64().unwrap();
        assert_eq!((success * 7.0).fract(), 0.0, "a count of 7 episodes");
        assert_eq!(e["mean_return"], e["success"], "delayed reward");
    }
    assert!(
        doc.get("optimal_return").is_none(),
        "the minefield has no model"
    );
    // The evaluation is also in the readable report.
    let report = text(&out.stderr);
    assert!(
        report.contains("greedy evaluation, 7 episodes per run:"),
        "{report}"
    );
    // Without --eval-trials there is no evaluation.
    let out = host_sim(&[&SHORT[..], &["4", "--json", "-"]].concat());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(doc.get("eval").is_none());
}

/// What does not run on a task is refused before any work, naming the task.
#[test]
fn tasks_refuse_what_they_cannot_run() {
    let long = ["--trials", "100000"];
    refused(
        &[&["run", "--task", "cartpole", "--agent", "r"][..], &long].concat(),
        &["R-FALCON runs on the minefield only", "cartpole"],
    );
    refused(
        &[
            &["run", "--task", "frozen-lake-8", "--agent", "ndp"][..],
            &long,
        ]
        .concat(),
        &["Direct NDP runs on the minefield only", "frozen-lake-8"],
    );
    refused(
        &[
            &["run", "--task", "mountain-car", "--capacity", "16"][..],
            &long,
        ]
        .concat(),
        &[
            "capacity 16 is not compiled in for mountain-car",
            "[64, 8192]",
        ],
    );
    refused(
        &["paper", "--task", "cliff-walking", "--trials", "100000"],
        &["paper reproduces the minefield", "cliff-walking"],
    );
    refused(
        &["tasks", "--task", "minefield"],
        &["tasks reports Gymnasium's tasks"],
    );
    refused(&["run", "--task", "frozen-lake"], &["frozen-lake-4"]);
}

/// A discrete task's run document carries the optimum of its transition table, and its blocks
/// the task's own rewards: FrozenLake returns 1 on the goal only, so the mean return is the
/// success rate; the bench grows its network on the task's shape.
#[test]
fn a_discrete_task_reports_its_optimum() {
    let out = host_sim(&[
        "run",
        "--task",
        "frozen-lake-4",
        "--trials",
        "300",
        "--runs",
        "2",
        "--block",
        "100",
        "--eval-trials",
        "50",
        "--quiet",
        "--json",
        "-",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["config"]["task"], "frozen-lake-4");
    assert!(doc["config"]["field"].is_null());
    let optimum = doc["optimal_success"].as_f64().unwrap();
    assert!((optimum - 0.7442).abs() < 1e-4, "{optimum}");
    assert_eq!(doc["optimal_return"], doc["optimal_success"]);
    for b in doc["blocks"].as_array().unwrap() {
        assert_eq!(b["mean_return"], b["success"]);
        assert!(b.get("hit_mine").is_none(), "only the minefield has mines");
        assert!(b["normalized_step"].is_null());
    }
    let report = text(&out.stderr);
    assert!(report.contains("optimum (value iteration)"), "{report}");

    // The CSV: the minefield's columns where its readers look (firmware/tools reads them), the
    // mean return last; off the minefield the failure column says so.
    let csv_header = |task: &str| {
        let out = host_sim(&[
            "run", "--task", task, "--trials", "20", "--runs", "1", "--block", "10", "--quiet",
            "--csv", "-",
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        text(&out.stdout).lines().next().unwrap().to_string()
    };
    assert_eq!(
        csv_header("minefield"),
        "first_trial,last_trial,success,success_min,success_max,success_ci95,hit_mine,timeout,\
         normalized_step,nodes,nodes_min,nodes_max,evictions,clamps,mean_return"
    );
    assert!(csv_header("frozen-lake-4").contains(",failure,timeout,"));
    assert!(report.contains("failure"), "{report}");

    let out = host_sim(&[
        "bench",
        "--task",
        "cliff-walking",
        "--nodes",
        "10",
        "--steps",
        "500",
        "--json",
        "-",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["task"], "cliff-walking");
    assert!(doc["nodes"].as_u64().unwrap() >= 10);
    assert!(text(&out.stderr).contains("grown on cliff-walking"));
}
