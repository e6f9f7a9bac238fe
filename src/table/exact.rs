//! Exact sums of a run's ray batches, so that the table does not depend on how the batches were
//! grouped: in one process, split over shards, or resumed from a checkpoint.
//!
//! Each batch of rays is tallied in plain f64 (in a fixed order, so the batch's sums do not
//! depend on threads), and the batches' sums are added *exactly*: an [`ExactSum`] holds the
//! running total as a non-overlapping expansion (Shewchuk 1997, "Adaptive precision
//! floating-point arithmetic and fast robust geometric predicates", the grow-expansion step),
//! and [`ExactSum::value`] rounds the exact total to the nearest f64 once, at the end (the
//! correctly rounded final step of Python's `math.fsum`). An exact sum is independent of the
//! order and grouping of its terms, so any split of a run into batches, shards or resumed
//! pieces gives the same bits; and the rounding error of the table is one rounding per batch
//! (the batch's own f64 sum of at most 524 288 paths) plus one at the end, whatever the number
//! of batches: it does not grow with the length of the run.

use super::{Counters, Tally};

/// An exact sum of finite f64 terms, rounded to the nearest f64 by [`ExactSum::value`].
///
/// The partials are non-overlapping and ordered by increasing magnitude; their exact sum is
/// the exact sum of every term added. The largest is kept apart (`last`), so a sum of one
/// term (a cell traced in one batch, the common case) allocates nothing. Non-finite terms are
/// not allowed (path weights are finite: a non-finite one ends its path as `invalid`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExactSum {
    /// The partials below the largest, increasing in magnitude.
    lower: Vec<f64>,
    /// The largest partial (0 for an empty sum).
    last: f64,
}

impl ExactSum {
    /// Adds `x` exactly. Zero is skipped; a non-finite `x` is a logic error (debug assert).
    #[inline]
    pub fn add(&mut self, mut x: f64) {
        debug_assert!(x.is_finite(), "exact sums take finite terms, got {x}");
        if x == 0.0 {
            return;
        }
        if self.last == 0.0 {
            // Empty (a non-empty sum's largest partial is never 0).
            self.last = x;
            return;
        }
        let p = &mut self.lower;
        p.push(self.last);
        let mut i = 0;
        for j in 0..p.len() {
            let mut y = p[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            // Fast two-sum: |x| ≥ |y|, so hi + lo = x + y exactly.
            let hi = x + y;
            let lo = y - (hi - x);
            if lo != 0.0 {
                p[i] = lo;
                i += 1;
            }
            x = hi;
        }
        p.truncate(i);
        if x == 0.0 {
            // Exact cancellation of the largest: the next partial below becomes the largest.
            self.last = p.pop().unwrap_or(0.0);
        } else {
            self.last = x;
        }
    }

    /// Adds another exact sum exactly.
    pub fn add_sum(&mut self, o: &ExactSum) {
        for &p in &o.lower {
            self.add(p);
        }
        self.add(o.last);
    }

    /// The exact total rounded to the nearest f64 (ties to even).
    pub fn value(&self) -> f64 {
        let p = &self.lower;
        let mut n = p.len();
        let mut hi = self.last;
        let mut lo = 0.0;
        while n > 0 {
            let x = hi;
            n -= 1;
            let y = p[n];
            hi = x + y;
            let yr = hi - x;
            lo = y - yr;
            if lo != 0.0 {
                break;
            }
        }
        // hi + lo is exact; the partials below n decide a tie of the rounding of hi + lo.
        if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
            let y = lo * 2.0;
            let x = hi + y;
            if y == x - hi {
                hi = x;
            }
        }
        hi
    }

    /// The partials (non-overlapping, increasing magnitude): the exact state, for shard and
    /// checkpoint files. Empty for a sum of nothing.
    pub fn partials(&self) -> Vec<f64> {
        let mut v = self.lower.clone();
        if self.last != 0.0 {
            v.push(self.last);
        }
        v
    }

    /// Rebuilds a sum from stored partials (added exactly, so any finite list is accepted).
    pub fn from_partials(partials: &[f64]) -> ExactSum {
        let mut s = ExactSum::default();
        for &p in partials {
            s.add(p);
        }
        s
    }
}

/// Exact sums of a [`Tally`]'s fields over batches: the state of one incident direction of one
/// realization while its batches are being traced.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactTally {
    /// The tally's shape (binning, channels, max bounces) with its integer counts summed; its
    /// f64 fields are unused (zero) until [`ExactTally::round`].
    counts: Tally,
    sum_w: Vec<ExactSum>,
    sum_w2: Vec<ExactSum>,
    albedo_w: Vec<ExactSum>,
    albedo_w2: Vec<ExactSum>,
    by_bounce: Vec<ExactSum>,
}

