//! Walker's alias method (Vose's construction): O(1) sampling from a discrete distribution.

/// An alias table over `n` outcomes.
#[derive(Debug, Clone)]
pub struct Alias {
    prob: Vec<f64>,
    alias: Vec<u32>,
}

impl Alias {
    /// Builds the table for non-negative `weights` (not all zero). Deterministic.
    pub fn new(weights: &[f64]) -> Self {
        let n = weights.len();
        assert!(
            n > 0 && n <= u32::MAX as usize,
            "alias table needs 1..=u32::MAX outcomes"
        );
        let total: f64 = weights.iter().sum();
        assert!(
            total > 0.0 && total.is_finite(),
            "alias table needs a positive finite total"
        );
        let mut prob: Vec<f64> = weights.iter().map(|w| w * n as f64 / total).collect();
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let (mut small, mut large): (Vec<u32>, Vec<u32>) = (Vec::new(), Vec::new());
        for (i, &p) in prob.iter().enumerate() {
            if p < 1.0 {
                small.push(i as u32)
            } else {
                large.push(i as u32)
            }
        }
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            alias[s as usize] = l;
            prob[l as usize] -= 1.0 - prob[s as usize];
            if prob[l as usize] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // Leftovers are 1 up to rounding.
        for i in small.into_iter().chain(large) {
            prob[i as usize] = 1.0;
        }
        Self { prob, alias }
    }

    /// The outcome for two independent uniforms in [0, 1).
    #[inline]
    pub fn sample(&self, u1: f64, u2: f64) -> usize {
        let n = self.prob.len();
        let i = ((u1 * n as f64) as usize).min(n - 1);
        if u2 < self.prob[i] {
            i
        } else {
            self.alias[i] as usize
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alias_reproduces_the_distribution_exactly_on_a_grid() {
        // Over a fine grid of (u1, u2) the sampled frequencies equal the weights up to the
        // grid resolution: the table is a partition of the unit square.
        let w = [0.1, 0.0, 3.0, 1.5, 0.4];
        let a = Alias::new(&w);
        let total: f64 = w.iter().sum();
        let m = 2000;
        let mut count = [0usize; 5];
        for i in 0..m {
            for j in 0..m {
                count[a.sample((i as f64 + 0.5) / m as f64, (j as f64 + 0.5) / m as f64)] += 1;
            }
        }
        for k in 0..5 {
            let f = count[k] as f64 / (m * m) as f64;
            assert!((f - w[k] / total).abs() < 2e-3, "outcome {k}: {f}");
        }
        assert_eq!(count[1], 0);
    }
}
