//! The processes one run is spread over: this process alone, or the ranks
//! of an MPI job (`mpirun -np K ncap train es …`, feature `mpi`).
//!
//! Only what the algorithm needs crosses between ranks: ES evaluates
//! candidates, and candidate `i` is always the same perturbation with the
//! same episode seed whoever evaluates it, so the ranks exchange just
//! `(candidate, return)` pairs and every rank then takes the same update.
//! Which rank evaluates what therefore cannot change a result: one process
//! with any `--threads` and K ranks give the same weights to the bit.
//!
//! Failure never hangs a rank: a rank whose work fails still takes part in
//! the exchange, marking its slots failed, so every rank learns of it at the
//! same collective and returns an error naming the rank. A rank that dies
//! outright is Open MPI's to report: `mpirun` kills the job and names it.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::parallel::map_indexed;

/// Nanoseconds this process spent waiting for the other ranks to arrive at
/// an exchange (their work taking longer), and in the exchanges themselves.
static WAITING_NS: AtomicU64 = AtomicU64::new(0);
static EXCHANGE_NS: AtomicU64 = AtomicU64::new(0);

/// Time spent so far under MPI, in seconds: `(waiting, exchanging)`.
/// Waiting is the load imbalance (the slowest rank's share, the straggler
/// episode); exchanging is the cost of moving the `(candidate, return)`
/// pairs. Both 0 for one process.
pub fn communication_seconds() -> (f64, f64) {
    let s = |a: &AtomicU64| a.load(Ordering::Relaxed) as f64 * 1e-9;
    (s(&WAITING_NS), s(&EXCHANGE_NS))
}

#[cfg(feature = "mpi")]
fn add_time(counter: &AtomicU64, since: std::time::Instant) {
    let ns = u64::try_from(since.elapsed().as_nanos()).unwrap_or(u64::MAX);
    counter.fetch_add(ns, Ordering::Relaxed);
}

/// This process's place in the run: rank `rank` of `size`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ranks {
    rank: usize,
    size: usize,
}

/// The work of some rank failed (and the exchange still completed).
#[derive(Debug)]
pub enum RankFailure<E> {
    /// This rank's own work failed.
    Here(E),
    /// Another rank reported a failure of its share.
    Elsewhere {
        /// The rank that failed.
        rank: usize,
    },
}

impl Ranks {
    /// This process alone.
    pub const LOCAL: Ranks = Ranks { rank: 0, size: 1 };

    /// This rank's index, `0..size`.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// How many ranks there are.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Whether this is rank 0, the one that writes files and prints.
    pub fn is_root(&self) -> bool {
        self.rank == 0
    }

    /// Items `0..n` as shared out: rank `r` takes `r, r + K, r + 2K, …`, so
    /// the shares differ by at most one item for any `n` and `K`.
    pub fn share(&self, n: usize) -> Vec<usize> {
        (self.rank..n).step_by(self.size.max(1)).collect()
    }

    /// Every rank's `mine` (all of the same length), concatenated in rank
    /// order, on every rank.
    pub fn all_gather(&self, mine: &[f64]) -> Vec<f64> {
        if self.size == 1 {
            return mine.to_vec();
        }
        self.all_gather_mpi(mine)
    }

    /// Every rank's `mine`, in rank order, on every rank. Texts travel as
    /// one byte per `f64` slot, padded to the longest: this is for short
    /// messages (why a rank cannot go on), not for data.
    pub fn all_gather_text(&self, mine: &str) -> Vec<String> {
        let lengths = self.all_gather(&[mine.len() as f64]);
        let longest = lengths.iter().fold(0.0f64, |a, &b| a.max(b)) as usize;
        let mut slots = vec![0.0; longest];
        for (slot, byte) in slots.iter_mut().zip(mine.bytes()) {
            *slot = f64::from(byte);
        }
        let all = self.all_gather(&slots);
        lengths
            .iter()
            .enumerate()
            .map(|(r, &len)| {
                let bytes: Vec<u8> = all[r * longest..r * longest + len as usize]
                    .iter()
                    .map(|&b| b as u8)
                    .collect();
                String::from_utf8_lossy(&bytes).into_owned()
            })
            .collect()
    }

    /// Rank 0's `bytes` on every rank (the others' input is ignored).
    pub fn broadcast(&self, bytes: Vec<u8>) -> Vec<u8> {
        if self.size == 1 {
            return bytes;
        }
        self.broadcast_mpi(bytes)
    }

    /// `work` on items `0..n`, each computed once on some rank (with up to
    /// `threads` threads there, as [`map_indexed`]), every value on every
    /// rank in item order.
    pub fn map<S, E>(
        &self,
        n: usize,
        threads: usize,
        init: impl Fn() -> Result<S, E> + Sync,
        work: impl Fn(&mut S, usize) -> Result<f64, E> + Sync,
    ) -> Result<Vec<f64>, RankFailure<E>>
    where
        E: Send,
    {
        if self.size == 1 {
            return map_indexed(n, threads, init, work).map_err(RankFailure::Here);
        }
        let items = self.share(n);
        let local = map_indexed(items.len(), threads, init, |s, k| work(s, items[k]));
        // Every rank sends the same number of (status, value) slots: the
        // largest share. Status 1 is a value, 0 an unused slot, -1 failure.
        let slots = n.div_ceil(self.size);
        let mut mine = vec![0.0; 2 * slots];
        match &local {
            Ok(values) => {
                for (k, v) in values.iter().enumerate() {
                    mine[2 * k] = 1.0;
                    mine[2 * k + 1] = *v;
                }
            }
            Err(_) => mine.iter_mut().step_by(2).for_each(|s| *s = -1.0),
        }
        let all = self.all_gather(&mine);
        if let Err(e) = local {
            return Err(RankFailure::Here(e));
        }
        let mut out = vec![f64::NAN; n];
        for r in 0..self.size {
            let theirs = &all[2 * slots * r..2 * slots * (r + 1)];
            for (k, pair) in theirs.chunks_exact(2).enumerate() {
                if pair[0] < 0.0 {
                    return Err(RankFailure::Elsewhere { rank: r });
                }
                let i = r + k * self.size;
                if pair[0] > 0.0 && i < n {
                    out[i] = pair[1];
                }
            }
        }
        Ok(out)
    }
}

