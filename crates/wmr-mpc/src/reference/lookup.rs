//! Finding the interval of a sorted table that holds a value, in `O(1)`
//! for tables whose keys are spread out about evenly (time knots, arc-length
//! grids): a table of uniform buckets gives the first interval of the
//! value's bucket, a short forward scan the interval, a binary search the
//! rest when a bucket holds many keys. Built once; a lookup allocates
//! nothing.

/// Forward steps before falling back to a binary search.
const SCAN: usize = 8;

/// Bucket index over sorted keys `k_0 <= ... <= k_n` (`n >= 1`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct IntervalIndex {
    start: f64,
    per_unit: f64,
    /// For each bucket, the interval holding its lower edge.
    first: Vec<usize>,
}

impl IntervalIndex {
    /// The index of `keys` (sorted, finite, at least two).
    pub fn new(keys: &[f64]) -> IntervalIndex {
        let n = keys.len() - 1;
        let (start, end) = (keys[0], keys[n]);
        let buckets = n.max(1);
        let per_unit = if end > start {
            buckets as f64 / (end - start)
        } else {
            0.0
        };
        let first = (0..buckets)
            .map(|b| {
                let edge = start + b as f64 / per_unit.max(f64::MIN_POSITIVE);
                interval_by_search(keys, edge)
            })
            .collect();
        IntervalIndex {
            start,
            per_unit,
            first,
        }
    }

    /// The interval `i` with `keys[i] <= x < keys[i + 1]`, clamped to the
    /// first and last interval (NaN gives the first).
    pub fn interval(&self, keys: &[f64], x: f64) -> usize {
        if x.is_nan() {
            return 0;
        }
        let last = keys.len() - 2;
        let b = ((x - self.start) * self.per_unit).clamp(0.0, (self.first.len() - 1) as f64);
        let mut i = self.first[b as usize];
        // The bucket's edge may round past `x`.
        while i > 0 && keys[i] > x {
            i -= 1;
        }
        for _ in 0..SCAN {
            if i >= last || keys[i + 1] > x {
                return i;
            }
            i += 1;
        }
        i + interval_by_search(&keys[i..], x)
    }
}

/// The interval holding `x` by binary search (clamped as above).
fn interval_by_search(keys: &[f64], x: f64) -> usize {
    keys.partition_point(|&k| k <= x).clamp(1, keys.len() - 1) - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The index agrees with a binary search everywhere, on even, clustered
    /// and repeated keys, inside and outside the range.
    #[test]
    fn agrees_with_binary_search() {
        let tables: [Vec<f64>; 4] = [
            (0..50).map(|i| i as f64 * 0.3).collect(),
            (0..200).map(|i| (i as f64 / 20.0).powi(4)).collect(),
            vec![1.0, 2.0],
            vec![0.0, 1.0, 1.0, 1.0, 2.0, 5.0],
        ];
        for keys in &tables {
            let index = IntervalIndex::new(keys);
            let (a, b) = (keys[0], keys[keys.len() - 1]);
            for k in -50..=1050 {
                let x = a + (b - a) * k as f64 / 1000.0;
                assert_eq!(
                    index.interval(keys, x),
                    interval_by_search(keys, x),
                    "x = {x}"
                );
            }
            for &x in keys {
                assert_eq!(
                    index.interval(keys, x),
                    interval_by_search(keys, x),
                    "key {x}"
                );
            }
            assert_eq!(index.interval(keys, f64::NAN), 0);
        }
    }
}
