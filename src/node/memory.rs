//! The heap's freed memory handed back to the OS, every [`TRIM_PERIOD`].
//!
//! glibc's allocator keeps memory that the program frees in its arenas for reuse and
//! returns to the OS only what is free at the top of each. The node's steady churn (the
//! 1 kHz state samples its writers hold until acknowledged, a bag file's buffers at every
//! split) leaves free holes in between, so the resident size crept up for half an hour
//! while the live heap stayed flat (heaptrack: 7.5 MiB at minutes 1, 4 and 8 of a soak).
//! `malloc_trim(0)` releases the free pages of every arena (`madvise`), so the resident
//! size follows the live heap. It takes well under a millisecond on this heap.

use std::time::Duration;

/// How often the heap is trimmed.
pub const TRIM_PERIOD: Duration = Duration::from_secs(30);

/// Hands the heap's free pages back to the OS; whether any were (glibc), or false where
/// the allocator has no such call.
pub fn trim() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: malloc_trim only releases free memory; it takes the arenas' locks
        // itself and invalidates no allocation.
        unsafe { libc::malloc_trim(0) != 0 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

/// Trims the heap every [`TRIM_PERIOD`], for ever.
pub async fn trim_loop() {
    let mut tick = tokio::time::interval(TRIM_PERIOD);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    tick.tick().await; // the first tick is at once
    loop {
        tick.tick().await;
        trim();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn freed_small_blocks_go_back_to_the_os() {
        // 64 MiB in 64 KiB blocks (below glibc's mmap threshold, so in an arena), every
        // other one freed: 32 MiB of holes between live blocks, which glibc keeps
        // resident without a trim.
        fn resident() -> u64 {
            let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
            statm
                .split_whitespace()
                .nth(1)
                .unwrap()
                .parse::<u64>()
                .unwrap()
                * 4096
        }
        let mut blocks: Vec<Vec<u8>> = (0..1024).map(|i| vec![i as u8; 64 * 1024]).collect();
        let mut kept = Vec::new();
        for (i, b) in blocks.drain(..).enumerate() {
            if i % 2 == 0 {
                kept.push(b);
            }
        }
        let before = resident();
        assert!(trim(), "glibc returned nothing to the OS");
        let after = resident();
        assert!(
            after + 16 * 1024 * 1024 < before + 1024 * 1024,
            "resident {before} -> {after} B"
        );
        assert_eq!(kept.len(), 512);
        assert!(kept.iter().enumerate().all(|(k, b)| b[0] == (2 * k) as u8));
    }
}