impl ExactTally {
    /// An empty sum of tallies shaped like `shape` (its values are ignored).
    pub fn empty_like(shape: &Tally) -> Self {
        let mut counts = Tally::new(shape.binning, shape.channels, shape.by_bounce.len() as u32);
        counts.by_bounce = vec![0.0; shape.by_bounce.len()];
        let e = |n: usize| vec![ExactSum::default(); n];
        Self {
            sum_w: e(shape.sum_w.len()),
            sum_w2: e(shape.sum_w2.len()),
            albedo_w: e(shape.albedo_w.len()),
            albedo_w2: e(shape.albedo_w2.len()),
            by_bounce: e(shape.by_bounce.len()),
            counts,
        }
    }

    /// Adds one batch's tally exactly. Panics when its shape differs.
    pub fn add(&mut self, t: &Tally) {
        let add = |acc: &mut [ExactSum], v: &[f64]| {
            assert_eq!(acc.len(), v.len(), "adding a tally of another shape");
            for (a, &x) in acc.iter_mut().zip(v) {
                a.add(x);
            }
        };
        add(&mut self.sum_w, &t.sum_w);
        add(&mut self.sum_w2, &t.sum_w2);
        add(&mut self.albedo_w, &t.albedo_w);
        add(&mut self.albedo_w2, &t.albedo_w2);
        add(&mut self.by_bounce, &t.by_bounce);
        self.add_counts(t);
    }

    fn add_counts(&mut self, t: &Tally) {
        assert_eq!(
            self.counts.rays.len(),
            t.rays.len(),
            "adding a tally of another shape"
        );
        for (a, b) in self.counts.rays.iter_mut().zip(&t.rays) {
            *a += b;
        }
        self.counts.counters.add(&t.counters);
        self.counts.edge_skips += t.edge_skips;
    }

    /// Adds another exact tally of the same shape exactly.
    pub fn merge(&mut self, o: &ExactTally) {
        let add = |acc: &mut [ExactSum], v: &[ExactSum]| {
            assert_eq!(acc.len(), v.len(), "merging tallies of another shape");
            for (a, x) in acc.iter_mut().zip(v) {
                a.add_sum(x);
            }
        };
        add(&mut self.sum_w, &o.sum_w);
        add(&mut self.sum_w2, &o.sum_w2);
        add(&mut self.albedo_w, &o.albedo_w);
        add(&mut self.albedo_w2, &o.albedo_w2);
        add(&mut self.by_bounce, &o.by_bounce);
        self.add_counts(&o.counts);
    }

    /// How the paths summed so far ended.
    pub fn counters(&self) -> Counters {
        self.counts.counters
    }

    /// The tally of everything added, each sum rounded once to the nearest f64.
    pub fn round(&self) -> Tally {
        let r = |v: &[ExactSum]| v.iter().map(ExactSum::value).collect::<Vec<f64>>();
        Tally {
            sum_w: r(&self.sum_w),
            sum_w2: r(&self.sum_w2),
            albedo_w: r(&self.albedo_w),
            albedo_w2: r(&self.albedo_w2),
            by_bounce: r(&self.by_bounce),
            ..self.counts.clone()
        }
    }

    /// The exact state as five lists of partial lists (Σw, Σw², albedo Σw, albedo Σw², Σw by
    /// bounce), in that order, for shard and checkpoint files; the counts are in
    /// [`ExactTally::counts`].
    pub fn sums(&self) -> [&[ExactSum]; 5] {
        [
            &self.sum_w,
            &self.sum_w2,
            &self.albedo_w,
            &self.albedo_w2,
            &self.by_bounce,
        ]
    }

    /// The integer part: per-bin ray counts, counters and edge skips (f64 fields zero).
    pub fn counts(&self) -> &Tally {
        &self.counts
    }

