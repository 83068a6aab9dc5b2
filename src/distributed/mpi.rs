//! The collectives over MPI (the `mpi` feature): rsmpi's all-to-all-v, gather-v and
//! all-reduce on any MPI communicator.

use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::traits::{Communicator as MpiCommunicator, CommunicatorCollectives, Root};
use mpi::Count;

use crate::base::error::{Error, Result};

/// An MPI communicator as a [`super::Communicator`] (`MpiComm::new(universe.world())`).
pub struct MpiComm<C: MpiCommunicator> {
    comm: C,
}

impl<C: MpiCommunicator> MpiComm<C> {
    /// Wrap `comm`.
    pub fn new(comm: C) -> Self {
        MpiComm { comm }
    }
    /// The wrapped communicator.
    pub fn inner(&self) -> &C {
        &self.comm
    }
}

/// A length as an MPI count (MPI counts are 32-bit).
fn count(n: usize) -> Result<Count> {
    Count::try_from(n).map_err(|_| {
        Error::TooLarge(format!(
            "{n} numbers in one MPI message: more than an MPI count holds ({})",
            Count::MAX
        ))
    })
}

fn displacements(counts: &[Count]) -> Result<Vec<Count>> {
    let mut d = Vec::with_capacity(counts.len());
    let mut acc: i64 = 0;
    for &c in counts {
        d.push(count(acc as usize)?);
        acc += c as i64;
    }
    count(acc as usize)?;
    Ok(d)
}

impl<C: MpiCommunicator> super::Communicator for MpiComm<C> {
    fn rank(&self) -> usize {
        self.comm.rank() as usize
    }
    fn size(&self) -> usize {
        self.comm.size() as usize
    }
    fn exchange(&self, send: Vec<Vec<f64>>) -> Result<Vec<Vec<f64>>> {
        let n = self.size();
        if send.len() != n {
            return Err(Error::Unsupported(format!(
                "exchange with {} parts among {n} ranks",
                send.len()
            )));
        }
        let send_counts: Vec<Count> = send.iter().map(|v| count(v.len())).collect::<Result<_>>()?;
        let mut recv_counts: Vec<Count> = vec![0; n];
        self.comm
            .all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let send_displs = displacements(&send_counts)?;
        let recv_displs = displacements(&recv_counts)?;
        let flat: Vec<f64> = send.into_iter().flatten().collect();
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        crate::base::budget::check_items(|| "fragments received".into(), total as u128, 8)?;
        let mut buf = vec![0.0f64; total];
        {
            let s = Partition::new(&flat[..], &send_counts[..], &send_displs[..]);
            let mut r = PartitionMut::new(&mut buf[..], &recv_counts[..], &recv_displs[..]);
            self.comm.all_to_all_varcount_into(&s, &mut r);
        }
        Ok(split(buf, &recv_counts))
    }
    fn gather(&self, data: Vec<f64>) -> Result<Vec<Vec<f64>>> {
        let root = self.comm.process_at_rank(0);
        let n = count(data.len())?;
        if self.comm.rank() == 0 {
            let mut counts: Vec<Count> = vec![0; self.size()];
            root.gather_into_root(&n, &mut counts[..]);
            let displs = displacements(&counts)?;
            let total: usize = counts.iter().map(|&c| c as usize).sum();
            crate::base::budget::check_items(|| "the gathered image".into(), total as u128, 8)?;
            let mut buf = vec![0.0f64; total];
            {
                let mut r = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
                root.gather_varcount_into_root(&data[..], &mut r);
            }
            Ok(split(buf, &counts))
        } else {
            root.gather_into(&n);
            root.gather_varcount_into(&data[..]);
            Ok(Vec::new())
        }
    }
    fn max(&self, v: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![0.0f64; v.len()];
        self.comm
            .all_reduce_into(v, &mut out[..], SystemOperation::max());
        Ok(out)
    }
    fn sum(&self, v: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![0.0f64; v.len()];
        self.comm
            .all_reduce_into(v, &mut out[..], SystemOperation::sum());
        Ok(out)
    }
}

/// `buf` cut into consecutive parts of `counts` numbers.
fn split(buf: Vec<f64>, counts: &[Count]) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(counts.len());
    let mut at = 0usize;
    for &c in counts {
        let c = c as usize;
        out.push(buf[at..at + c].to_vec());
        at += c;
    }
    out
}
