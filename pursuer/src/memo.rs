//! The memos the pursuers of one host share (solved tables, splits, payoff maps' parts, the
//! maps assembled from them, the owners of their cells and their shares, the views of the
//! world's states): each a bounded list of (key, value), searched
//! by exact equality of the key, the oldest dropped first. A hit is what a fresh computation
//! gives, so results do not depend on whether agents share a host.
//!
//! The store is no global: the host — the node process (one store for every pursuer it runs,
//! whether one or all of them), the in-process engine (one per episode network) — makes a
//! [`MemoStore`] and hands a clone to each of its pursuers' drivers, which pass it to every
//! machine they start. A store is single-threaded (`Rc`), like the pump that runs its drivers,
//! so parallel episodes never contend for one.

use crate::qcache::SolveKey;
use crate::qlearning::QTable;
use crate::share::Owners;
use crate::targets::SplitKey;
use pursuit_msgs::{PayoffMap, WorldState};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;
use world::{Cell, Scenario, StateMismatch, StateView};

pub type Memo<K, V> = RefCell<VecDeque<(K, V)>>;

/// A share's key: the map it was cut from (held, so the pointer stays unique), the group's
/// evader cells it was cut by, and the target.
pub(crate) type ShareKey = (Arc<PayoffMap>, Vec<(u32, Cell)>, u32);

/// The owners' key: a share's without the target.
pub(crate) type OwnersKey = (Arc<PayoffMap>, Vec<(u32, Cell)>);

/// A view's key: the scenario it is checked against (which also makes the grid) and the
/// state.
pub(crate) type ViewKey = (Scenario, WorldState);

/// Every memo of the pursuers of one host.
#[derive(Default)]
pub struct Memos {
    pub(crate) solves: Memo<SolveKey, QTable>,
    pub(crate) splits: Memo<SplitKey, Vec<Option<u32>>>,
    pub(crate) parts: Memo<Arc<PayoffMap>, Arc<PayoffMap>>,
    pub(crate) maps: Memo<Vec<Arc<PayoffMap>>, Arc<PayoffMap>>,
    pub(crate) cuts: Memo<ShareKey, Option<Arc<PayoffMap>>>,
    pub(crate) owners: Memo<OwnersKey, Arc<Owners>>,
    pub(crate) views: Memo<ViewKey, Result<Arc<StateView>, StateMismatch>>,
}

/// A handle on one host's [`Memos`]: cloning it shares the store.
#[derive(Clone, Default)]
pub struct MemoStore(Rc<Memos>);

impl MemoStore {
    /// A fresh, empty store, for a host to hand to its pursuers.
    pub fn new() -> Self {
        Self::default()
    }

    pub(crate) fn memos(&self) -> &Memos {
        &self.0
    }
}

/// The value of the first entry whose key `matches`, or `make()` kept under `key()`.
pub fn get_or<K, V: Clone>(
    memo: &Memo<K, V>,
    capacity: usize,
    matches: impl Fn(&K) -> bool,
    key: impl FnOnce() -> K,
    make: impl FnOnce() -> V,
) -> V {
    if let Some(hit) = memo
        .borrow()
        .iter()
        .find(|(k, _)| matches(k))
        .map(|(_, v)| v.clone())
    {
        return hit;
    }
    let value = make();
    let mut m = memo.borrow_mut();
    if m.len() >= capacity {
        m.pop_front();
    }
    m.push_back((key(), value.clone()));
    value
}
