//! Tests of the snapshot format; `contents`: reading a snapshot of any shape.

mod contents;

use super::crc::crc32;
use super::wire::ParamsWire;
use super::write::varint_len;
use super::*;
use crate::error::ParamError;
use crate::field::{ActionSet, Pattern};
use crate::network::LearnOutcome;
use crate::params::{CapacityPolicy, Config, Exploration};
use crate::td::Next;
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg32;
use std::vec::Vec;

fn config() -> Config {
    Params::delayed_reward().check().unwrap()
}

/// A snapshot as a `Vec`.
fn bytes_of(save: impl FnOnce(&mut [u8]) -> Result<usize, SnapshotError>) -> Vec<u8> {
    let mut buf = std::vec![0u8; 1 << 20];
    let n = save(&mut buf).unwrap();
    buf.truncate(n);
    buf
}

fn td_bytes<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
    agent: &TdFalcon<S, ST, AC, CAP>,
) -> Vec<u8> {
    bytes_of(|b| agent.save(b).map(|s| s.len()))
}

/// The length of fields 1-3.
fn header_len(bytes: &[u8]) -> usize {
    let mut at = 5;
    while bytes[at] & 0x80 != 0 {
        at += 1;
    }
    at + 1
}

/// Recomputes the CRC after an edit of the body.
fn reseal(bytes: &mut [u8]) {
    let n = bytes.len() - 4;
    let crc = crc32(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
}

/// Frames `body` as a snapshot with a valid header and CRC.
fn framed(body: &[u8]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.push(1);
    let mut n = body.len() as u32;
    loop {
        let b = (n & 0x7F) as u8;
        n >>= 7;
        if n == 0 {
            out.push(b);
            break;
        }
        out.push(b | 0x80);
    }
    out.extend_from_slice(body);
    out.extend_from_slice(&crc32(&out).to_le_bytes());
    out
}

/// A complement-coded state of `N / 2` random values.
fn random_state<const N: usize>(rng: &mut Pcg32) -> [f32; N] {
    let mut s = [0.0; N];
    for i in 0..N / 2 {
        let v = crate::policy::uniform01(rng);
        s[i] = v;
        s[N / 2 + i] = 1.0 - v;
    }
    s
}

/// A small task: action `round(3 · s_0) mod A` succeeds, others fail, and some steps
/// continue to a random next state.
fn train<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
    params: Params,
    seed: u64,
    steps: usize,
) -> TdFalcon<S, ST, AC, CAP> {
    let mut agent = TdFalcon::<S, ST, AC, CAP>::new(&params.check().unwrap());
    let mut rng = Pcg32::seed_from_u64(seed);
    let valid = ActionSet::all(AC);
    let mut s = random_state::<ST>(&mut rng);
    for _ in 0..steps {
        let a = agent.act(&s, valid, &mut rng).unwrap();
        let good = (s[0] * 3.0) as usize % AC;
        let next = random_state::<ST>(&mut rng);
        if rng.next_u32() % 3 == 0 {
            agent
                .learn(
                    0.0,
                    Next::Continue {
                        state: &next,
                        valid,
                    },
                    &mut rng,
                )
                .unwrap();
        } else {
            let (r, n) = if a == good {
                (1.0, Next::Success)
            } else {
                (0.0, Next::Failure)
            };
            agent.learn(r, n, &mut rng).unwrap();
            agent.end_trial();
        }
        s = next;
    }
    agent
}

#[test]
fn varint_lengths() {
    for (n, len) in [
        (0, 1),
        (127, 1),
        (128, 2),
        (16_383, 2),
        (16_384, 3),
        (u32::MAX, 5),
    ] {
        assert_eq!(varint_len(n), len);
        assert_eq!(postcard::experimental::serialized_size(&n).unwrap(), len);
    }
}

