//! Empty-space skipping for the exact integrator: the cells on which the transfer function
//! is transparent over the cell's whole scalar range. The walk still crosses them (it must,
//! to find where the ray goes), but their segments are dropped before any transfer-function
//! lookup or integration.

use rayon::prelude::*;

use crate::base::transfer::TransparentRange;

/// One bit per cell (as numbered in the segments a ray source pushes): set when every
/// scalar the cell can produce lies in one transparent range of the transfer function.
#[derive(Debug, Clone)]
pub struct TransparentCells {
    words: Vec<u64>,
    count: usize,
}

impl TransparentCells {
    /// The mask of `n` cells, cell `c` spanning the scalars `range_of(c)` = `(min, max)`
    /// (a NaN in either keeps the cell). `None` when no cell is transparent.
    pub fn build(
        n: usize,
        ranges: &[TransparentRange],
        range_of: impl Fn(usize) -> (f64, f64) + Sync,
    ) -> Option<TransparentCells> {
        if ranges.is_empty() || n == 0 {
            return None;
        }
        let inside = |(min, max): (f64, f64)| {
            // The last range starting at or below `min` is the only candidate.
            let i = ranges.partition_point(|r| r.lo <= min);
            i > 0 && ranges[i - 1].holds(min, max)
        };
        let words: Vec<u64> = (0..n.div_ceil(64))
            .into_par_iter()
            .map(|w| {
                let mut bits = 0u64;
                for i in 0..64.min(n - w * 64) {
                    bits |= (inside(range_of(w * 64 + i)) as u64) << i;
                }
                bits
            })
            .collect();
        let count = words.iter().map(|w| w.count_ones() as usize).sum();
        (count > 0).then_some(TransparentCells { words, count })
    }

    /// Whether `cell` is transparent (false for a cell beyond the mask).
    #[inline(always)]
    pub fn contains(&self, cell: u32) -> bool {
        self.words
            .get(cell as usize / 64)
            .is_some_and(|w| (w >> (cell % 64)) & 1 == 1)
    }

    /// How many cells are transparent.
    pub fn count(&self) -> usize {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_nan() {
        let r = [
            TransparentRange {
                lo: f64::NEG_INFINITY,
                hi: 0.1,
            },
            TransparentRange { lo: 0.5, hi: 0.7 },
        ];
        let cells = [
            (-3.0, 0.05),    // inside the first
            (0.05, 0.1),     // touches the first's excluded end
            (0.5, 0.69),     // inside the second
            (0.4, 0.6),      // straddles
            (f64::NAN, 0.0), // NaN: kept
            (0.2, 0.3),      // opaque range
        ];
        let m = TransparentCells::build(cells.len(), &r, |c| cells[c]).unwrap();
        let got: Vec<bool> = (0..cells.len() as u32).map(|c| m.contains(c)).collect();
        assert_eq!(got, [true, false, true, false, false, false]);
        assert_eq!(m.count(), 2);
        assert!(!m.contains(1000));
        // 130 cells: the bits of the last, partial word.
        let m =
            TransparentCells::build(130, &r, |c| if c == 129 { (0.6, 0.6) } else { (0.3, 0.3) })
                .unwrap();
        assert!(m.contains(129) && !m.contains(128) && m.count() == 1);
        assert!(TransparentCells::build(3, &r, |_| (0.3, 0.3)).is_none());
    }
}
