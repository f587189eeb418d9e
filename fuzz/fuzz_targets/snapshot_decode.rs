//! Arbitrary bytes never make `inspect`, `contents` or `load` panic; whatever `contents` accepts
//! is what `inspect` reports, with as many nodes, every value in [0, 1]; and whatever loads
//! satisfies every invariant (see `falcon_fuzz::snap::check_decode`). Each input is tried as it is and resealed
//! (header length and CRC made valid), so that mutations also reach the body checks.

#![no_main]

use falcon_core::snapshot;
use falcon_core::{Falcon, RFalcon, Scalar, TdFalcon};
use falcon_fuzz::Fixed;
use falcon_fuzz::snap::{Decoded, check_decode, reseal};
use libfuzzer_sys::fuzz_target;

fn all_kinds<S: Scalar, const CAP: usize>(bytes: &[u8])
where
    Falcon<S, 4, 3, CAP>: Decoded,
    TdFalcon<S, 4, 3, CAP>: Decoded,
    RFalcon<S, 4, 3, CAP>: Decoded,
{
    check_decode::<Falcon<S, 4, 3, CAP>, S>(bytes);
    check_decode::<TdFalcon<S, 4, 3, CAP>, S>(bytes);
    check_decode::<RFalcon<S, 4, 3, CAP>, S>(bytes);
}

fn decode(bytes: &[u8]) {
    let info = snapshot::inspect(bytes);
    match &info {
        Ok(info) => assert!(info.nodes <= info.capacity && info.params.check().is_ok()),
        Err(e) => {
            let _ = e.to_string();
        }
    }
    match snapshot::contents(bytes) {
        Ok(c) => {
            let info = info
                .as_ref()
                .expect("contents accepts only what inspect accepts");
            assert_eq!(c.info.nodes, info.nodes);
            let unit = |v: f32| (0.0..=1.0).contains(&v);
            let mut n = 0;
            for node in c.nodes() {
                n += 1;
                assert!(node.state().chain(node.action()).all(unit), "{node:?}");
                assert!(node.reward.into_iter().all(unit) && unit(node.confidence));
            }
            assert_eq!(n, info.nodes);
        }
        // As text: an error may carry a NaN, which equals nothing.
        Err(e) => assert_eq!(
            format!("{:?}", Err::<(), _>(e)),
            format!("{:?}", info.map(|_| ())),
            "contents and inspect disagree"
        ),
    }
    all_kinds::<f32, 8>(bytes);
    all_kinds::<f32, 2>(bytes);
    all_kinds::<Fixed, 8>(bytes);
    all_kinds::<Fixed, 2>(bytes);
}

fuzz_target!(|data: &[u8]| {
    decode(data);
    if let Some(sealed) = reseal(data) {
        decode(&sealed);
    }
});
