//! `contents`: a snapshot of any shape read without its type.

use super::*;

/// The nodes of a network as `contents` gives them: templates, confidence, last-used step.
type NodeRecord = (Vec<f32>, Vec<f32>, [f32; 2], f32, u32);

fn records_of<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
    net: &Falcon<S, ST, AC, CAP>,
) -> Vec<NodeRecord> {
    net.categories()
        .iter()
        .map(|c| {
            let f = |v: &[S]| v.iter().map(|x| x.to_f32()).collect::<Vec<f32>>();
            let r = c.reward_template();
            (
                f(c.state_template()),
                f(c.action_template()),
                [r[0].to_f32(), r[1].to_f32()],
                c.confidence().to_f32(),
                c.last_used(),
            )
        })
        .collect()
}

fn records_in(c: &Contents<'_>) -> Vec<NodeRecord> {
    c.nodes()
        .map(|n| {
            assert_eq!(n.state().len(), c.info.state);
            assert_eq!(n.action().len(), c.info.action);
            (
                n.state().collect(),
                n.action().collect(),
                n.reward,
                n.confidence,
                n.last_used,
            )
        })
        .collect()
}

/// `contents` reads every kind without a type of its shape: the nodes, counters and agent state
/// are those of the saved object; what fails `inspect` fails it too.
fn contents_are_the_saved_object<S: Scalar>() {
    let agent: TdFalcon<S, 4, 3, 8> = train(golden_params(), 2024, 40);
    let bytes = td_bytes(&agent);
    let c = contents(&bytes).unwrap();
    assert_eq!(c.info, inspect(&bytes).unwrap());
    assert_eq!(c.stats, agent.network().stats());
    assert!(!records_of(agent.network()).is_empty());
    assert_eq!(records_in(&c), records_of(agent.network()));
    assert_eq!(c.nodes().len(), agent.network().len());
    assert_eq!(
        c.agent,
        AgentState::Td {
            epsilon: agent.epsilon(),
            stats: agent.stats(),
            next_action: agent.next_action(),
        }
    );
    let net = agent.network();
    let bytes = bytes_of(|b| net.save(b).map(|s| s.len()));
    let c = contents(&bytes).unwrap();
    assert_eq!(c.agent, AgentState::Network);
    assert_eq!(records_in(&c), records_of(net));
    let mut bad = bytes.clone();
    bad[10] ^= 1;
    assert_eq!(contents(&bad).err(), inspect(&bad).err());
}

#[test]
fn contents_f32() {
    contents_are_the_saved_object::<f32>();
    let r = golden_r_f32();
    let bytes = bytes_of(|b| r.save(b).map(|s| s.len()));
    let c = contents(&bytes).unwrap();
    assert_eq!(records_in(&c), records_of(r.network()));
    assert_eq!(
        c.agent,
        AgentState::Reactive {
            previous_reward: r.previous_reward()
        }
    );
}

#[cfg(feature = "fixed")]
#[test]
fn contents_fixed() {
    contents_are_the_saved_object::<fixed::types::I16F16>();
}
