//! The collective operations a distributed render needs, as a trait ([`Communicator`]) with
//! two implementations: MPI (the `mpi` feature, `distributed::mpi`) and ranks as threads of
//! one process ([`LocalRanks`]: tests, and trying a decomposition without MPI).
//!
//! Every operation is collective: every rank calls it, in the same order. Data travel as
//! `f64` words (counts are exact integers below 2⁵³).

use std::sync::{Arc, Barrier, Mutex};

use crate::base::error::{Error, Result};

/// The collectives of a distributed render.
pub trait Communicator {
    /// This rank, `0 ≤ rank < size`.
    fn rank(&self) -> usize;
    /// Number of ranks (≥ 1).
    fn size(&self) -> usize;
    /// All-to-all: `send[q]` goes to rank `q` (`send.len() == size`); returns what each
    /// rank sent to this one, by rank.
    fn exchange(&self, send: Vec<Vec<f64>>) -> Result<Vec<Vec<f64>>>;
    /// Rank 0 receives every rank's `data`, by rank; the other ranks get an empty vector.
    fn gather(&self, data: Vec<f64>) -> Result<Vec<Vec<f64>>>;
    /// The element-wise maximum of `v` over all ranks (every rank passes the same length).
    fn max(&self, v: &[f64]) -> Result<Vec<f64>>;
    /// The element-wise sum of `v` over all ranks.
    fn sum(&self, v: &[f64]) -> Result<Vec<f64>>;
}

/// The element-wise minimum over ranks, through [`Communicator::max`].
pub fn min<C: Communicator + ?Sized>(comm: &C, v: &[f64]) -> Result<Vec<f64>> {
    let neg: Vec<f64> = v.iter().map(|x| -x).collect();
    Ok(comm.max(&neg)?.into_iter().map(|x| -x).collect())
}

/// `size` ranks as threads of this process, exchanging through shared memory.
pub struct LocalRanks {
    rank: usize,
    shared: Arc<Shared>,
}

struct Shared {
    size: usize,
    /// `mail[to][from]`.
    mail: Mutex<Vec<Vec<Vec<f64>>>>,
    barrier: Barrier,
}

impl LocalRanks {
    /// Run `f` on `size` ranks, each on its own thread with its communicator, and return
    /// their results by rank. A rank that panics makes this panic (after the others
    /// finish or block: use it for tests and tools, not servers).
    pub fn run<R: Send>(size: usize, f: impl Fn(&LocalRanks) -> R + Sync) -> Vec<R> {
        let size = size.max(1);
        let shared = Arc::new(Shared {
            size,
            mail: Mutex::new(vec![vec![Vec::new(); size]; size]),
            barrier: Barrier::new(size),
        });
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..size)
                .map(|rank| {
                    let comm = LocalRanks {
                        rank,
                        shared: shared.clone(),
                    };
                    let f = &f;
                    s.spawn(move || f(&comm))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| match h.join() {
                    Ok(r) => r,
                    Err(p) => std::panic::resume_unwind(p),
                })
                .collect()
        })
    }

    fn mail(&self) -> std::sync::MutexGuard<'_, Vec<Vec<Vec<f64>>>> {
        self.shared.mail.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Post `send[to]` for every `to`, wait, take this rank's mail, wait.
    fn post_all(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        {
            let mut m = self.mail();
            for (to, d) in send.into_iter().enumerate() {
                m[to][self.rank] = d;
            }
        }
        self.shared.barrier.wait();
        let got = std::mem::take(&mut self.mail()[self.rank]);
        {
            self.mail()[self.rank] = vec![Vec::new(); self.shared.size];
        }
        self.shared.barrier.wait();
        got
    }

    fn reduce(&self, v: &[f64], op: fn(f64, f64) -> f64) -> Vec<f64> {
        let got = self.post_all(vec![v.to_vec(); self.shared.size]);
        let mut out = v.to_vec();
        for (from, d) in got.iter().enumerate() {
            if from == self.rank {
                continue;
            }
            for (o, x) in out.iter_mut().zip(d) {
                *o = op(*o, *x);
            }
        }
        out
    }
}

impl Communicator for LocalRanks {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.shared.size
    }
    fn exchange(&self, send: Vec<Vec<f64>>) -> Result<Vec<Vec<f64>>> {
        if send.len() != self.shared.size {
            return Err(Error::Unsupported(format!(
                "exchange with {} parts among {} ranks",
                send.len(),
                self.shared.size
            )));
        }
        Ok(self.post_all(send))
    }
    fn gather(&self, data: Vec<f64>) -> Result<Vec<Vec<f64>>> {
        let mut send = vec![Vec::new(); self.shared.size];
        send[0] = data;
        let got = self.post_all(send);
        Ok(if self.rank == 0 { got } else { Vec::new() })
    }
    fn max(&self, v: &[f64]) -> Result<Vec<f64>> {
        Ok(self.reduce(v, f64::max))
    }
    fn sum(&self, v: &[f64]) -> Result<Vec<f64>> {
        Ok(self.reduce(v, |a, b| a + b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collectives_on_threads() {
        let out = LocalRanks::run(4, |c| {
            let r = c.rank() as f64;
            let send: Vec<Vec<f64>> = (0..c.size()).map(|q| vec![r, q as f64]).collect();
            let got = c.exchange(send).unwrap_or_default();
            let mx = c.max(&[r, -r]).unwrap_or_default();
            let mn = min(c, &[r]).unwrap_or_default();
            let s = c.sum(&[1.0, r]).unwrap_or_default();
            let g = c.gather(vec![r; c.rank() + 1]).unwrap_or_default();
            (got, mx, mn, s, g)
        });
        for (rank, (got, mx, mn, s, g)) in out.into_iter().enumerate() {
            assert_eq!(got.len(), 4);
            for (from, d) in got.iter().enumerate() {
                assert_eq!(d, &vec![from as f64, rank as f64]);
            }
            assert_eq!(mx, vec![3.0, 0.0]);
            assert_eq!(mn, vec![0.0]);
            assert_eq!(s, vec![4.0, 6.0]);
            if rank == 0 {
                assert_eq!(g.len(), 4);
                assert_eq!(g[2], vec![2.0; 3]);
            } else {
                assert!(g.is_empty());
            }
        }
    }
}
