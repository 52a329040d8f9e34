//! Which rank owns which box: a k-d tree over the volume's brick grid (a store's chunks, or
//! 32³ bricks), each node split into as many slabs as its level's radix-k factor, along its
//! longest axis, at brick faces, so that each slab's share of the weight (what the transfer
//! function shows there) matches its share of the ranks. Each level of the tree is one round
//! of compositing (`radix_k`), and its splits give that round's visibility order.

use glam::DVec3;

use crate::error::{Error, Result};

/// How the ranks composite: the factors of radix-k's rounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schedule {
    /// Rounds of pairs (N a power of two).
    BinarySwap,
    /// Rounds of groups of about `k` (IceT's radix-k; k = 8 is its usual choice).
    RadixK(usize),
    /// One round: every rank sends every other its piece.
    DirectSend,
}

impl Schedule {
    /// The group size of each round, from the tree's root down, for `ranks` ranks.
    pub fn factors(self, ranks: usize) -> Result<Vec<usize>> {
        if ranks == 0 {
            return Err(Error::Decomposition("no ranks".into()));
        }
        if ranks == 1 {
            return Ok(Vec::new());
        }
        Ok(match self {
            Schedule::DirectSend => vec![ranks],
            Schedule::BinarySwap => {
                if !ranks.is_power_of_two() {
                    return Err(Error::Decomposition(format!(
                        "binary swap needs a power of two of ranks, not {ranks}: use radix-k"
                    )));
                }
                vec![2; ranks.trailing_zeros() as usize]
            }
            Schedule::RadixK(k) => {
                // The prime factors, merged greedily while a product stays ≤ k.
                let k = k.max(2);
                let mut primes = Vec::new();
                let (mut n, mut p) = (ranks, 2);
                while n > 1 {
                    while n % p == 0 {
                        primes.push(p);
                        n /= p;
                    }
                    p += 1;
                }
                let mut factors: Vec<usize> = Vec::new();
                for p in primes {
                    match factors.last_mut() {
                        Some(f) if *f * p <= k => *f *= p,
                        _ => factors.push(p),
                    }
                }
                factors
            }
        })
    }
}

/// A weight per brick: how much rendering work the brick holds.
#[derive(Clone, Debug)]
pub struct BrickWeights {
    /// Brick edge in grid points.
    pub brick: [usize; 3],
    /// Bricks per axis.
    pub counts: [usize; 3],
    /// Weights, x fastest.
    pub weights: Vec<f64>,
}

impl BrickWeights {
    /// Equal weights over bricks of `brick` points in a `dims` grid.
    pub fn uniform(dims: [usize; 3], brick: [usize; 3]) -> BrickWeights {
        let counts = [0, 1, 2].map(|a| (dims[a] - 1).div_ceil(brick[a]).max(1));
        BrickWeights {
            brick,
            counts,
            weights: vec![1.0; counts.iter().product()],
        }
    }

    /// The weight of the bricks `[lo, hi)` (brick indices).
    fn sum(&self, lo: [usize; 3], hi: [usize; 3]) -> f64 {
        let mut total = 0.0;
        for k in lo[2]..hi[2] {
            for j in lo[1]..hi[1] {
                for i in lo[0]..hi[0] {
                    total += self.weights[i + self.counts[0] * (j + self.counts[1] * k)];
                }
            }
        }
        total
    }
}

/// A node of the tree: its box, and how it splits.
#[derive(Clone, Debug)]
struct Node {
    /// The box, `[lo, hi]` grid indices.
    bounds: [[usize; 3]; 2],
    /// The split axis (children are slabs along it, in increasing order).
    axis: usize,
    /// Child node indices, in increasing order along `axis`.
    children: Vec<usize>,
}

/// The boxes of the ranks and the tree they came from.
#[derive(Clone, Debug)]
pub struct Decomposition {
    factors: Vec<usize>,
    nodes: Vec<Node>,
    /// `leaves[rank]`: that rank's node.
    leaves: Vec<usize>,
}

impl Decomposition {
    /// Splits a `dims` grid for `factors` (radix-k's rounds, root first) by `weights`.
    pub fn new(
        dims: [usize; 3],
        factors: &[usize],
        weights: &BrickWeights,
    ) -> Result<Decomposition> {
        let mut d = Decomposition {
            factors: factors.to_vec(),
            nodes: Vec::new(),
            leaves: Vec::new(),
        };
        let root = [[0; 3], dims.map(|n| n - 1)];
        d.split(root, 0, weights)?;
        Ok(d)
    }