#[test]
fn params_fit_their_bound() {
    let mut p = Params::delayed_reward();
    let explorations = [
        Exploration::EpsilonGreedy {
            start: 0.5,
            decay: 0.1,
            min: 0.0,
        },
        Exploration::Greedy,
        Exploration::Softmax { temperature: 0.5 },
    ];
    for e in explorations {
        p.exploration = e;
        let len = postcard::experimental::serialized_size(&ParamsWire::from(&p)).unwrap();
        assert!(len <= PARAMS_MAX_LEN, "{len}");
    }
    p.exploration = explorations[0];
    assert_eq!(
        postcard::experimental::serialized_size(&ParamsWire::from(&p)).unwrap(),
        PARAMS_MAX_LEN
    );
}

/// The byte format of the module docs, spelled out for a one-node network.
#[test]
fn format_v1_byte_by_byte() {
    let mut net = Falcon::<f32, 2, 1, 2>::new(&config());
    let p = Pattern::new(
        &[0.25, 0.75],
        &[1.0],
        &[1.0, 0.0],
        crate::InputPolicy::Reject,
    )
    .unwrap();
    let gamma = net.contribution();
    assert_eq!(net.learn(&p, &gamma), LearnOutcome::Committed { index: 0 });
    net.end_step();
    let mut buf = [0u8; 512];
    let bytes = net.save(&mut buf).unwrap().to_vec();

    enum V {
        B(u8),
        F(f32),
    }
    use V::{B, F};
    let confidence = 0.5f32 - 0.0005f32 * 0.5f32;
    #[rustfmt::skip]
    let body = [
        // kind, scalar, state, action, capacity
        B(0), B(0), B(2), B(1), B(2),
        // choice, learning rate, contribution, vigilance, prediction vigilance
        F(0.1), F(0.1), F(0.1), F(1.0), F(1.0), F(1.0), F(0.5), F(0.5), F(0.0),
        F(0.2), F(0.2), F(0.5), F(0.0), F(0.0), F(0.0),
        // match tracking, overwrite, confidence (c0, η, ζ, δ, τ)
        F(0.001), B(0), F(0.5), F(0.5), F(0.2), F(0.0005), F(0.01),
        // capacity policy (2: EvictRedundant, the default), input policy
        B(2), B(0),
        // TD rule (BQ), α, γ, Q0, readout, success and failure values, SARSA mode, Q = r
        B(1), F(0.5), F(0.9), F(0.5), B(0), F(1.0), F(0.0), B(0), B(0),
        // exploration: ε-greedy (start, decay, min)
        B(0), F(0.5), F(0.0005), F(0.005),
        // reactive contribution, terminal-only, random ties
        F(1.0), F(0.0), F(0.0), B(0), B(1),
        // clock, evictions, drops, pruned, overwrites, node count
        B(1), B(0), B(0), B(0), B(0), B(1),
        // node 0: state, action, reward templates, confidence, last used
        F(0.25), F(0.75), F(1.0), F(1.0), F(0.0), F(confidence), B(0),
    ];
    let mut expected = Vec::new();
    for v in body {
        match v {
            B(b) => expected.push(b),
            F(f) => expected.extend_from_slice(&f.to_le_bytes()),
        }
    }
    assert_eq!(expected.len(), 174);
    let mut framed_expected = std::vec![0x46, 0x4C, 0x43, 0x4E, 0x01, 0xAE, 0x01];
    framed_expected.extend_from_slice(&expected);
    let crc = crc32(&framed_expected);
    framed_expected.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(bytes, framed_expected);
    assert_eq!(bytes.len(), net.snapshot_len());
    assert_eq!(framed(&expected), bytes);

    let loaded = Falcon::<f32, 2, 1, 2>::load(&bytes).unwrap();
    assert_eq!(loaded.categories(), net.categories());
    assert_eq!((loaded.clock(), loaded.stats()), (net.clock(), net.stats()));
}

/// The byte of the overwrite options: 0 and 1 are the `bool` the first snapshots of the
/// format wrote for the first option alone, 2 and 3 add the second; each combination survives a
/// round trip, and a byte above 3 is refused.
#[test]
fn overwrite_options_share_one_byte() {
    // The byte sits after the 15 choice-to-prediction-vigilance floats and match tracking.
    let at = 16 * 4;
    for (byte, state, state_action) in [
        (0, false, false),
        (1, true, false),
        (2, false, true),
        (3, true, true),
    ] {
        let mut p = Params::delayed_reward();
        p.overwrite_on_perfect_state_match = state;
        p.overwrite_on_perfect_state_action_match = state_action;
        let mut buf = [0u8; 256];
        let bytes = postcard::to_slice(&ParamsWire::from(&p), &mut buf).unwrap();
        assert_eq!(bytes[at], byte, "{state} {state_action}");
        let back: ParamsWire = postcard::from_bytes(bytes).unwrap();
        assert_eq!(Params::from(back), p);
        if byte == 3 {
            let mut bad = bytes.to_vec();
            bad[at] = 4;
            assert!(postcard::from_bytes::<ParamsWire>(&bad).is_err());
        }
    }
}

