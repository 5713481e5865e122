//! Packet utilisation, counted only in builds with the `lane-stats` feature (the counters sit
//! in the traversal loops, so the default build has none).
//!
//! At every node a closest-hit or occlusion packet visits, the lanes still live in the packet
//! and the lanes whose ray enters the node's box are counted; utilisation is entering lanes /
//! (visits × lanes per packet): 1 when every visit does useful work in every lane. Counters
//! are per recursion level, which the renderer sets before tracing a level's batch.

#[cfg(feature = "lane-stats")]
mod counters {
    use std::cell::Cell;
    use std::sync::atomic::{AtomicU64, Ordering};

    pub const LEVELS: usize = 65;
    static VISITS: [AtomicU64; LEVELS] = [const { AtomicU64::new(0) }; LEVELS];
    static ENTERING: [AtomicU64; LEVELS] = [const { AtomicU64::new(0) }; LEVELS];
    thread_local!(static LEVEL: Cell<usize> = const { Cell::new(0) });

    pub fn set_level(level: u32) {
        LEVEL.with(|l| l.set((level as usize).min(LEVELS - 1)));
    }

    pub fn visit(entering: u32, lanes: usize) {
        let l = LEVEL.with(|l| l.get());
        VISITS[l].fetch_add(lanes as u64, Ordering::Relaxed);
        ENTERING[l].fetch_add(entering as u64, Ordering::Relaxed);
    }

    pub fn take() -> Vec<(u32, f64, u64)> {
        (0..LEVELS)
            .filter_map(|l| {
                let v = VISITS[l].swap(0, Ordering::Relaxed);
                let e = ENTERING[l].swap(0, Ordering::Relaxed);
                (v > 0).then(|| (l as u32, e as f64 / v as f64, v))
            })
            .collect()
    }
}

/// Sets the recursion level the current thread's next traces are counted under.
#[inline(always)]
pub fn set_level(_level: u32) {
    #[cfg(feature = "lane-stats")]
    counters::set_level(_level);
}

/// Counts one node visit of an `lanes`-wide packet in which `entering` lanes enter the box.
/// (Call sites are behind `#[cfg(feature = "lane-stats")]` too, so that not even the lane
/// count is computed in the default build.)
#[cfg(feature = "lane-stats")]
#[inline(always)]
pub fn visit(entering: u32, lanes: usize) {
    counters::visit(entering, lanes);
}

/// Per level with any visit: (level, utilisation, lane-visits), and resets the counters.
/// Empty without the `lane-stats` feature.
pub fn take() -> Vec<(u32, f64, u64)> {
    #[cfg(feature = "lane-stats")]
    return counters::take();
    #[cfg(not(feature = "lane-stats"))]
    Vec::new()
}
