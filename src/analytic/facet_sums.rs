//! Exact projected-area sums over a facet list: P(ω) = Σᵢ wᵢ max(0, ω·nᵢ).
//!
//! With wᵢ = Aᵢ/A_macro (true facet area over macro area), P(ω) is the area of the
//! microsurface that faces ω, projected onto the plane normal to ω, per unit macro area; Smith's
//! integral for the facets' own distribution is 1 + Λ(ω) = P(ω)/cos θω
//! (see [`super::measured`]).
//!
//! The sum is exact, but it is evaluated through a bounding-cone tree so that it costs far
//! less than a loop over all facets. Every node stores Σ wᵢ nᵢ of its facets and a cone (unit
//! axis a, half-angle β) that contains their normals. If ω·a ≥ sin β, every normal in the cone
//! is within 90° of ω (angle(ω, n) ≤ angle(ω, a) + β ≤ 90°), so the node contributes
//! ω·Σ wᵢ nᵢ exactly; if ω·a ≤ −sin β it contributes 0; otherwise its children (or, at a leaf,
//! its facets) are visited. Only the nodes that straddle the great circle ω·n = 0 are opened.
//! The result equals the plain loop [`FacetSums::projected_area_brute`] up to the rounding of
//! a differently ordered sum (the tests hold it to 1e-12 relative).

use glam::DVec3;

/// Facets per leaf.
const LEAF: usize = 16;

#[derive(Debug, Clone)]
struct Node {
    axis: DVec3,
    /// sin β of the bounding cone; +∞ when β ≥ 90° (never classified, always opened).
    sin_half: f64,
    /// Σ wᵢ nᵢ over the node's facets.
    sum: DVec3,
    start: usize,
    end: usize,
    /// Children (0 = leaf; the root is node 0, so no child has index 0).
    left: usize,
    right: usize,
}

/// A facet list (unit normals, weights) with a bounding-cone tree for exact sums.
#[derive(Debug, Clone)]
pub struct FacetSums {
    normals: Vec<DVec3>,
    weights: Vec<f64>,
    nodes: Vec<Node>,
}

impl FacetSums {
    /// Builds the tree over `(unit normal, weight)` pairs (weights ≥ 0). O(N log N).
    pub fn new(mut facets: Vec<(DVec3, f64)>) -> Self {
        let mut nodes = Vec::with_capacity(2 * facets.len() / LEAF + 1);
        if !facets.is_empty() {
            build(&mut facets, 0, &mut nodes);
        }
        let (normals, weights) = facets.into_iter().unzip();
        Self {
            normals,
            weights,
            nodes,
        }
    }

    /// Number of facets.
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// True for an empty facet list, whose projected area is 0 in every direction.
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Σ wᵢ nᵢ.
    pub fn total(&self) -> DVec3 {
        self.nodes.first().map_or(DVec3::ZERO, |n| n.sum)
    }

    /// P(ω) = Σ wᵢ max(0, ω·nᵢ), exact, through the tree.
    pub fn projected_area(&self, w: DVec3) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        self.visit(0, w).max(0.0)
    }

    /// The same sum by a plain loop over every facet: the oracle for [`Self::projected_area`].
    pub fn projected_area_brute(&self, w: DVec3) -> f64 {
        self.normals
            .iter()
            .zip(&self.weights)
            .map(|(n, &wt)| wt * w.dot(*n).max(0.0))
            .sum()
    }

    fn visit(&self, i: usize, w: DVec3) -> f64 {
        let n = &self.nodes[i];
        let c = w.dot(n.axis);
        if c >= n.sin_half {
            return w.dot(n.sum);
        }
        if c <= -n.sin_half {
            return 0.0;
        }
        if n.left == 0 {
            return (n.start..n.end)
                .map(|j| self.weights[j] * w.dot(self.normals[j]).max(0.0))
                .sum();
        }
        self.visit(n.left, w) + self.visit(n.right, w)
    }
}

/// Builds the node for `facets` (which start at index `offset` of the full list) and its
/// subtree; returns its index.
fn build(facets: &mut [(DVec3, f64)], offset: usize, nodes: &mut Vec<Node>) -> usize {
    let sum: DVec3 = facets.iter().map(|(n, w)| *n * *w).sum();
    let mean: DVec3 = facets.iter().map(|(n, _)| *n).sum();
    // The cone axis: the mean normal (the weighted sum may vanish when weights are 0).
    let axis = if mean.length_squared() > 0.0 {
        mean.normalize()
    } else {
        DVec3::Z
    };
    let cos_half = facets
        .iter()
        .map(|(n, _)| axis.dot(*n))
        .fold(f64::INFINITY, f64::min)
        .min(1.0);
    // For a cone under 90°, sin β is the largest |a × n| (accurate for tiny cones, where
    // √(1 − cos²β) would round to 0); a few ulps of margin absorb the rounding of the test.
    let sin_half = if cos_half > 0.0 {
        facets
            .iter()
            .map(|(n, _)| axis.cross(*n).length())
            .fold(0.0, f64::max)
            + 4.0 * f64::EPSILON
    } else {
        f64::INFINITY
    };
    let idx = nodes.len();
    nodes.push(Node {
        axis,
        sin_half,
        sum,
        start: offset,
        end: offset + facets.len(),
        left: 0,
        right: 0,
    });
    if facets.len() > LEAF {
        // Split at the median of the normal component with the widest spread.
        let (lo, hi) = facets.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), (n, _)| (lo.min(*n), hi.max(*n)),
        );
        let ext = hi - lo;
        let k = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = facets.len() / 2;
        facets.select_nth_unstable_by(mid, |a, b| a.0[k].total_cmp(&b.0[k]));
        let (l, r) = facets.split_at_mut(mid);
        let left = build(l, offset, nodes);
        let right = build(r, offset + mid, nodes);
        nodes[idx].left = left;
        nodes[idx].right = right;
    }
    idx
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;

    /// A deterministic spread of normals: a cap of half-angle `cap` around +z.
    fn cap(n: usize, cap: f64) -> Vec<(DVec3, f64)> {
        let g = 1.324_717_957_244_746f64;
        (0..n)
            .map(|i| {
                let u = (0.5 + i as f64 / g).fract();
                let v = (0.5 + i as f64 / (g * g)).fract();
                let t = cap * u.sqrt();
                (
                    direction(t, std::f64::consts::TAU * v),
                    1.0 / n as f64 + 1e-3 * u,
                )
            })
            .collect()
    }

    #[test]
    fn tree_sum_equals_the_brute_force_sum() {
        for (n, c) in [(1usize, 0.3), (17, 1.0), (5000, 0.2), (20000, 1.5)] {
            let s = FacetSums::new(cap(n, c));
            assert_eq!(s.len(), n);
            for i in 0..400 {
                // Directions all over the sphere, many near the horizon.
                let t = std::f64::consts::PI * ((i as f64 * 0.618_033_988_749_895).fract());
                let w = direction(t, i as f64 * 2.399_963_229_728_653);
                let (a, b) = (s.projected_area(w), s.projected_area_brute(w));
                assert!(
                    (a - b).abs() <= 1e-12 * b.max(1e-300),
                    "n={n} i={i}: {a} vs {b}"
                );
            }
            // Straight up every normal faces ω: P = Σ w n_z = total().z.
            let z = s.projected_area(DVec3::Z);
            assert!((z - s.total().z).abs() < 1e-12 * z);
        }
    }
}