fn golden_params() -> Params {
    let mut p = Params::delayed_reward();
    // The golden files were written when the original lowest-confidence eviction was the default.
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    p.exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.05,
        min: 0.05,
    };
    p
}

fn golden_td_f32() -> TdFalcon<f32, 4, 3, 8> {
    train(golden_params(), 2024, 40)
}

#[cfg(feature = "fixed")]
fn golden_td_fixed() -> TdFalcon<fixed::types::I16F16, 4, 3, 8> {
    train(golden_params(), 2024, 40)
}

fn golden_r_f32() -> RFalcon<f32, 4, 3, 8> {
    let mut p = Params::immediate_reward();
    // The golden files were written when the original lowest-confidence eviction was the default.
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    let mut agent = RFalcon::<f32, 4, 3, 8>::new(&p.check().unwrap());
    let mut rng = Pcg32::seed_from_u64(7);
    for trial in 0..12 {
        agent.begin_trial(0.2).unwrap();
        let s = random_state::<4>(&mut rng);
        let a = agent.act(&s, ActionSet::all(3), &mut rng).unwrap();
        let r = if a == trial % 3 { 1.0 } else { 0.0 };
        agent.learn(r, true).unwrap();
    }
    agent
}

fn golden_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// Writes the golden files: `cargo test -p falcon-core --features serde,fixed -- --ignored
/// bless_golden_files`, only together with a new [`FORMAT_VERSION`].
#[test]
#[ignore = "writes the golden files"]
fn bless_golden_files() {
    std::fs::create_dir_all(golden_path("")).unwrap();
    std::fs::write(golden_path("td_f32_v1.bin"), td_bytes(&golden_td_f32())).unwrap();
    #[cfg(feature = "fixed")]
    std::fs::write(
        golden_path("td_i16f16_v1.bin"),
        td_bytes(&golden_td_fixed()),
    )
    .unwrap();
    let r = golden_r_f32();
    std::fs::write(
        golden_path("r_f32_v1.bin"),
        bytes_of(|b| r.save(b).map(|s| s.len())),
    )
    .unwrap();
}

#[test]
fn golden_bytes_pin_the_format() {
    let agent = golden_td_f32();
    assert!(agent.network().len() >= 4, "{}", agent.network().len());
    assert_eq!(
        td_bytes(&agent),
        include_bytes!("../../../tests/golden/td_f32_v1.bin"),
        "the f32 TD-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
    );
    let r = golden_r_f32();
    assert_eq!(
        bytes_of(|b| r.save(b).map(|s| s.len())),
        include_bytes!("../../../tests/golden/r_f32_v1.bin"),
        "the R-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
    );
    // And the committed files load into agents that decide as the originals.
    let loaded =
        TdFalcon::<f32, 4, 3, 8>::load(include_bytes!("../../../tests/golden/td_f32_v1.bin"))
            .unwrap();
    assert_eq!(loaded.network().categories(), agent.network().categories());
    assert_eq!(loaded.epsilon().to_bits(), agent.epsilon().to_bits());
}

#[cfg(feature = "fixed")]
#[test]
fn golden_bytes_pin_the_fixed_point_format() {
    let agent = golden_td_fixed();
    assert_eq!(
        td_bytes(&agent),
        include_bytes!("../../../tests/golden/td_i16f16_v1.bin"),
        "the I16F16 TD-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
    );
    let info = inspect(include_bytes!("../../../tests/golden/td_i16f16_v1.bin")).unwrap();
    assert_eq!(info.scalar, ScalarKind::I16F16);
    // The stored parameters are the fixed-point values: δ = 0.0005 is 33 / 2¹⁶.
    assert_eq!(info.params.confidence.decay, 33.0 / 65_536.0);
}