    /// Rebuilds an exact tally from its parts ([`ExactTally::sums`] and
    /// [`ExactTally::counts`]); `None` when the lengths do not fit the counts' shape.
    pub fn from_parts(counts: Tally, sums: [Vec<ExactSum>; 5]) -> Option<Self> {
        let [sum_w, sum_w2, albedo_w, albedo_w2, by_bounce] = sums;
        let fits = sum_w.len() == counts.sum_w.len()
            && sum_w2.len() == counts.sum_w2.len()
            && albedo_w.len() == counts.albedo_w.len()
            && albedo_w2.len() == counts.albedo_w2.len()
            && by_bounce.len() == counts.by_bounce.len();
        fits.then(|| {
            let mut counts = counts;
            for v in [
                &mut counts.sum_w,
                &mut counts.sum_w2,
                &mut counts.albedo_w,
                &mut counts.albedo_w2,
                &mut counts.by_bounce,
            ] {
                v.iter_mut().for_each(|x| *x = 0.0);
            }
            Self {
                counts,
                sum_w,
                sum_w2,
                albedo_w,
                albedo_w2,
                by_bounce,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    /// Seed of the random terms.
    const SEED: u64 = 0xe8ac_7001;

    fn sum(xs: &[f64]) -> f64 {
        let mut s = ExactSum::default();
        xs.iter().for_each(|&x| s.add(x));
        s.value()
    }

    #[test]
    fn cancellation_and_ties_are_exact() {
        assert_eq!(sum(&[1e100, 1.0, -1e100]), 1.0);
        assert_eq!(sum(&[]), 0.0);
        assert_eq!(sum(&[0.1; 10]), 1.0);
        // 1 + 2^-53 is a tie between 1 and 1 + 2^-52: ties to even gives 1; a tiny extra term
        // breaks the tie upward, and the plain f64 sum misses it.
        let e = f64::EPSILON / 2.0;
        assert_eq!(sum(&[1.0, e]), 1.0);
        assert_eq!(sum(&[1.0, e, e * 1e-10]), 1.0 + f64::EPSILON);
        assert_eq!(1.0 + e + e * 1e-10, 1.0);
        assert_eq!(sum(&[-1.0, -e, -e * 1e-10]), -1.0 - f64::EPSILON);
    }

    #[test]
    fn a_long_sum_is_correctly_rounded_where_the_plain_sum_drifts() {
        // 10⁷ × 0.1 (the f64 nearest 0.1, exactly 0.1000000000000000055511151231257827…):
        // the exact total is 1000000.000000000055511…, which rounds to 1e6; the running f64 sum
        // is off by about 1.6e-4.
        let mut s = ExactSum::default();
        let mut plain = 0.0;
        for _ in 0..10_000_000 {
            s.add(0.1);
            plain += 0.1;
        }
        assert_eq!(s.value(), 1e6);
        assert!((plain - 1e6f64).abs() > 1e-5, "{plain}");
    }

    #[test]
    fn any_order_and_grouping_gives_the_same_bits() {
        let mut r = rng::stream(SEED, rng::tag::TEST, &[0]);
        let xs: Vec<f64> = (0..5000)
            .map(|_| {
                let m: f64 = r.random::<f64>() - 0.3;
                m * 10f64.powi(r.random_range(-30..30))
            })
            .collect();
        let want = sum(&xs);
        for k in 0..20u64 {
            let mut ys = xs.clone();
            // Fisher-Yates with the test stream.
            let mut rr = rng::stream(SEED, rng::tag::TEST, &[1, k]);
            for i in (1..ys.len()).rev() {
                ys.swap(i, rr.random_range(0..=i));
            }
            // Grouped into pieces summed separately, then merged.
            let cut = rr.random_range(1..ys.len());
            let mut a = ExactSum::default();
            let mut b = ExactSum::default();
            ys[..cut].iter().for_each(|&x| a.add(x));
            ys[cut..].iter().for_each(|&x| b.add(x));
            a.add_sum(&b);
            assert_eq!(a.value().to_bits(), want.to_bits(), "permutation {k}");
            assert_eq!(
                ExactSum::from_partials(&a.partials()).value().to_bits(),
                want.to_bits()
            );
        }
    }

    #[test]
    fn a_tally_split_anywhere_rounds_to_the_same_table() {
        use crate::table::Binning;
        let binning = Binning::new(3, 4);
        let mut r = rng::stream(SEED, rng::tag::TEST, &[2]);
        let batches: Vec<Tally> = (0..9)
            .map(|_| {
                let mut t = Tally::new(binning, 2, 3);
                for _ in 0..200 {
                    let w = [r.random::<f64>(), r.random::<f64>() * 1e-9];
                    t.add_escaped(r.random_range(0..12), r.random_range(1..5), &w);
                    t.counters.launched += 1;
                }
                t
            })
            .collect();
        let mut whole = ExactTally::empty_like(&batches[0]);
        batches.iter().for_each(|t| whole.add(t));
        for cut in 1..batches.len() {
            let mut a = ExactTally::empty_like(&batches[0]);
            let mut b = ExactTally::empty_like(&batches[0]);
            batches[cut..].iter().for_each(|t| b.add(t));
            batches[..cut].iter().for_each(|t| a.add(t));
            b.merge(&a);
            assert_eq!(b.round(), whole.round(), "cut at {cut}");
        }
        let t = whole.round();
        assert_eq!(t.counters.launched, 1800);
        assert_eq!(t.counters.escaped, 1800);
        assert_eq!(t.rays.iter().sum::<u64>(), 1800);
        let [w, ..] = whole.sums();
        let rebuilt = ExactTally::from_parts(whole.counts().clone(), {
            let s = whole.sums();
            [0, 1, 2, 3, 4].map(|i| s[i].to_vec())
        })
        .unwrap();
        assert_eq!(rebuilt.round(), t);
        assert_eq!(w.len(), 24);
    }
}
