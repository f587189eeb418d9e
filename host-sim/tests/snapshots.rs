//! Snapshots end to end, through the host simulator's library (what `run --save`, `eval` and
//! `inspect` call): train, save atomically, load by what the file records, evaluate greedily,
//! describe; and corrupted files are refused with an error, never a panic.

use std::path::PathBuf;

use falcon_core::SnapshotError;
use falcon_core::snapshot;
use falcon_tasks::minefield::{Config as FieldConfig, RewardScheme};
use host_sim::agents::{AgentKind, ScalarKind};
use host_sim::cli::{self, FieldArgs, OptionArgs, ProtocolArgs, Reward};
use host_sim::persist;
use host_sim::task::TaskKind;

fn protocol(scalar: ScalarKind, capacity: usize, trials: u32) -> ProtocolArgs {
    ProtocolArgs {
        task: TaskKind::Minefield,
        eval_trials: 0,
        trials,
        runs: 1,
        seed: 3,
        block: 100,
        scalar,
        capacity,
        field: FieldArgs::default(),
        quiet: true,
    }
}

/// The snapshot of run 1 of a short BQ-FALCON experiment.
fn trained(scalar: ScalarKind, capacity: usize, trials: u32) -> Vec<u8> {
    let exp = cli::experiment(
        AgentKind::Bq,
        Reward::Delayed,
        &protocol(scalar, capacity, trials),
        &OptionArgs::default(),
    )
    .unwrap();
    let (_, snapshot) = host_sim::experiment::run_one_keeping(&exp, 0, true);
    snapshot.unwrap().unwrap().unwrap()
}