/// Same decisions, bit for bit, and the same learning afterwards.
fn round_trip_decides_identically<S: Scalar>() {
    const ST: usize = 10;
    let agent: TdFalcon<S, ST, 4, 96> = train(Params::delayed_reward(), 99, 3000);
    assert!(agent.network().len() > 20, "{}", agent.network().len());
    let bytes = td_bytes(&agent);
    assert!(bytes.len() <= TdFalcon::<S, ST, 4, 96>::MAX_SNAPSHOT_LEN);
    assert_eq!(bytes.len(), agent.snapshot_len());
    let mut loaded = TdFalcon::<S, ST, 4, 96>::load(&bytes).unwrap();
    assert_eq!(loaded.network().categories(), agent.network().categories());
    assert_eq!(loaded.stats(), agent.stats());
    assert_eq!(loaded.epsilon().to_bits(), agent.epsilon().to_bits());
    // Saving the loaded agent gives the same bytes.
    assert_eq!(td_bytes(&loaded), bytes);

    let mut rng = Pcg32::seed_from_u64(5);
    for i in 0..2000 {
        let s = random_state::<ST>(&mut rng);
        let valid = ActionSet::from_mask(1 + (i % 15));
        let (qa, qb) = (
            agent.q_values(&s, valid).unwrap(),
            loaded.q_values(&s, valid).unwrap(),
        );
        let bits = |q: [Option<f32>; 4]| q.map(|v| v.map(f32::to_bits));
        assert_eq!(bits(qa), bits(qb));
        let (mut r1, mut r2) = (
            Pcg32::seed_from_u64(i.into()),
            Pcg32::seed_from_u64(i.into()),
        );
        assert_eq!(
            agent.act_greedy(&s, valid, &mut r1).unwrap(),
            loaded.act_greedy(&s, valid, &mut r2).unwrap()
        );
    }
    // Learning on from both gives identical agents.
    let mut original = agent.clone();
    let (mut r1, mut r2) = (Pcg32::seed_from_u64(77), Pcg32::seed_from_u64(77));
    for _ in 0..300 {
        let s = random_state::<ST>(&mut r1);
        let _ = random_state::<ST>(&mut r2);
        let a = original.act(&s, ActionSet::all(4), &mut r1).unwrap();
        let b = loaded.act(&s, ActionSet::all(4), &mut r2).unwrap();
        assert_eq!(a, b);
        let ra = original.learn(0.3, Next::Failure, &mut r1).unwrap();
        let rb = loaded.learn(0.3, Next::Failure, &mut r2).unwrap();
        assert_eq!(ra, rb);
        original.end_trial();
        loaded.end_trial();
    }
    assert_eq!(td_bytes(&original), td_bytes(&loaded));
}

#[test]
fn round_trip_f32() {
    round_trip_decides_identically::<f32>();
}

#[cfg(feature = "fixed")]
#[test]
fn round_trip_fixed() {
    round_trip_decides_identically::<fixed::types::I16F16>();
}

#[test]
fn r_falcon_round_trip() {
    let agent = golden_r_f32();
    let bytes = bytes_of(|b| agent.save(b).map(|s| s.len()));
    let mut loaded = RFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap();
    assert_eq!(loaded.network().categories(), agent.network().categories());
    assert_eq!(loaded.previous_reward(), agent.previous_reward());
    let mut original = agent.clone();
    let (mut r1, mut r2) = (Pcg32::seed_from_u64(3), Pcg32::seed_from_u64(3));
    for _ in 0..200 {
        let s = random_state::<4>(&mut r1);
        let _ = random_state::<4>(&mut r2);
        assert_eq!(
            original.act(&s, ActionSet::all(3), &mut r1).unwrap(),
            loaded.act(&s, ActionSet::all(3), &mut r2).unwrap()
        );
    }
    assert_eq!(
        TdFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
        SnapshotError::KindMismatch {
            expected: SnapshotKind::TdFalcon,
            found: SnapshotKind::RFalcon
        }
    );
}

