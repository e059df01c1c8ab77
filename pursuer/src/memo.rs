//! The small per-thread memos the pursuers of one process share (solved tables, splits,
//! payoff maps and their shares): a bounded list of (key, value), searched by exact equality
//! of the key, the oldest dropped first. A hit is what a fresh computation gives, so results
//! do not depend on whether agents share a process; per thread, so parallel episodes never
//! contend for one.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::thread::LocalKey;

pub type Memo<K, V> = RefCell<VecDeque<(K, V)>>;

/// The value of the first entry whose key `matches`, or `make()` kept under `key()`.
pub fn get_or<K, V: Clone>(
    memo: &'static LocalKey<Memo<K, V>>,
    capacity: usize,
    matches: impl Fn(&K) -> bool,
    key: impl FnOnce() -> K,
    make: impl FnOnce() -> V,
) -> V {
    if let Some(hit) = memo.with(|m| {
        m.borrow()
            .iter()
            .find(|(k, _)| matches(k))
            .map(|(_, v)| v.clone())
    }) {
        return hit;
    }
    let value = make();
    memo.with(|m| {
        let mut m = m.borrow_mut();
        if m.len() >= capacity {
            m.pop_front();
        }
        m.push_back((key(), value.clone()));
    });
    value
}