fn field() -> FieldConfig {
    FieldConfig {
        size: 16,
        mines: 10,
        max_steps: 30,
        reward: RewardScheme::Delayed,
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("falcon-snapshots-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn train_save_load_evaluate_inspect() {
    for (scalar, kind) in [
        (ScalarKind::F32, snapshot::ScalarKind::F32),
        (ScalarKind::Fixed, snapshot::ScalarKind::I16F16),
    ] {
        let bytes = trained(scalar, 64, 400);
        let dir = temp_dir("e2e");
        let path = dir.join("net.bin");
        let info = persist::save_file(&path, &bytes).unwrap();
        assert_eq!((info.scalar, info.capacity), (kind, 64));
        let read = persist::read_file(&path).unwrap();
        assert_eq!(read, bytes);
        let (info, mut agent) = persist::load_agent(&read).unwrap();
        assert_eq!(persist::agent_name(&info), "BQ-FALCON");
        let a = persist::evaluate(agent.as_mut(), field(), 100, 9).unwrap();
        let b = persist::evaluate(agent.as_mut(), field(), 100, 9).unwrap();
        assert_eq!(
            a, b,
            "greedy evaluation is deterministic and learns nothing"
        );
        assert!(a.success > 0.2, "{a:?}");
        assert!((a.success + a.hit_mine + a.timeout - 1.0).abs() < 1e-9);
        let text = persist::inspect_file(&path, Some(3)).unwrap();
        assert!(text.contains("BQ-FALCON") && text.contains("confidence histogram"));
        assert!(text.contains("rules (3 of"), "{text}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn a_failed_save_keeps_the_existing_snapshot() {
    let bytes = trained(ScalarKind::F32, 16, 50);
    let dir = temp_dir("atomic");
    let path = dir.join("net.bin");
    persist::save_file(&path, &bytes).unwrap();
    // The temporary file cannot be created (a folder is in the way): the save fails and the
    // old snapshot is untouched.
    std::fs::create_dir_all(dir.join("net.bin.tmp")).unwrap();
    let other = trained(ScalarKind::F32, 16, 60);
    assert!(persist::save_file(&path, &other).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    // Bad bytes are never written.
    std::fs::remove_dir_all(dir.join("net.bin.tmp")).unwrap();
    assert!(persist::save_file(&path, &other[..other.len() - 1]).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_flip_and_truncation_of_a_trained_snapshot_is_refused() {
    let bytes = trained(ScalarKind::F32, 16, 200);
    let mut flips = 0;
    for i in 0..bytes.len() {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            assert!(persist::load_agent(&b).is_err(), "flip {i}.{bit}");
            flips += 1;
        }
    }
    assert_eq!(flips, 8 * bytes.len());
    for n in 0..bytes.len() {
        let err = snapshot::inspect(&bytes[..n]).unwrap_err();
        assert!(matches!(err, SnapshotError::Truncated { .. }), "{n}: {err}");
        assert!(persist::load_agent(&bytes[..n]).is_err());
    }
}

/// The full sweep of a large file: `SNAPSHOT=net.bin cargo test --release -p falcon-tests
/// --test snapshots -- --ignored`.
#[test]
#[ignore = "needs SNAPSHOT=path"]
fn every_flip_of_a_given_snapshot_is_refused() {
    let path = std::env::var("SNAPSHOT").expect("SNAPSHOT=path of a snapshot");
    let bytes = std::fs::read(path).unwrap();
    // Networks of the largest capacities are built on the stack.
    let loads = persist::with_large_stack(|| persist::load_agent(&bytes).is_ok()).unwrap();
    assert!(loads);
    let mut b = bytes.clone();
    let mut crc = 0;
    for i in 0..bytes.len() {
        for bit in 0..8 {
            b[i] ^= 1 << bit;
            match snapshot::inspect(&b) {
                Err(SnapshotError::BadCrc { .. }) => crc += 1,
                Err(_) => {}
                Ok(_) => panic!("flip {i}.{bit} accepted"),
            }
            assert!(persist::load_agent(&b).is_err());
            b[i] ^= 1 << bit;
        }
    }
    println!(
        "{} flips of {} bytes refused, {crc} by the CRC",
        8 * bytes.len(),
        bytes.len()
    );
}

/// `cases` random byte strings of up to 2 KiB, each after `prefix`, from a fixed seed.
fn random_bytes(prefix: &[u8], cases: usize, seed: u64) -> impl Iterator<Item = Vec<u8>> {
    use rand_core::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg32::seed_from_u64(seed);
    let prefix = prefix.to_vec();
    (0..cases).map(move |_| {
        let len = rng.next_u32() as usize % 2048;
        let mut bytes = prefix.clone();
        bytes.extend((0..len).map(|_| rng.next_u32() as u8));
        bytes
    })
}

#[test]
fn random_bytes_are_refused() {
    for bytes in random_bytes(b"", 2000, 1) {
        assert!(persist::load_agent(&bytes).is_err(), "{bytes:?}");
    }
}

#[test]
fn random_bytes_after_a_valid_header_are_refused() {
    for bytes in random_bytes(b"FLCN\x01", 2000, 2) {
        assert!(persist::load_agent(&bytes).is_err(), "{bytes:?}");
    }
}

/// `inspect` reads a node of the minefield's shape as its sonar boxes, its target bearing and
/// its move, and counts it in the confidence histogram: checked against a node learned from one
/// known state.
#[test]
fn a_minefield_node_reads_as_its_rule() {
    use falcon_core::{ActionSet, Next, Params, Snapshot, TdFalcon};
    use rand_core::SeedableRng;

    let sonars = [0.2f32, 0.4, 0.6, 0.8, 1.0];
    let mut state = [0.0f32; 18];
    for (i, s) in sonars.iter().enumerate() {
        state[i] = *s;
        state[5 + i] = 1.0 - s;
    }
    state[10 + 2] = 1.0; // the target to the right
    let mut agent = TdFalcon::<f32, 18, 5, 16>::new(&Params::delayed_reward().check().unwrap());
    let mut rng = rand_pcg::Pcg32::seed_from_u64(4);
    let action = agent
        .act(&state, ActionSet::from_mask(0b01000), &mut rng)
        .unwrap();
    assert_eq!(action, 3, "the only valid move");
    agent.learn(1.0, Next::Success, &mut rng).unwrap();
    let mut buf = vec![0; agent.snapshot_len()];
    let bytes = agent.save(&mut buf).unwrap().to_vec();
    let contents = snapshot::contents(&bytes).unwrap();
    let text = persist::describe(&PathBuf::from("net.bin"), &contents, None);
    assert!(
        text.contains(
            "#0    IF sonar [0.20,0.20] [0.40,0.40] [0.60,0.60] [0.80,0.80] [1.00,1.00] AND \
             target right THEN move front-right, Q in ["
        ),
        "{text}"
    );
    // One node: its bin holds 1 and the longest bar, 40 marks; every other bin is empty.
    let bars: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("confidence histogram"))
        .skip(1)
        .take(10)
        .collect();
    let full: Vec<&&str> = bars.iter().filter(|l| l.contains('#')).collect();
    assert_eq!(full.len(), 1, "{text}");
    assert!(
        full[0].ends_with(&format!(" 1 {}", "#".repeat(40))),
        "{text}"
    );
    // The bin is the node's confidence's tenth; the last bin is closed, the others half open.
    let c = contents.nodes().next().unwrap().confidence;
    let bin = ((c * 10.0).floor() as usize).min(9);
    assert!(
        full[0].starts_with(&format!("  [{:.1}, ", bin as f32 / 10.0)),
        "{c}: {text}"
    );
    assert!(
        bars[9].starts_with("  [0.9, 1.0] ") && bars[0].starts_with("  [0.0, 0.1) "),
        "{text}"
    );
    assert_eq!(
        bars.iter().filter(|l| l.ends_with(" 0 ")).count(),
        9,
        "{text}"
    );
}