#[test]
fn every_single_bit_flip_is_rejected() {
    let bytes = td_bytes(&golden_td_f32());
    let header = header_len(&bytes);
    let mut crc_errors = 0;
    for i in 0..bytes.len() {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            let err = TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err();
            assert_eq!(inspect(&b).unwrap_err(), err);
            if i >= header {
                assert!(
                    matches!(err, SnapshotError::BadCrc { .. }),
                    "{i}.{bit}: {err}"
                );
                crc_errors += 1;
            }
        }
    }
    assert_eq!(crc_errors, 8 * (bytes.len() - header));
}

#[test]
fn every_truncation_is_rejected() {
    let bytes = td_bytes(&golden_td_f32());
    for n in 0..bytes.len() {
        let err = TdFalcon::<f32, 4, 3, 8>::load(&bytes[..n]).unwrap_err();
        assert!(matches!(err, SnapshotError::Truncated { .. }), "{n}: {err}");
        if n >= header_len(&bytes) {
            assert_eq!(
                err,
                SnapshotError::Truncated {
                    expected: Some(bytes.len()),
                    found: n
                }
            );
        }
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        TdFalcon::<f32, 4, 3, 8>::load(&longer),
        Err(SnapshotError::Malformed { .. })
    ));
}

#[test]
fn random_bytes_never_panic() {
    let valid = td_bytes(&golden_td_f32());
    let mut rng = Pcg32::seed_from_u64(0xF00D);
    let mut buf = [0u8; 1024];
    for i in 0..20_000 {
        let len = (rng.next_u32() % 1024) as usize;
        for b in &mut buf[..len] {
            *b = rng.next_u32() as u8;
        }
        // Half of the cases start with a valid magic tag and version.
        if i % 2 == 0 && len >= 5 {
            buf[..4].copy_from_slice(&MAGIC);
            buf[4] = 1;
        }
        assert!(TdFalcon::<f32, 4, 3, 8>::load(&buf[..len]).is_err());
        assert!(inspect(&buf[..len]).is_err());
    }
    // Random bodies inside a valid frame and CRC reach the body checks.
    for _ in 0..20_000 {
        let len = (rng.next_u32() % 600) as usize;
        let body: Vec<u8> = (0..len).map(|_| rng.next_u32() as u8).collect();
        let b = framed(&body);
        let _ = TdFalcon::<f32, 4, 3, 8>::load(&b);
        let _ = RFalcon::<f32, 4, 3, 8>::load(&b);
        let _ = Falcon::<f32, 4, 3, 8>::load(&b);
        let _ = inspect(&b);
    }
    // A valid snapshot with a few random bytes changed, resealed: every outcome is an
    // error or a network that passed every check.
    let mut loaded = 0;
    for _ in 0..20_000 {
        let mut b = valid.clone();
        let header = header_len(&b);
        for _ in 0..1 + rng.next_u32() % 3 {
            let at = header + (rng.next_u32() as usize) % (b.len() - header - 4);
            b[at] = rng.next_u32() as u8;
        }
        reseal(&mut b);
        if let Ok(agent) = TdFalcon::<f32, 4, 3, 8>::load(&b) {
            loaded += 1;
            assert!(
                agent
                    .network()
                    .categories()
                    .iter()
                    .all(|n| n.is_well_formed())
            );
            assert!(agent.network().len() <= 8);
        }
    }
    assert!(loaded > 0);
}

/// The offset of the first value of node 0 in a snapshot of `agent`.
fn first_node_offset(bytes: &[u8]) -> usize {
    // Header, shape (5 one-byte fields for small widths), parameters (ε-greedy), counters
    // (one byte each for small values: checked by the caller).
    header_len(bytes) + 5 + PARAMS_MAX_LEN + 6
}

