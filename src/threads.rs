//! Threads inside a rank (`decomposition.threads`, `dropmpi --threads N`).
//!
//! The neighbour build and the passes split their rows (owned particles,
//! or occupied cells for the build) into contiguous blocks, one per thread,
//! with about equal work. Each row is still computed by one thread, over
//! its neighbours in the list order, exactly as a single thread computes it;
//! the blocks are put back in row order. So the results have the same bits
//! for every thread count (docs/parallel.md): only the wall-clock changes.
//!
//! The threads are scoped (`std::thread::scope`) and started per pass: no
//! pool to keep, no thread outlives the data it reads, and none calls MPI
//! (the main thread does all communication: `MPI_THREAD_FUNNELED`).

use std::ops::Range;

/// Contiguous blocks of rows `0..n`, one per thread, in row order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowBlocks {
    blocks: Vec<Range<usize>>,
}

impl RowBlocks {
    /// All `n` rows in one block: one thread.
    pub fn single(n: usize) -> Self {
        Self {
            blocks: std::iter::once(0..n).collect(),
        }
    }

    /// At most `threads` blocks of rows `0..n` with about equal total
    /// `cost` (plus one per row, so that rows without work still spread).
    /// Fewer blocks when there are fewer rows than threads.
    pub fn balanced(threads: usize, n: usize, cost: impl Fn(usize) -> u64) -> Self {
        let threads = threads.clamp(1, n.max(1));
        if threads == 1 {
            return Self::single(n);
        }
        let weight = |i: usize| cost(i) + 1;
        let total: u64 = (0..n).map(weight).sum();
        let mut blocks = Vec::with_capacity(threads);
        let (mut start, mut sum) = (0, 0u64);
        for i in 0..n {
            sum += weight(i);
            // Close block k once the running sum passes k/threads of the total.
            let k = blocks.len() as u64 + 1;
            if k < threads as u64 && sum * threads as u64 >= total * k {
                blocks.push(start..i + 1);
                start = i + 1;
            }
        }
        blocks.push(start..n);
        Self { blocks }
    }

    /// The number of threads these blocks use.
    pub fn threads(&self) -> usize {
        self.blocks.len()
    }

    /// The blocks, in row order.
    pub fn blocks(&self) -> &[Range<usize>] {
        &self.blocks
    }

    /// The number of rows.
    pub fn rows(&self) -> usize {
        self.blocks.last().map_or(0, |b| b.end)
    }
}

/// `row(i)` for every row of `blocks`, in row order: block k on thread k
/// (block 0 on the calling thread). A panic in a thread is raised again here.
pub fn map_rows<T: Send>(blocks: &RowBlocks, row: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let n = blocks.rows();
    if blocks.threads() == 1 {
        return (0..n).map(row).collect();
    }
    // Each thread writes its block's rows straight into the result: no
    // per-block vectors to concatenate (a copy of every row of every pass).
    let mut out: Vec<T> = Vec::with_capacity(n);
    let mut spare = &mut out.spare_capacity_mut()[..n];
    let mut parts = Vec::with_capacity(blocks.threads());
    for b in blocks.blocks() {
        let (part, rest) = spare.split_at_mut(b.len());
        parts.push((b.clone(), part));
        spare = rest;
    }
    let row = &row;
    std::thread::scope(|scope| {
        let mut parts = parts.into_iter();
        let (first, first_part) = parts.next().expect("at least one block");
        let handles: Vec<_> = parts
            .map(|(b, part)| scope.spawn(move || fill_rows(b, part, row)))
            .collect();
        fill_rows(first, first_part, row);
        for handle in handles {
            if let Err(panic) = handle.join() {
                std::panic::resume_unwind(panic);
            }
        }
    });
    // SAFETY: the blocks partition 0..n in order (`RowBlocks`), and every
    // block's slots were written above (a panic never gets here).
    unsafe { out.set_len(n) };
    out
}

/// `row(i)` into the slots of block `rows`.
fn fill_rows<T>(rows: Range<usize>, slots: &mut [std::mem::MaybeUninit<T>], row: &impl Fn(usize) -> T) {
    debug_assert_eq!(rows.len(), slots.len());
    for (slot, i) in slots.iter_mut().zip(rows) {
        slot.write(row(i));
    }
}

/// `work(block)` for every block, each on its own thread (block 0 on the
/// calling thread); the results in block order.
pub fn map_blocks<T: Send>(blocks: &RowBlocks, work: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    let [first, rest @ ..] = blocks.blocks() else {
        return Vec::new();
    };
    if rest.is_empty() {
        return vec![work(first.clone())];
    }
    let work = &work;
    std::thread::scope(|scope| {
        let handles: Vec<_> = rest
            .iter()
            .map(|b| {
                let b = b.clone();
                scope.spawn(move || work(b))
            })
            .collect();
        let mut out = Vec::with_capacity(blocks.threads());
        out.push(work(first.clone()));
        for handle in handles {
            match handle.join() {
                Ok(part) => out.push(part),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocks cover 0..n in order, without gaps or overlaps.
    fn assert_partition(blocks: &RowBlocks, n: usize) {
        let mut next = 0;
        for b in blocks.blocks() {
            assert_eq!(b.start, next, "{blocks:?}");
            assert!(b.end >= b.start, "{blocks:?}");
            next = b.end;
        }
        assert_eq!(next, n, "{blocks:?}");
    }

    #[test]
    fn balanced_blocks_split_the_cost_evenly() {
        // Rows of cost 0..1000: the total is front-light, so the first
        // block must hold more rows than the last.
        let n = 1000;
        let blocks = RowBlocks::balanced(4, n, |i| i as u64);
        assert_partition(&blocks, n);
        assert_eq!(blocks.threads(), 4);
        let cost = |b: &Range<usize>| b.clone().map(|i| i as u64 + 1).sum::<u64>();
        let total: u64 = (0..n as u64).map(|i| i + 1).sum();
        for b in blocks.blocks() {
            let share = cost(b) as f64 / total as f64;
            assert!((share - 0.25).abs() < 0.01, "{b:?} holds {share:.3} of the cost");
        }
        assert!(blocks.blocks()[0].len() > 2 * blocks.blocks()[3].len(), "{blocks:?}");
    }

    #[test]
    fn fewer_rows_than_threads_give_fewer_blocks() {
        for n in 0..5 {
            let blocks = RowBlocks::balanced(8, n, |_| 1);
            assert_partition(&blocks, n);
            assert!(blocks.threads() <= n.max(1), "{n} rows: {blocks:?}");
        }
    }

    #[test]
    fn map_rows_keeps_row_order_on_any_thread_count() {
        let n = 777;
        let serial: Vec<u64> = (0..n as u64).map(|i| i * i).collect();
        for threads in 1..=5 {
            let blocks = RowBlocks::balanced(threads, n, |i| (i % 7) as u64);
            assert_eq!(blocks.threads(), threads);
            let rows = map_rows(&blocks, |i| (i * i) as u64);
            assert_eq!(rows, serial, "{threads} threads");
            let sums = map_blocks(&blocks, |b| b.sum::<usize>());
            assert_eq!(sums.iter().sum::<usize>(), n * (n - 1) / 2, "{threads} threads");
        }
    }
}
