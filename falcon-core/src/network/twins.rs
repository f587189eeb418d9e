//! The closest-compatible-pair index of [`crate::CapacityPolicy::EvictRedundant`]
//! (`docs/algorithm.md` §8).
//!
//! For each committed node the network stores its *twin*: the index of its closest compatible
//! node (`capacity` defines compatibility and closeness) and an upper bound of their state
//! overlap, exact when neither node has learned since the twin was found. 6 bytes per node
//! for `f32` and `I16F16`. A full network then pays O(N · dims) per capacity event, not the
//! O(N² · dims) of a search over all pairs.
//!
//! Contract: [`Network::closest_pair`] returns exactly what a search over all pairs returns
//! (ties: the lowest index, then the lowest twin index); debug builds check it. Why the
//! incremental update is exact:
//!
//! - Learning only shrinks templates (Eq. 4 with fuzzy AND), so the overlaps and compatibilities
//!   of a node that learns can only fall: a stored overlap stays an upper bound, and learning
//!   costs the index nothing.
//! - At a capacity event the node with the largest stored overlap is checked against its twin
//!   (one pass over the templates); if the overlap fell, that node's twin is searched again (one
//!   pass over the nodes), until the largest stored overlap is exact.
//! - A node written by an eviction searches its twin and becomes the twin of every node it is
//!   closer to than that node's twin ([`Network::twins_insert`]); the pattern's state overlaps
//!   come from the learning search when it has them.
//! - A commit below capacity, a prune, an overwrite or a rebuild from a snapshot makes every
//!   twin unknown ([`Twins::forget`]); the next capacity event searches them again, once.

use super::Network;
use super::capacity::{keep_first_max, twin_overlap};
use crate::kernel::{BinaryTail, OverlapPass, with_tail_kernel};
use crate::scalar::Scalar;

/// The stored partner of a node whose twin is not known.
const UNKNOWN_TWIN: u16 = u16::MAX;

/// The stored partner of a node that no other node is compatible with.
pub(super) const NO_TWIN: u16 = u16::MAX - 1;

/// What the index knows of a node's twin.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Twin<S> {
    /// Not known: to be searched.
    Unknown,
    /// No other node is compatible with it.
    Alone,
    /// Node `index`, with an upper bound `overlap` of their state overlap.
    Of { index: usize, overlap: S },
}

/// The twins of every committed node (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct Twins<S, const CAP: usize> {
    partner: [u16; CAP],
    overlap: [S; CAP],
    /// Whether the entries describe the current nodes.
    valid: bool,
}

impl<S: Scalar, const CAP: usize> Twins<S, CAP> {
    #[inline(always)]
    pub(super) fn new() -> Self {
        Self {
            partner: [UNKNOWN_TWIN; CAP],
            overlap: [S::ZERO; CAP],
            valid: false,
        }
    }

    /// Makes every twin unknown (the nodes changed in a way the index does not follow).
    pub(super) fn forget(&mut self) {
        self.valid = false;
    }

    /// The twin of node `j`.
    fn of(&self, j: usize) -> Twin<S> {
        match (self.partner.get(j), self.overlap.get(j)) {
            (Some(&NO_TWIN), _) => Twin::Alone,
            (Some(&p), Some(&overlap)) if p != UNKNOWN_TWIN => Twin::Of {
                index: usize::from(p),
                overlap,
            },
            _ => Twin::Unknown,
        }
    }

