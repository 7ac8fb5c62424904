//! Threads inside a rank (`decomposition.threads`, `dropmpi --threads N`).
//!
//! The neighbour build and the passes split their rows (owned particles,
//! or occupied cells for the build) into contiguous blocks, one per thread,
//! with about equal work. Each row is still computed by one thread, over
//! its neighbours in the list order, exactly as a single thread computes it;
//! the blocks are put back in row order. So the results have the same bits
//! for every thread count (docs/parallel.md): only the wall-clock changes.
//!
//! The threads are a crew kept by the calling thread (`Crew`): started at
//! its first pass of more than one block, and kept awake for a while after
//! each pass (`STAY_AWAKE`), so that the next pass finds them running. A
//! thread started per pass, or one that has gone to sleep, costs its core's
//! wake-up, and on a virtual machine that goes through the host: 1-7 ms per
//! pass was measured (docs/performance.md), where MPI ranks, which poll
//! while they wait, pay none. No worker calls MPI (the main thread does all
//! communication: `MPI_THREAD_FUNNELED`).

use std::any::Any;
use std::cell::RefCell;
use std::ops::Range;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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

/// `work(block)` for every block, each on its own thread (block 0 on the
/// calling thread); the results in block order.
pub fn map_blocks<T: Send>(blocks: &RowBlocks, work: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    let [first, rest @ ..] = blocks.blocks() else {
        return Vec::new();
    };
    if rest.is_empty() {
        return vec![work(first.clone())];
    }
    let results: Vec<Mutex<Option<T>>> = blocks.blocks().iter().map(|_| Mutex::new(None)).collect();
    on_crew(blocks.threads(), &|k| {
        let part = work(blocks.blocks()[k].clone());
        *results[k].lock().unwrap_or_else(PoisonError::into_inner) = Some(part);
    });
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .unwrap_or_else(PoisonError::into_inner)
                .expect("every job ran (a panic is raised before this)")
        })
        .collect()
}

/// Columns of rows that the blocks of a pass write in place: every block
/// gets the part of the columns that holds its own rows (`split_rows`), so
/// the threads write disjoint memory and no vector of rows has to be
/// copied into the particle arrays on one thread afterwards (that copy was
/// a serial part of every pass: docs/performance.md).
pub trait RowColumns: Send + Sized {
    /// The rows before `mid` and the rest, each indexed from 0.
    fn split_rows(self, mid: usize) -> (Self, Self);
}

/// One column. An empty one (an optional field that is off) splits into
/// two empty ones, so that a pass can carry it without using it.
impl<T: Send> RowColumns for &mut [T] {
    fn split_rows(self, mid: usize) -> (Self, Self) {
        if self.is_empty() {
            return self.split_at_mut(0);
        }
        self.split_at_mut(mid)
    }
}

impl<A: RowColumns, B: RowColumns> RowColumns for (A, B) {
    fn split_rows(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_rows(mid);
        let (b0, b1) = self.1.split_rows(mid);
        ((a0, b0), (a1, b1))
    }
}

/// `work(rows, part)` for every block of `blocks`, each on its own thread
/// (block 0 on the calling thread), where `part` is the part of `columns`
/// that holds the block's rows (row `rows.start + k` at index k). `columns`
/// holds rows `0..blocks.rows()` (an empty column none).
pub fn write_blocks<C: RowColumns>(blocks: &RowBlocks, columns: C, work: impl Fn(Range<usize>, C) + Sync) {
    let mut parts = Vec::with_capacity(blocks.threads());
    let (mut rest, mut at) = (columns, 0);
    for b in blocks.blocks() {
        let (part, tail) = rest.split_rows(b.end - at);
        parts.push(Mutex::new(Some(part)));
        (rest, at) = (tail, b.end);
    }
    let take = |k: usize| {
        parts[k]
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
            .expect("each block's part is taken once")
    };
    match blocks.threads() {
        0 => {}
        1 => work(blocks.blocks()[0].clone(), take(0)),
        jobs => on_crew(jobs, &|k| work(blocks.blocks()[k].clone(), take(k))),
    }
}

/// A chunk of `write_chunks`: its rows and their part of the columns,
/// until a thread takes it.
type Chunk<C> = Mutex<Option<(Range<usize>, C)>>;