#[test]
fn out_of_range_values_with_a_valid_crc_are_rejected() {
    let agent = golden_td_f32();
    let bytes = td_bytes(&agent);
    let at = first_node_offset(&bytes);
    let first = agent.network().categories()[0].state_template()[0];
    assert_eq!(bytes[at..at + 4], first.to_le_bytes(), "offset of node 0");
    for bad in [1.5f32, -0.25, f32::NAN, f32::INFINITY] {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&bad.to_le_bytes());
        reseal(&mut b);
        let err = TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err();
        assert!(
            matches!(err, SnapshotError::ValueOutOfRange { node: Some(0), value } if value.to_bits() == bad.to_bits()),
            "{err:?}"
        );
    }
    // A bad parameter: vigilance 2.
    let mut b = bytes.clone();
    let vigilance = header_len(&bytes) + 5 + 9 * 4;
    assert_eq!(b[vigilance..vigilance + 4], 0.2f32.to_le_bytes());
    b[vigilance..vigilance + 4].copy_from_slice(&2.0f32.to_le_bytes());
    reseal(&mut b);
    assert!(matches!(
        TdFalcon::<f32, 4, 3, 8>::load(&b),
        Err(SnapshotError::InvalidParams(
            ParamError::OutOfUnitRange { .. }
        ))
    ));
    // An unknown enum tag (the TD rule).
    let mut b = bytes.clone();
    let rule = header_len(&bytes) + 5 + 15 * 4 + 4 + 1 + 5 * 4 + 2;
    assert_eq!(b[rule], 1, "BQ");
    b[rule] = 9;
    reseal(&mut b);
    assert!(matches!(
        TdFalcon::<f32, 4, 3, 8>::load(&b),
        Err(SnapshotError::Malformed { .. })
    ));
    // ε out of range: the tail starts 4 + 3 + 2 bytes before the CRC (no kept action).
    let mut b = bytes.clone();
    assert_eq!(agent.next_action(), None);
    let n = b.len();
    let eps = n - 4 - 1 - 3 - 4;
    assert_eq!(b[eps..eps + 4], agent.epsilon().to_le_bytes());
    b[eps..eps + 4].copy_from_slice(&1.25f32.to_le_bytes());
    reseal(&mut b);
    assert_eq!(
        TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err(),
        SnapshotError::ValueOutOfRange {
            node: None,
            value: 1.25
        }
    );
}

#[cfg(feature = "fixed")]
#[test]
fn values_a_fixed_point_network_cannot_hold_are_rejected() {
    use fixed::types::I16F16;
    let agent = golden_td_fixed();
    let bytes = td_bytes(&agent);
    let at = first_node_offset(&bytes);
    let mut b = bytes.clone();
    b[at..at + 4].copy_from_slice(&0.3f32.to_le_bytes());
    reseal(&mut b);
    assert!(matches!(
        TdFalcon::<I16F16, 4, 3, 8>::load(&b),
        Err(SnapshotError::ValueOutOfRange { node: Some(0), .. })
    ));
    // 0.25 is a value of I16F16.
    let mut b = bytes.clone();
    b[at..at + 4].copy_from_slice(&0.25f32.to_le_bytes());
    reseal(&mut b);
    assert!(TdFalcon::<I16F16, 4, 3, 8>::load(&b).is_ok());
    // The scalar must match.
    assert_eq!(
        TdFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
        SnapshotError::ScalarMismatch {
            expected: "f32",
            found: ScalarKind::I16F16
        }
    );
    assert_eq!(
        TdFalcon::<I16F16, 4, 3, 8>::load(&td_bytes(&golden_td_f32())).unwrap_err(),
        SnapshotError::ScalarMismatch {
            expected: "I16F16",
            found: ScalarKind::F32
        }
    );
}