    /// Adds the node for `bounds` at tree level `level` and its subtree; returns its index.
    fn split(&mut self, bounds: [[usize; 3]; 2], level: usize, w: &BrickWeights) -> Result<usize> {
        let index = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            axis: 0,
            children: Vec::new(),
        });
        let Some(&k) = self.factors.get(level) else {
            self.leaves.push(index);
            return Ok(index);
        };
        // The longest axis (in grid points) that has room for k slabs.
        let extent = [0, 1, 2].map(|a| bounds[1][a] - bounds[0][a]);
        let mut axes = [0, 1, 2];
        axes.sort_by_key(|&a| std::cmp::Reverse(extent[a]));
        let axis = axes.into_iter().find(|&a| extent[a] >= k).ok_or_else(|| {
            Error::Decomposition(format!(
                "the box {:?}..{:?} is too small to split among {k} ranks",
                bounds[0], bounds[1]
            ))
        })?;
        let faces = slab_faces(bounds, axis, k, w);
        let mut children = Vec::with_capacity(k);
        for s in 0..k {
            let mut b = bounds;
            b[0][axis] = faces[s];
            b[1][axis] = faces[s + 1];
            children.push(self.split(b, level + 1, w)?);
        }
        self.nodes[index].axis = axis;
        self.nodes[index].children = children;
        Ok(index)
    }

    /// How many ranks the boxes are for.
    pub fn ranks(&self) -> usize {
        self.leaves.len()
    }

    /// Rank `rank`'s box, `[lo, hi]` grid indices.
    pub fn owned(&self, rank: usize) -> [[usize; 3]; 2] {
        self.nodes[self.leaves[rank]].bounds
    }

    /// The group sizes of the compositing rounds, root first.
    pub fn factors(&self) -> &[usize] {
        &self.factors
    }

    /// The front-to-back order of the slabs that the level-`level` node holding `rank` splits
    /// into, for an eye at `eye` (grid indices; an orthographic view's eye far behind its
    /// image plane): slab indices, nearest first. Slabs on opposite sides of the eye never
    /// lie on one ray, so ordering by distance from the eye's slab is a visibility order.
    pub fn visibility(&self, rank: usize, level: usize, eye: DVec3) -> Vec<usize> {
        // Walk down from the root along the rank's digits.
        let mut node = 0;
        let digits = self.digits(rank);
        for &d in &digits[..level] {
            node = self.nodes[node].children[d];
        }
        let n = &self.nodes[node];
        let a = n.axis;
        let distance = |child: usize| {
            let b = self.nodes[child].bounds;
            let (lo, hi) = (b[0][a] as f64, b[1][a] as f64);
            if eye[a] < lo {
                lo - eye[a]
            } else if eye[a] > hi {
                eye[a] - hi
            } else {
                0.0
            }
        };
        let mut order: Vec<usize> = (0..n.children.len()).collect();
        order.sort_by(|&i, &j| distance(n.children[i]).total_cmp(&distance(n.children[j])));
        order
    }

    /// `rank`'s digit at each level (its slab index there), root first: ranks number the
    /// leaves depth first, so rank = Σ digit·(product of the deeper factors).
    pub fn digits(&self, rank: usize) -> Vec<usize> {
        let mut digits = vec![0; self.factors.len()];
        let mut r = rank;
        for (level, &k) in self.factors.iter().enumerate().rev() {
            digits[level] = r % k;
            r /= k;
        }
        digits
    }
}