    /// Sets the twin of node `j`: its closest compatible node and their overlap, if any.
    fn set(&mut self, j: usize, closest: Option<(usize, S)>) {
        if let (Some(p), Some(o)) = (self.partner.get_mut(j), self.overlap.get_mut(j)) {
            match closest {
                Some((t, overlap)) => {
                    *p = t as u16;
                    *o = overlap;
                }
                None => *p = NO_TWIN,
            }
        }
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// The overlap of committed nodes `a` and `b` if they are compatible.
    pub(super) fn node_overlap(&self, a: usize, b: usize) -> Option<S> {
        let (na, nb) = (self.nodes.get(a)?, self.nodes.get(b)?);
        twin_overlap(
            &self.params.vigilance,
            (&na.state, &na.action, &na.reward),
            na.one_hot_action(),
            nb,
            || S::overlap(&na.state, &nb.state),
        )
    }

    /// The closest compatible pair of committed nodes (a, b, overlap): the lowest `a` with the
    /// largest overlap, then the lowest `b`. Updates the twins on the way (module docs).
    pub(super) fn closest_pair(&mut self) -> Option<(usize, usize, S)> {
        if !self.twins.valid {
            self.twins.partner = [UNKNOWN_TWIN; CAP];
            self.twins.valid = true;
        }
        // Each node is searched at most once, so this ends after at most 2N + 1 rounds.
        for _ in 0..=2 * self.nodes.len() {
            let mut top: Option<(S, usize)> = None;
            let mut unknown = None;
            for j in 0..self.nodes.len() {
                match self.twins.of(j) {
                    Twin::Unknown => {
                        unknown = Some(j);
                        break;
                    }
                    Twin::Of { overlap, .. } => keep_first_max(&mut top, overlap, j),
                    Twin::Alone => {}
                }
            }
            if let Some(j) = unknown {
                self.search_twin(j);
                continue;
            }
            let (o, a) = top?;
            let Twin::Of { index: b, .. } = self.twins.of(a) else {
                return None;
            };
            if self.node_overlap(a, b) == Some(o) {
                return Some((a, b, o));
            }
            self.search_twin(a);
        }
        None
    }

    /// Searches the twin of node `k` among all the others. Templates lie in `[0, 1]`, so the
    /// state overlaps take the kernel for node k's binary tail.
    fn search_twin(&mut self, k: usize) {
        let Some(node) = self.nodes.get(k) else {
            return;
        };
        let tail = BinaryTail::of(&node.state);
        let best = with_tail_kernel(Some(tail), &node.state, TwinSearch { net: self, k });
        self.twins.set(k, best.map(|(o, m)| (m, o)));
    }

    /// Node `v` was just written: searches its twin and makes it the twin of every node it is
    /// closer to than that node's twin. `overlaps`, if given, holds the state overlaps of node
    /// v's new state template (the pattern's state) with every other node.
    pub(super) fn twins_insert(&mut self, v: usize, overlaps: Option<&[S]>) {
        let Some(node) = self.nodes.get(v) else {
            return;
        };
        let x = (&node.state, &node.action, &node.reward);
        let class = node.one_hot_action();
        let twins = &mut self.twins;
        let mut best: Option<(S, usize)> = None;
        for (m, other) in self.nodes.iter().enumerate() {
            if m == v {
                continue;
            }
            let state_overlap = || super::choice::cached_overlap(overlaps, m, x.0, &other.state);
            let Some(o) = twin_overlap(&self.params.vigilance, x, class, other, state_overlap)
            else {
                continue;
            };
            keep_first_max(&mut best, o, m);
            let beaten = match twins.of(m) {
                Twin::Unknown => false,
                Twin::Alone => true,
                Twin::Of { index, overlap } => o > overlap || (o == overlap && v < index),
            };
            if beaten {
                twins.set(m, Some((v, o)));
            }
        }
        twins.set(v, best.map(|(o, m)| (m, o)));
    }
}

/// The pass of [`Network::search_twin`] for node `k`: the closest node compatible with it and
/// their overlap, for one overlap kernel.
struct TwinSearch<'a, S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    net: &'a Network<S, STATE, ACTION, CAP>,
    k: usize,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> OverlapPass<S, STATE>
    for TwinSearch<'_, S, STATE, ACTION, CAP>
{
    type Output = Option<(S, usize)>;

    #[inline(always)]
    fn run(self, overlap: impl Fn(&[S; STATE], &[S; STATE]) -> S) -> Option<(S, usize)> {
        let node = self.net.nodes.get(self.k)?;
        let x = (&node.state, &node.action, &node.reward);
        let class = node.one_hot_action();
        let rho = &self.net.params.vigilance;
        let mut best: Option<(S, usize)> = None;
        for (m, other) in self.net.nodes.iter().enumerate() {
            if m != self.k
                && let Some(o) = twin_overlap(rho, x, class, other, || overlap(x.0, &other.state))
            {
                keep_first_max(&mut best, o, m);
            }
        }
        best
    }
}
