//! Counting the frames a receiver could not decode, so the Zenoh shell can log the first
//! failure on each key and only count the rest: one bad publisher must not flood the logs.
//! Pure bookkeeping, no logging here.

use std::collections::HashMap;

/// Decode failures, in total and per key.
///
/// At most `key_limit` keys are tracked one by one (1024 by default), so a publisher that
/// invents keys cannot grow the table without bound; failures on further keys still count in
/// [`total`](Self::total) but are never reported as first (better silent than a log flood).
#[derive(Debug, Clone)]
pub struct DropCounter {
    per_key: HashMap<String, u64>,
    total: u64,
    key_limit: usize,
}

impl Default for DropCounter {
    fn default() -> Self {
        Self::with_key_limit(1024)
    }
}

impl DropCounter {
    /// A counter that tracks up to 1024 keys one by one.
    pub fn new() -> Self {
        Self::default()
    }

    /// A counter that tracks up to `key_limit` keys one by one.
    pub fn with_key_limit(key_limit: usize) -> Self {
        Self { per_key: HashMap::new(), total: 0, key_limit }
    }

    /// Counts one failure on `key`; true when it is the first on that key (log this one).
    pub fn record(&mut self, key: &str) -> bool {
        self.total += 1;
        if let Some(count) = self.per_key.get_mut(key) {
            *count += 1;
            return false;
        }
        if self.per_key.len() >= self.key_limit {
            return false;
        }
        self.per_key.insert(key.to_owned(), 1);
        true
    }

    /// All failures counted, on every key.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The failures counted on `key` (0 for a key beyond the limit).
    pub fn on_key(&self, key: &str) -> u64 {
        self.per_key.get(key).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_failure_per_key_is_reported_once() {
        let mut drops = DropCounter::new();
        assert!(drops.record("perimeter/s/pose/d1"));
        assert!(!drops.record("perimeter/s/pose/d1"));
        assert!(drops.record("perimeter/s/pose/d2"));
        assert!(!drops.record("perimeter/s/pose/d1"));
        assert_eq!(drops.on_key("perimeter/s/pose/d1"), 3);
        assert_eq!(drops.on_key("perimeter/s/pose/d2"), 1);
        assert_eq!(drops.on_key("perimeter/s/intruder"), 0);
        assert_eq!(drops.total(), 4);
    }

    #[test]
    fn keys_beyond_the_limit_are_counted_but_never_first() {
        let mut drops = DropCounter::with_key_limit(2);
        assert!(drops.record("a"));
        assert!(drops.record("b"));
        assert!(!drops.record("c"));
        assert!(!drops.record("c"));
        assert!(!drops.record("a"));
        assert_eq!((drops.total(), drops.on_key("a"), drops.on_key("c")), (5, 2, 0));
    }
}