/// The k + 1 faces along `axis` that cut `bounds` into k slabs of balanced weight, at brick
/// faces where the slabs are at least a brick thick, at grid points otherwise.
fn slab_faces(bounds: [[usize; 3]; 2], axis: usize, k: usize, w: &BrickWeights) -> Vec<usize> {
    let (lo, hi) = (bounds[0][axis], bounds[1][axis]);
    let brick = w.brick[axis];
    // Candidate faces: brick faces inside the box, or every grid point if too few.
    let mut candidates: Vec<usize> = ((lo / brick + 1)..)
        .map(|b| b * brick)
        .take_while(|&f| f < hi)
        .collect();
    if candidates.len() < k - 1 {
        candidates = (lo + 1..hi).collect();
    }
    // Weight of the stretch of the box from lo to each candidate face: the bricks it covers,
    // a partly covered brick by the covered fraction.
    let brick_range = |a: usize, from: usize, to: usize| -> (usize, usize) {
        let (b0, b1) = (from / w.brick[a], to.div_ceil(w.brick[a]));
        (b0.min(w.counts[a] - 1), b1.clamp(b0 + 1, w.counts[a]))
    };
    let mut lo_b = [0; 3];
    let mut hi_b = [0; 3];
    for a in 0..3 {
        (lo_b[a], hi_b[a]) = brick_range(a, bounds[0][a], bounds[1][a]);
    }
    let weight_up_to = |face: usize| -> f64 {
        // Whole bricks below the face's brick, plus the fraction of that brick.
        let fb = face / brick;
        let l = lo_b;
        let mut h = hi_b;
        h[axis] = fb.max(lo_b[axis]).min(hi_b[axis]);
        let mut total = if h[axis] > l[axis] { w.sum(l, h) } else { 0.0 };
        if fb < hi_b[axis] && fb >= lo_b[axis] {
            let (mut l2, mut h2) = (lo_b, hi_b);
            l2[axis] = fb;
            h2[axis] = fb + 1;
            let start = (fb * brick).max(lo);
            let fraction = (face.saturating_sub(start)) as f64 / brick as f64;
            total += w.sum(l2, h2) * fraction;
        }
        total
    };
    let total = weight_up_to(hi).max(f64::MIN_POSITIVE);
    // Greedy: for each slab boundary, the candidate whose cumulative weight is nearest its
    // target share, keeping every slab at least one candidate step thick.
    let mut faces = vec![lo];
    let mut next = 0;
    for s in 1..k {
        let target = total * s as f64 / k as f64;
        let room = candidates.len() - (k - 1 - s); // leave one candidate per later face
        let mut best = next;
        let mut best_err = f64::INFINITY;
        for (c, &f) in candidates.iter().enumerate().take(room).skip(next) {
            let err = (weight_up_to(f) - target).abs();
            if err < best_err {
                (best, best_err) = (c, err);
            }
        }
        faces.push(candidates[best]);
        next = best + 1;
    }
    faces.push(hi);
    faces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_follow_the_schedule() {
        assert_eq!(Schedule::BinarySwap.factors(8).unwrap(), vec![2, 2, 2]);
        assert!(Schedule::BinarySwap.factors(6).is_err());
        assert_eq!(Schedule::DirectSend.factors(5).unwrap(), vec![5]);
        assert_eq!(Schedule::RadixK(4).factors(8).unwrap(), vec![4, 2]);
        assert_eq!(Schedule::RadixK(8).factors(12).unwrap(), vec![4, 3]);
        assert_eq!(Schedule::RadixK(8).factors(7).unwrap(), vec![7]);
        assert_eq!(Schedule::RadixK(8).factors(1).unwrap(), Vec::<usize>::new());
    }

    #[test]
    fn boxes_tile_the_grid_and_balance_the_weight() {
        let dims = [129, 65, 97];
        let mut w = BrickWeights::uniform(dims, [16; 3]);
        // All the weight in the low-x quarter: the split must crowd the ranks there.
        for k in 0..w.counts[2] {
            for j in 0..w.counts[1] {
                for i in 0..w.counts[0] {
                    w.weights[i + w.counts[0] * (j + w.counts[1] * k)] =
                        if i < 2 { 100.0 } else { 1.0 };
                }
            }
        }
        for (schedule, n) in [
            (Schedule::BinarySwap, 4),
            (Schedule::RadixK(8), 6),
            (Schedule::DirectSend, 3),
        ] {
            let factors = schedule.factors(n).unwrap();
            let d = Decomposition::new(dims, &factors, &w).unwrap();
            assert_eq!(d.ranks(), n);
            // The boxes' volumes (in cells) add up to the grid's, so they tile it.
            let cells: usize = (0..n)
                .map(|r| {
                    let b = d.owned(r);
                    (0..3).map(|a| b[1][a] - b[0][a]).product::<usize>()
                })
                .sum();
            assert_eq!(cells, (0..3).map(|a| dims[a] - 1).product::<usize>());
            // The first split is along x (longest) and puts its faces in the heavy quarter.
            let first = d.owned(0);
            assert!(first[1][0] <= 32, "{schedule:?}: rank 0 owns {first:?}");
        }
    }

    #[test]
    fn visibility_puts_the_eye_side_first() {
        let dims = [65, 33, 33];
        let d = Decomposition::new(dims, &[4], &BrickWeights::uniform(dims, [8; 3])).unwrap();
        assert_eq!(
            d.visibility(0, 0, DVec3::new(-10.0, 5.0, 5.0)),
            vec![0, 1, 2, 3]
        );
        assert_eq!(
            d.visibility(0, 0, DVec3::new(100.0, 5.0, 5.0)),
            vec![3, 2, 1, 0]
        );
        let inside = d.visibility(0, 0, DVec3::new(d.owned(1)[0][0] as f64 + 1.0, 5.0, 5.0));
        assert_eq!(inside[0], 1);
        assert_eq!(d.digits(3), vec![3]);
    }
}