/// How many pieces `write_chunks` cuts each block into.
const CHUNKS_PER_BLOCK: usize = 16;

/// `work(rows, part)` over the rows of `blocks` in chunks, as `write_blocks`
/// but balanced as the threads go: each block is cut into
/// `CHUNKS_PER_BLOCK` chunks of consecutive rows, thread k takes the chunks
/// of block k in order, and a thread that has finished its own block takes
/// the chunks still left in the others'. Which thread computes a row does
/// not change the row (each is computed whole, in list order), so the bits
/// are those of any other cut; only the wall-clock changes. Why: the blocks
/// are balanced by neighbour counts, but a pass's cost per entry differs
/// from row to row, and on a shared machine one core can run 30 % slower
/// than the other for seconds (a temporary timer saw the calling thread
/// wait up to 40 % of its block time for the worker's): fixed blocks then
/// wait for the slowest, where chunks are taken over by the faster thread.
pub fn write_chunks<C: RowColumns>(blocks: &RowBlocks, columns: C, work: impl Fn(Range<usize>, C) + Sync) {
    if blocks.threads() <= 1 {
        return write_blocks(blocks, columns, work);
    }
    // The chunks of every block, in row order, each with its part.
    let mut chunks: Vec<Vec<Chunk<C>>> = Vec::with_capacity(blocks.threads());
    let (mut rest, mut at) = (columns, 0);
    for b in blocks.blocks() {
        let mut of_block = Vec::with_capacity(CHUNKS_PER_BLOCK);
        for c in 0..CHUNKS_PER_BLOCK {
            let end = b.start + b.len() * (c + 1) / CHUNKS_PER_BLOCK;
            let (part, tail) = rest.split_rows(end - at);
            of_block.push(Mutex::new(Some((at..end, part))));
            (rest, at) = (tail, end);
        }
        chunks.push(of_block);
    }
    // The next chunk to take of each block.
    let next: Vec<AtomicUsize> = chunks.iter().map(|_| AtomicUsize::new(0)).collect();
    let jobs = blocks.threads();
    on_crew(jobs, &|k| {
        // Own block first, then the others', each from where it stands.
        for b in (0..jobs).map(|d| (k + d) % jobs) {
            loop {
                let c = next[b].fetch_add(1, Ordering::Relaxed);
                let Some(chunk) = chunks[b].get(c) else { break };
                let (rows, part) = chunk
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .take()
                    .expect("each chunk is taken once");
                work(rows, part);
            }
        }
    });
}

/// How long a worker keeps polling for the next job before it sleeps. The
/// gaps between the passes of a step are well under this; a pause for
/// output, or the end of a run, puts the workers to sleep.
const STAY_AWAKE: Duration = Duration::from_millis(5);

/// `job(k)` for k in `0..jobs`: job 0 on the calling thread, job k on
/// worker k of the calling thread's crew. Returns when every job is done; a
/// panic in any job is raised again here, after all of them have ended.
fn on_crew(jobs: usize, job: &(dyn Fn(usize) + Sync)) {
    CREW.with(|crew| match crew.try_borrow_mut() {
        Ok(mut crew) => crew.run(jobs, job),
        // A job that itself asks for blocks (none does today): its rows are
        // the same done one after another, so the bits are too.
        Err(_) => (0..jobs).for_each(job),
    })
}

thread_local! {
    /// The workers of this thread; they end with it.
    static CREW: RefCell<Crew> = RefCell::new(Crew::default());
}