/// Whether this process was started by an MPI launcher (`mpirun`, `srun`):
/// the environment variables Open MPI, PMI and PMIx set for every rank.
pub fn launched_by_mpi() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// An MPI session: initialised once, for as long as the command runs,
/// finalised on drop.
pub struct Session {
    #[cfg(feature = "mpi")]
    _universe: mpi::environment::Universe,
    ranks: Ranks,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("ranks", &self.ranks)
            .finish()
    }
}

/// MPI could not be used.
#[derive(Debug, thiserror::Error)]
pub enum MpiError {
    /// This build has no MPI.
    #[error(
        "this ncap was built without MPI: build it with `cargo build --release -p host-sim --features mpi` (Open MPI and libclang: scripts/install-deps.sh)"
    )]
    NotBuilt,
    /// MPI was initialised already, or refused.
    #[error("MPI could not be initialised (it can be, once per process)")]
    Init,
}

impl Session {
    /// Join the MPI job this process belongs to (a singleton job of one
    /// rank when not started by `mpirun`).
    pub fn start() -> Result<Session, MpiError> {
        #[cfg(feature = "mpi")]
        {
            use mpi::traits::Communicator;
            // MPI is called from the training thread only; episodes run on
            // worker threads that never touch it.
            let (universe, _) =
                mpi::initialize_with_threading(mpi::Threading::Funneled).ok_or(MpiError::Init)?;
            let world = universe.world();
            let ranks = Ranks {
                rank: usize::try_from(world.rank()).map_err(|_| MpiError::Init)?,
                size: usize::try_from(world.size()).map_err(|_| MpiError::Init)?,
            };
            Ok(Session {
                _universe: universe,
                ranks,
            })
        }
        #[cfg(not(feature = "mpi"))]
        Err(MpiError::NotBuilt)
    }

    /// Where this process stands.
    pub fn ranks(&self) -> Ranks {
        self.ranks
    }

    /// End the whole job now with `code` (`MPI_Abort`): for an error on one
    /// rank that the others cannot know of, so that none waits forever.
    pub fn abort(&self, code: i32) -> ! {
        #[cfg(feature = "mpi")]
        {
            use mpi::traits::Communicator;
            mpi::topology::SimpleCommunicator::world().abort(code)
        }
        #[cfg(not(feature = "mpi"))]
        std::process::exit(code)
    }
}

#[cfg(feature = "mpi")]
impl Ranks {
    fn all_gather_mpi(&self, mine: &[f64]) -> Vec<f64> {
        use mpi::traits::CommunicatorCollectives;
        let world = mpi::topology::SimpleCommunicator::world();
        let mut all = vec![0.0; mine.len() * self.size];
        // The barrier separates waiting for the slowest rank from the
        // exchange itself, for communication_seconds (it changes no value).
        let t = std::time::Instant::now();
        world.barrier();
        add_time(&WAITING_NS, t);
        let t = std::time::Instant::now();
        world.all_gather_into(mine, &mut all[..]);
        add_time(&EXCHANGE_NS, t);
        all
    }

    fn broadcast_mpi(&self, mut bytes: Vec<u8>) -> Vec<u8> {
        use mpi::traits::{Communicator, Root};
        let world = mpi::topology::SimpleCommunicator::world();
        let root = world.process_at_rank(0);
        let mut len = [bytes.len() as u64];
        root.broadcast_into(&mut len[..]);
        bytes.resize(len[0] as usize, 0);
        root.broadcast_into(&mut bytes[..]);
        bytes
    }
}

#[cfg(not(feature = "mpi"))]
impl Ranks {
    // Without MPI there is only Ranks::LOCAL (size 1), which never gets here.
    fn all_gather_mpi(&self, mine: &[f64]) -> Vec<f64> {
        mine.to_vec()
    }

    fn broadcast_mpi(&self, bytes: Vec<u8>) -> Vec<u8> {
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_text_gathered_on_one_rank_comes_back_byte_for_byte() {
        for text in ["", "sigma is 0.05 on rank 1 and 0.1 on rank 0", "σ₀ = ln 2"] {
            assert_eq!(Ranks::LOCAL.all_gather_text(text), vec![text.to_string()]);
        }
    }

    #[test]
    fn shares_cover_every_item_once_for_any_rank_count() {
        for n in [0, 1, 7, 64, 65] {
            for size in 1..6 {
                let mut seen = vec![0; n];
                for rank in 0..size {
                    let share = Ranks { rank, size }.share(n);
                    assert!(share.len() <= n.div_ceil(size));
                    for i in share {
                        seen[i] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "n = {n}, size = {size}");
            }
        }
    }

    #[test]
    fn local_map_is_map_indexed() {
        let v = Ranks::LOCAL
            .map(5, 2, || Ok::<_, ()>(()), |_, i| Ok(i as f64 * 0.5))
            .unwrap();
        assert_eq!(v, [0.0, 0.5, 1.0, 1.5, 2.0]);
        let e = Ranks::LOCAL.map(
            5,
            1,
            || Ok(()),
            |_, i| if i == 3 { Err(i) } else { Ok(0.0) },
        );
        assert!(matches!(e, Err(RankFailure::Here(3))));
    }
}
