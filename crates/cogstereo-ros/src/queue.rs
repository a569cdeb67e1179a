//! The live node's input: left and right images arrive on their own topics, are paired by
//! header stamp, and each pair waits in a slot of one for the pipeline. When the pipeline is
//! behind, a new pair replaces the waiting one (the robot wants the newest view, not a backlog)
//! and the replaced pair is counted as dropped: nothing queues without bound.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// Images of one side kept while waiting for their partner.
pub const UNPAIRED_KEPT: usize = 8;

/// One side's image, with its stamp in ns.
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped<T> {
    pub stamp_ns: i64,
    pub value: T,
}

/// A left and a right image of the same moment.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair<T> {
    pub left: Stamped<T>,
    pub right: Stamped<T>,
}

/// Pairs left and right images whose stamps differ by at most `tolerance_ns`.
#[derive(Debug)]
pub struct Pairer<T> {
    tolerance_ns: i64,
    left: VecDeque<Stamped<T>>,
    right: VecDeque<Stamped<T>>,
    /// Images that fell out of the bounded buffers without a partner.
    pub unpaired: u64,
}

impl<T> Pairer<T> {
    pub fn new(tolerance_ns: i64) -> Self {
        Self {
            tolerance_ns,
            left: VecDeque::new(),
            right: VecDeque::new(),
            unpaired: 0,
        }
    }

    /// Images waiting for a partner, both sides together (at most twice [`UNPAIRED_KEPT`]).
    pub fn waiting(&self) -> usize {
        self.left.len() + self.right.len()
    }

    /// Adds an image of one side; returns the pair it completes, if any. Older images of both
    /// sides than the pair's are let go (they can no longer pair in order).
    pub fn push(&mut self, is_left: bool, image: Stamped<T>) -> Option<Pair<T>> {
        let (mine, other) = if is_left {
            (&mut self.left, &mut self.right)
        } else {
            (&mut self.right, &mut self.left)
        };
        let best = other
            .iter()
            .enumerate()
            .filter(|(_, o)| (o.stamp_ns - image.stamp_ns).abs() <= self.tolerance_ns)
            .min_by_key(|(_, o)| (o.stamp_ns - image.stamp_ns).abs())
            .map(|(i, _)| i);
        let Some(i) = best else {
            mine.push_back(image);
            if mine.len() > UNPAIRED_KEPT {
                mine.pop_front();
                self.unpaired += 1;
            }
            return None;
        };
        // Everything older than the partner on its side, and all this side waited with, is stale.
        self.unpaired += i as u64 + mine.len() as u64;
        mine.clear();
        let partner = other.drain(..=i).last()?;
        Some(if is_left {
            Pair {
                left: image,
                right: partner,
            }
        } else {
            Pair {
                left: partner,
                right: image,
            }
        })
    }
}

/// A slot of one between the pairer and the pipeline.
#[derive(Debug)]
pub struct Latest<T> {
    state: Mutex<SlotState<T>>,
    ready: Condvar,
}

#[derive(Debug)]
struct SlotState<T> {
    value: Option<T>,
    dropped: u64,
    closed: bool,
}

impl<T> Default for SlotState<T> {
    fn default() -> Self {
        Self {
            value: None,
            dropped: 0,
            closed: false,
        }
    }
}

impl<T> Default for Latest<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Latest<T> {
    pub fn new() -> Self {
        Self {
            state: Mutex::new(SlotState::default()),
            ready: Condvar::new(),
        }
    }

    /// Puts `value` in the slot, replacing (and counting as dropped) one that waited.
    pub fn put(&self, value: T) {
        let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if s.value.replace(value).is_some() {
            s.dropped += 1;
        }
        self.ready.notify_one();
    }

    /// Takes the waiting value, waiting up to `timeout` for one; `None` on timeout or once closed
    /// and empty.
    pub fn take(&self, timeout: Duration) -> Option<T> {
        let s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let (mut s, _) = self
            .ready
            .wait_timeout_while(s, timeout, |s| s.value.is_none() && !s.closed)
            .unwrap_or_else(|p| p.into_inner());
        s.value.take()
    }

    /// Values replaced before the pipeline took them.
    pub fn dropped(&self) -> u64 {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).dropped
    }

    /// Wakes the taker for good.
    pub fn close(&self) {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).closed = true;
        self.ready.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(stamp_ns: i64) -> Stamped<i64> {
        Stamped {
            stamp_ns,
            value: stamp_ns,
        }
    }

    #[test]
    fn pairs_form_by_stamp_and_stale_images_are_counted() {
        let mut p = Pairer::new(10);
        assert_eq!(p.push(true, at(100)), None);
        assert_eq!(p.push(true, at(150)), None);
        // The right image of 150 arrives: 100 can no longer pair.
        let pair = p.push(false, at(152)).unwrap();
        assert_eq!((pair.left.stamp_ns, pair.right.stamp_ns), (150, 152));
        assert_eq!(p.unpaired, 1);
        assert_eq!(p.push(false, at(200)), None);
        assert_eq!(p.push(true, at(205)).unwrap().right.stamp_ns, 200);
        // A side that never pairs stays bounded.
        for t in 0..20 {
            assert_eq!(p.push(true, at(1000 + 100 * t)), None);
        }
        assert_eq!(p.left.len(), UNPAIRED_KEPT);
        assert_eq!(p.waiting(), UNPAIRED_KEPT + p.right.len());
    }

    #[test]
    fn a_busy_pipeline_gets_the_newest_pair_and_the_rest_are_counted() {
        let slot = Latest::new();
        for v in 0..5 {
            slot.put(v);
        }
        assert_eq!(slot.take(Duration::ZERO), Some(4));
        assert_eq!(slot.dropped(), 4);
        assert_eq!(slot.take(Duration::from_millis(1)), None);
        slot.put(9);
        assert_eq!(slot.take(Duration::ZERO), Some(9));
        assert_eq!(slot.dropped(), 4);
        slot.close();
        assert_eq!(slot.take(Duration::from_secs(5)), None);
    }
}