#[test]
fn wrong_type_shape_or_capacity_is_rejected() {
    let agent = golden_td_f32();
    let n = agent.network().len();
    let bytes = td_bytes(&agent);
    assert_eq!(
        TdFalcon::<f32, 6, 3, 8>::load(&bytes).unwrap_err(),
        SnapshotError::ShapeMismatch {
            expected: [6, 3],
            found: [4, 3]
        }
    );
    assert_eq!(
        TdFalcon::<f32, 4, 2, 8>::load(&bytes).unwrap_err(),
        SnapshotError::ShapeMismatch {
            expected: [4, 2],
            found: [4, 3]
        }
    );
    assert_eq!(
        TdFalcon::<f32, 4, 3, 2>::load(&bytes).unwrap_err(),
        SnapshotError::CapacityExceeded {
            nodes: n,
            capacity: 2
        }
    );
    assert_eq!(
        Falcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
        SnapshotError::KindMismatch {
            expected: SnapshotKind::Network,
            found: SnapshotKind::TdFalcon
        }
    );
    // A larger capacity holds the nodes and decides the same.
    let bigger = TdFalcon::<f32, 4, 3, 32>::load(&bytes).unwrap();
    assert_eq!(bigger.network().categories(), agent.network().categories());
    // A version this build does not know is refused before anything else.
    let mut b = bytes.clone();
    b[4] = 2;
    assert_eq!(
        inspect(&b).unwrap_err(),
        SnapshotError::UnsupportedVersion { found: 2 }
    );
    let mut b = bytes.clone();
    b[0] = b'X';
    assert_eq!(inspect(&b).unwrap_err(), SnapshotError::BadMagic);
    assert_eq!(
        inspect(b"FL").unwrap_err(),
        SnapshotError::Truncated {
            expected: None,
            found: 2
        }
    );
    assert_eq!(inspect(b"XY").unwrap_err(), SnapshotError::BadMagic);
}

#[test]
fn buffers_and_streaming() {
    let agent = golden_td_f32();
    let bytes = td_bytes(&agent);
    let mut small = std::vec![0u8; bytes.len() - 1];
    assert_eq!(
        agent.save(&mut small).unwrap_err(),
        SnapshotError::BufferTooSmall {
            needed: bytes.len(),
            available: bytes.len() - 1
        }
    );
    let mut streamed = Vec::new();
    let mut pieces = 0;
    let n = agent
        .save_with(|piece| {
            pieces += 1;
            streamed.extend_from_slice(piece);
            Ok(())
        })
        .unwrap();
    assert_eq!((n, &streamed), (bytes.len(), &bytes));
    assert!(pieces > 10);
    let mut written = 0;
    let err = agent
        .save_with(|piece| {
            written += piece.len();
            if written > 100 {
                Err(SnapshotError::WriteFailed)
            } else {
                Ok(())
            }
        })
        .unwrap_err();
    assert_eq!(err, SnapshotError::WriteFailed);
    let info = inspect(&bytes).unwrap();
    assert_eq!(info.nodes, agent.network().len());
    assert_eq!(info.len, bytes.len());
    assert_eq!(info.params.exploration, golden_params().exploration);
}

#[test]
fn network_counters_survive() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    let mut net = Falcon::<f32, 2, 1, 2>::new(&p.check().unwrap());
    let gamma = net.contribution();
    for i in 0..6 {
        let x = i as f32 / 6.0;
        let pat = Pattern::new(
            &[x, 1.0 - x],
            &[1.0],
            &[0.5, 0.5],
            crate::InputPolicy::Reject,
        )
        .unwrap();
        net.learn(&pat, &gamma);
        net.end_step();
    }
    assert!(net.stats().evictions > 0);
    let mut buf = std::vec![0u8; Falcon::<f32, 2, 1, 2>::MAX_SNAPSHOT_LEN];
    let bytes = net.save(&mut buf).unwrap();
    let loaded = Falcon::<f32, 2, 1, 2>::load(bytes).unwrap();
    assert_eq!(loaded.stats(), net.stats());
    assert_eq!(loaded.clock(), net.clock());
    assert_eq!(loaded.categories(), net.categories());
}

#[test]
fn unrepresentable_parameters_are_refused_on_save() {
    // A softmax temperature is checked by `Params::check` like every other parameter; a
    // network whose parameters were valid stays valid when converted back, so this needs a
    // parameter that the fixed-point scalar rounds to an invalid value.
    #[cfg(feature = "fixed")]
    {
        let mut p = Params::delayed_reward();
        p.learning_rate = [1.0, 1.0, 1e-6];
        let net = Falcon::<fixed::types::I16F16, 2, 1, 2>::new(&p.check().unwrap());
        let mut buf = [0u8; 1024];
        assert!(matches!(
            net.save(&mut buf),
            Err(SnapshotError::InvalidParams(
                ParamError::LearningRateNotPositive { .. }
            ))
        ));
    }
}