/// A job as the workers see it: `job` borrowed from `Crew::run`'s caller,
/// its lifetime erased. `Crew::run` does not return before every worker
/// that takes it has finished with it.
#[derive(Clone, Copy)]
struct Job {
    /// The `Board::posted` count this job was posted under.
    number: u64,
    /// Jobs 0..jobs; worker k runs job k.
    jobs: usize,
    work: Option<*const (dyn Fn(usize) + Sync + 'static)>,
}

// SAFETY: `work` points to a `Sync` closure that outlives its use (`Job`).
unsafe impl Send for Job {}

/// What the calling thread and its workers share.
struct Board {
    /// Bumped once per job: a worker polls it for a number it has not seen.
    posted: AtomicU64,
    /// The job of `posted`, read under the lock together with its number.
    job: Mutex<Job>,
    /// Sleeping workers wait here for the next job or the end.
    wake: Condvar,
    /// Workers still running the current job.
    running: AtomicUsize,
    /// The first panic of a worker's job, raised again by `Crew::run`.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    stop: AtomicBool,
}

#[derive(Default)]
struct Crew {
    board: Option<Arc<Board>>,
    workers: Vec<JoinHandle<()>>,
}

impl Crew {
    fn run(&mut self, jobs: usize, job: &(dyn Fn(usize) + Sync)) {
        let board = self.board.get_or_insert_with(|| {
            Arc::new(Board {
                posted: AtomicU64::new(0),
                job: Mutex::new(Job {
                    number: 0,
                    jobs: 0,
                    work: None,
                }),
                wake: Condvar::new(),
                running: AtomicUsize::new(0),
                panic: Mutex::new(None),
                stop: AtomicBool::new(false),
            })
        });
        while self.workers.len() + 1 < jobs {
            let (board, index) = (Arc::clone(board), self.workers.len() + 1);
            self.workers.push(std::thread::spawn(move || work_for(&board, index)));
        }
        // SAFETY (the lifetime erasure): this function waits below until
        // `running` is 0, that is until every worker that took the job has
        // returned from it, also when job 0 panics; workers that do not take
        // it never call it.
        let work: *const (dyn Fn(usize) + Sync + 'static) = unsafe { std::mem::transmute(job) };
        board.running.store(jobs - 1, Ordering::Relaxed);
        {
            let mut posted = board.job.lock().unwrap_or_else(PoisonError::into_inner);
            let number = board.posted.load(Ordering::Relaxed) + 1;
            *posted = Job {
                number,
                jobs,
                work: Some(work),
            };
            board.posted.store(number, Ordering::Release);
        }
        board.wake.notify_all();
        let mine = catch_unwind(AssertUnwindSafe(|| job(0)));
        let mut polls = 0u32;
        while board.running.load(Ordering::Acquire) != 0 {
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(64) {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
        board.job.lock().unwrap_or_else(PoisonError::into_inner).work = None;
        // Taken before either is raised: a worker's panic left on the board
        // would be raised again by the next, sound pass.
        let theirs = board.panic.lock().unwrap_or_else(PoisonError::into_inner).take();
        if let Err(panic) = mine {
            resume_unwind(panic);
        }
        if let Some(panic) = theirs {
            resume_unwind(panic);
        }
    }
}

impl Drop for Crew {
    fn drop(&mut self) {
        let Some(board) = &self.board else { return };
        {
            let _job = board.job.lock().unwrap_or_else(PoisonError::into_inner);
            board.stop.store(true, Ordering::Release);
        }
        board.wake.notify_all();
        for worker in self.workers.drain(..) {
            // A worker's own panics are caught in `work_for`; nothing to raise.
            let _ = worker.join();
        }
    }
}

/// Worker `index`'s loop: wait for a job it has not seen (polling for
/// `STAY_AWAKE`, then asleep), run its part if it has one, and go on until
/// the crew ends.
fn work_for(board: &Board, index: usize) {
    let mut seen = 0u64;
    loop {
        let mut idle_since = Instant::now();
        let mut polls = 0u32;
        while board.posted.load(Ordering::Acquire) == seen {
            if board.stop.load(Ordering::Acquire) {
                return;
            }
            polls = polls.wrapping_add(1);
            if !polls.is_multiple_of(64) {
                std::hint::spin_loop();
            } else if idle_since.elapsed() <= STAY_AWAKE {
                // Polling, but giving the core to any other thread that is
                // ready: with more threads than cores (the bitwise tests run
                // 3 threads on 2 ranks on 2 cores) a pure spin would hold
                // the core its own job's thread waits for.
                std::thread::yield_now();
            } else {
                let job = board.job.lock().unwrap_or_else(PoisonError::into_inner);
                let _job = board
                    .wake
                    .wait_while(job, |_| {
                        board.posted.load(Ordering::Acquire) == seen && !board.stop.load(Ordering::Acquire)
                    })
                    .unwrap_or_else(PoisonError::into_inner);
                idle_since = Instant::now();
            }
        }
        let job = *board.job.lock().unwrap_or_else(PoisonError::into_inner);
        seen = job.number;
        let Some(work) = job.work.filter(|_| index < job.jobs) else {
            continue;
        };
        // SAFETY: `Crew::run` keeps the closure alive until `running` is 0.
        let result = catch_unwind(AssertUnwindSafe(|| unsafe { (*work)(index) }));
        if let Err(panic) = result {
            board
                .panic
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .get_or_insert(panic);
        }
        board.running.fetch_sub(1, Ordering::Release);
    }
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

    /// A block's rows, panicking with "row i" at the first of `rows` in it.
    fn panic_at(block: Range<usize>, rows: &[usize]) -> Range<usize> {
        if let Some(i) = rows.iter().find(|&&i| block.contains(&i)) {
            panic!("row {i}");
        }
        block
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

    /// A panic in a worker's block reaches the caller, after every block
    /// has ended, and the crew runs the next pass as before.
    #[test]
    fn a_panic_in_a_worker_is_raised_and_the_crew_goes_on() {
        let blocks = RowBlocks::balanced(3, 300, |_| 1);
        let caught = std::panic::catch_unwind(|| map_blocks(&blocks, |b| panic_at(b, &[250])));
        let message = caught.expect_err("the panic of row 250 is raised");
        assert_eq!(message.downcast_ref::<String>().map(String::as_str), Some("row 250"));
        // Block 0's panic too (the calling thread's own block).
        assert!(std::panic::catch_unwind(|| map_blocks(&blocks, |b| panic_at(b, &[0]))).is_err());
        assert_eq!(map_blocks(&blocks, |b| panic_at(b, &[])), blocks.blocks());
    }

    /// When the calling thread's block and a worker's both panic, the
    /// caller's panic is raised and the worker's is not left for the next
    /// pass.
    #[test]
    fn two_panics_in_one_pass_leave_nothing_for_the_next() {
        let blocks = RowBlocks::balanced(2, 100, |_| 1);
        let caught = std::panic::catch_unwind(|| map_blocks(&blocks, |b| panic_at(b, &[0, 99])));
        let message = caught.expect_err("a panic is raised");
        assert_eq!(message.downcast_ref::<String>().map(String::as_str), Some("row 0"));
        assert_eq!(map_blocks(&blocks, |b| panic_at(b, &[])), blocks.blocks());
    }

    /// Many passes in a row on the kept crew, alternating the thread count
    /// (a crew of 4 workers running jobs for 1 to 5 threads): every pass
    /// gives every row once, each from its own block.
    #[test]
    fn the_kept_crew_runs_every_pass_once() {
        let n = 1000;
        for pass in 0..100usize {
            let threads = 1 + pass % 5;
            let blocks = RowBlocks::balanced(threads, n, |_| 1);
            let sums = map_blocks(&blocks, |b| b.map(|i| i * pass).sum::<usize>());
            assert_eq!(sums.iter().sum::<usize>(), pass * n * (n - 1) / 2, "pass {pass}");
            let owners = map_blocks(&blocks, |b| (b.clone(), std::thread::current().id()));
            assert_eq!(
                owners.iter().map(|(b, _)| b.clone()).collect::<Vec<_>>(),
                blocks.blocks()
            );
            let mut ids: Vec<_> = owners.iter().map(|(_, id)| format!("{id:?}")).collect();
            ids.dedup();
            assert_eq!(ids.len(), threads, "pass {pass}: one thread per block");
        }
    }

    /// A block that itself asks for threads gets its rows one after
    /// another, with the same results.
    #[test]
    fn a_nested_pass_runs_in_the_calling_block() {
        let outer = RowBlocks::balanced(2, 4, |_| 1);
        let inner = RowBlocks::balanced(3, 50, |_| 1);
        let sums = map_blocks(&outer, |rows| {
            rows.map(|k| {
                map_blocks(&inner, |b| b.map(|i| i * k).sum::<usize>())
                    .iter()
                    .sum::<usize>()
            })
            .collect::<Vec<_>>()
        });
        assert_eq!(sums.concat(), (0..4).map(|k| k * 49 * 50 / 2).collect::<Vec<_>>());
    }

    /// Each block writes its own rows in place: every row once, at its
    /// index, on any thread count; an empty column rides along unused.
    #[test]
    fn write_blocks_writes_every_row_in_place_once() {
        let n = 777;
        for threads in 1..=5 {
            let blocks = RowBlocks::balanced(threads, n, |i| (i % 5) as u64);
            let mut squares = vec![0u64; n + 3];
            let mut unused: Vec<f64> = Vec::new();
            let ids: Vec<_> = (0..blocks.threads()).map(|_| Mutex::new(None)).collect();
            write_blocks(&blocks, (&mut squares[..n], &mut unused[..]), |rows, (out, empty)| {
                assert_eq!(out.len(), rows.len());
                assert!(empty.is_empty());
                let k = blocks.blocks().iter().position(|b| *b == rows).expect("a block");
                *ids[k].lock().unwrap() = Some(format!("{:?}", std::thread::current().id()));
                for (slot, i) in out.iter_mut().zip(rows) {
                    *slot += (i * i) as u64 + 1;
                }
            });
            let expected: Vec<u64> = (0..n as u64).map(|i| i * i + 1).chain([0, 0, 0]).collect();
            assert_eq!(squares, expected, "{threads} threads");
            let mut ids: Vec<_> = ids
                .into_iter()
                .map(|m| m.into_inner().unwrap().expect("every block ran"))
                .collect();
            ids.sort();
            ids.dedup();
            assert_eq!(ids.len(), threads, "one thread per block");
        }
    }

    /// Chunks cover every row once, at its index, on any thread count, also
    /// when a block has fewer rows than chunks; a slow block's chunks are
    /// taken over by the other threads.
    #[test]
    fn write_chunks_writes_every_row_once_and_shares_a_slow_block() {
        for (n, threads) in [(777, 1), (777, 2), (777, 3), (5, 2), (40, 4)] {
            let blocks = RowBlocks::balanced(threads, n, |_| 1);
            let mut rows_seen = vec![0u32; n];
            let mut unused: Vec<f64> = Vec::new();
            let workers = Mutex::new(Vec::new());
            write_chunks(&blocks, (&mut rows_seen[..], &mut unused[..]), |rows, (out, empty)| {
                assert_eq!(out.len(), rows.len());
                assert!(empty.is_empty());
                // Block 0's first chunk is slow: the others take its later chunks.
                if rows.start == 0 && threads > 1 {
                    std::thread::sleep(Duration::from_millis(100));
                }
                workers
                    .lock()
                    .unwrap()
                    .push((rows.start, format!("{:?}", std::thread::current().id())));
                for (slot, i) in out.iter_mut().zip(rows) {
                    *slot += 1 + i as u32;
                }
            });
            let expected: Vec<u32> = (0..n as u32).map(|i| i + 1).collect();
            assert_eq!(rows_seen, expected, "{n} rows, {threads} threads");
            if threads > 1 && n >= CHUNKS_PER_BLOCK * threads {
                let workers = workers.into_inner().unwrap();
                let first = &workers.iter().find(|(start, _)| *start == 0).unwrap().1;
                let block0 = blocks.blocks()[0].clone();
                let helped = workers.iter().any(|(start, id)| block0.contains(start) && id != first);
                assert!(
                    helped,
                    "{n} rows, {threads} threads: no thread helped the slow block: {workers:?}"
                );
            }
        }
    }

    #[test]
    fn map_blocks_keeps_block_order_on_any_thread_count() {
        let n = 777;
        let serial: Vec<u64> = (0..n as u64).map(|i| i * i).collect();
        for threads in 1..=5 {
            let blocks = RowBlocks::balanced(threads, n, |i| (i % 7) as u64);
            assert_eq!(blocks.threads(), threads);
            let rows = map_blocks(&blocks, |b| b.map(|i| (i * i) as u64).collect::<Vec<_>>());
            assert_eq!(rows.concat(), serial, "{threads} threads");
            let sums = map_blocks(&blocks, |b| b.sum::<usize>());
            assert_eq!(sums.iter().sum::<usize>(), n * (n - 1) / 2, "{threads} threads");
        }
    }
}
