//! The row cache of the streamed chain.

/// A few rows of one level, least recently used evicted first. Slots are
/// stable: a row stays where it is until it is evicted.
pub(crate) struct RowCache {
    pub(crate) slots: Vec<(usize, u64, Vec<f32>)>,
    pub(crate) cap: usize,
    pub(crate) clock: u64,
}

impl RowCache {
    pub(crate) fn find(&mut self, row: usize) -> Option<usize> {
        self.clock += 1;
        let k = self.slots.iter().position(|s| s.0 == row)?;
        self.slots[k].1 = self.clock;
        Some(k)
    }
    /// A slot and its buffer of `len` values for a new row (the least recently used one's, when full).
    pub(crate) fn take(&mut self, len: usize) -> (usize, Vec<f32>) {
        if self.slots.len() < self.cap {
            self.slots.push((usize::MAX, 0, Vec::new()));
            return (self.slots.len() - 1, vec![0f32; len]);
        }
        let k = (0..self.slots.len()).min_by_key(|&k| self.slots[k].1).expect("cap >= 1");
        self.slots[k].0 = usize::MAX;
        (k, std::mem::take(&mut self.slots[k].2))
    }
    pub(crate) fn insert(&mut self, slot: usize, row: usize, data: Vec<f32>) -> usize {
        self.clock += 1;
        self.slots[slot] = (row, self.clock, data);
        slot
    }
}
