//! The state passes of a TD-FALCON step (`docs/algorithm.md` §6.6).
//!
//! A step needs the state overlaps of two states with every state template: the current state
//! s (its value query chooses the action, its learning presentation searches the nodes) and
//! the next state s' (its value query gives the TD target, and it is the next step's current
//! state). The network changes in at most one node per presentation, so the agent keeps two
//! passes and refreshes only the changed nodes:
//!
//! 1. `act` at s uses the current pass (computing it if it does not hold s);
//! 2. `learn` computes s' into the other pass, reads the target from its value query, learns s
//!    with the current pass, then refreshes the other pass (and its query) for the changed
//!    nodes, forgets the current one, and the other becomes current;
//! 3. a terminal step forgets the current pass (there is no s').
//!
//! One of the two passes is the network's own (so a TD agent keeps 8 bytes per node more
//! than a bare network, not 16); which one is current alternates, so no pass is ever copied.

use crate::network::state_pass::StatePass;
use crate::scalar::Scalar;

/// Which of the two passes holds the current state; the network's own pass is the other one
/// half of the time.
#[derive(Debug, Clone)]
pub(super) struct StepCache<S, const STATE: usize, const ACTION: usize, const CAP: usize> {
    spare: StatePass<S, STATE, ACTION, CAP>,
    spare_is_current: bool,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    StepCache<S, STATE, ACTION, CAP>
{
    #[inline(always)]
    pub(super) fn new() -> Self {
        Self {
            spare: StatePass::new(),
            spare_is_current: false,
        }
    }

    /// The pass of the current state and the other one, given the network's own pass `own`.
    pub(super) fn split<'a>(
        &'a mut self,
        own: &'a mut StatePass<S, STATE, ACTION, CAP>,
    ) -> (
        &'a mut StatePass<S, STATE, ACTION, CAP>,
        &'a mut StatePass<S, STATE, ACTION, CAP>,
    ) {
        if self.spare_is_current {
            (&mut self.spare, own)
        } else {
            (own, &mut self.spare)
        }
    }

    /// After a step that went on: the other pass (of the next state) becomes current.
    pub(super) fn advance(&mut self) {
        self.spare_is_current = !self.spare_is_current;
    }
}
