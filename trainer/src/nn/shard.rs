//! Sharding a batch across threads: the [`Plan`] that cuts a batch into row shards (and
//! encoder chunks), and [`run_shards`], which runs independent shard work items on scoped
//! threads when the machine has the cores; [`join`] does the same for two closures.

/// How a batch is cut up for [`DsrNet`](super::DsrNet)'s forward and backward.
///
/// Rows (agents) are split into `n_shards` contiguous shards, each run on its own thread when
/// the machine has the cores; within a shard the encoder (embeddings and attention) runs
/// `chunk_agents` agents at a time so its per-token buffers stay in cache.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Plan {
    /// Agents per encoder chunk.
    pub chunk_agents: usize,
    /// Shards of a large batch.
    pub n_shards: usize,
    /// A batch runs as one shard unless every shard would get at least this many agents.
    pub min_shard_agents: usize,
}

impl Plan {
    /// The plan every public entry point uses.
    ///
    /// * 128 agents per chunk: the encoder's chunk buffers (tokens, attention intermediates
    ///   and, in backward, their gradients, about 8 KB per agent at d = 64 with 12 entities)
    ///   stay within a 2 MiB L2 instead of streaming hundreds of MB per pass through memory.
    /// * 2 shards, fixed rather than the machine's core count: the shard layout fixes the
    ///   order in which parameter gradients are summed, so a run is bit-identical on any
    ///   machine and under any timing. The shards run on two threads when
    ///   `std::thread::available_parallelism()` is at least 2, one after the other
    ///   otherwise (same results either way).
    /// * 128 agents per shard at least, so two shards from 256 rows: a thread start (tens of
    ///   µs) is a small part of a 128-row shard's forward and backward (about 0.5 ms for the
    ///   teacher). A training batch of 32 chunks × 8 steps has 1,000–2,500 alive rows at
    ///   N = 8–16, which the earlier minimum of 1,024 per shard ran on one thread whenever
    ///   fewer than 2,048 were alive.
    pub const DEFAULT: Plan = Plan {
        chunk_agents: 128,
        n_shards: 2,
        min_shard_agents: 128,
    };

    /// The plan of forwards without a backward (target network, bootstrap rows, acting).
    /// Their layout fixes no gradient sum, and an agent's Q-values do not depend on the
    /// other rows of its shard (for shards of 4 rows or more, tested), so shards may be
    /// smaller: two threads from 128 agents on (a batch's bootstrap rows, one per alive agent
    /// of each chunk, are 100–500).
    pub const FORWARD_ONLY: Plan = Plan {
        min_shard_agents: 64,
        ..Plan::DEFAULT
    };

    /// The row ranges of the shards of an `n`-agent batch (one empty shard when `n` is 0).
    pub(crate) fn shards(&self, n: usize) -> Vec<std::ops::Range<usize>> {
        let k = if n >= self.n_shards * self.min_shard_agents {
            self.n_shards.max(1)
        } else {
            1
        };
        let per = n.div_ceil(k);
        (0..k)
            .map(|i| (i * per).min(n)..((i + 1) * per).min(n))
            .collect()
    }
}

/// Whether shards may run on threads (the machine has more than one core).
fn threads_available() -> bool {
    static MULTI: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *MULTI.get_or_init(|| std::thread::available_parallelism().is_ok_and(|n| n.get() > 1))
}

/// Runs `f` on every item: the first on this thread, the others on scoped threads when
/// cores allow. Items are independent, so the results do not depend on the schedule.
pub(crate) fn run_shards<T: Send>(items: Vec<T>, f: impl Fn(T) + Sync) {
    if items.len() <= 1 || !threads_available() {
        items.into_iter().for_each(&f);
        return;
    }
    std::thread::scope(|s| {
        let mut items = items.into_iter();
        let first = items.next();
        let f = &f;
        for item in items {
            s.spawn(move || f(item));
        }
        if let Some(item) = first {
            f(item);
        }
    });
}

/// Runs `a` on this thread and `b` on a scoped thread when cores allow (one after the other
/// otherwise) and returns both results. They must be independent, so the results do not
/// depend on the schedule; a panic in `b` is resumed here.
pub(crate) fn join<A, B: Send>(a: impl FnOnce() -> A, b: impl FnOnce() -> B + Send) -> (A, B) {
    if !threads_available() {
        return (a(), b());
    }
    std::thread::scope(|s| {
        let hb = s.spawn(b);
        let ra = a();
        match hb.join() {
            Ok(rb) => (ra, rb),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}
