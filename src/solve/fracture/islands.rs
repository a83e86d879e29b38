//! Has removing a spring cut a piece loose? A bidirectional search from the two
//! ends of the removed spring over the intact springs, one node at a time from
//! each side: it stops when the searches meet (still connected), when both
//! sides have reached an anchored node (both pieces held), or when one side runs
//! out without an anchor (that side is an island). The cost is that of the
//! smaller side, not of the network, so checking after every break stays cheap.

use std::collections::VecDeque;

/// Searches over a fixed adjacency with a per-node visit stamp (no clearing
/// between searches).
pub struct IslandFinder {
    off: Vec<u32>,
    /// (neighbour, spring) per node, from `Network::adjacency`.
    adj: Vec<(u32, u32)>,
    /// Per node: stamp of the last search that reached it, and from which side.
    seen: Vec<u32>,
    side: Vec<u8>,
    stamp: u32,
}

struct Side {
    queue: VecDeque<u32>,
    visited: Vec<u32>,
    anchored: bool,
}

impl Side {
    fn new(start: u32) -> Self {
        Side {
            queue: VecDeque::from([start]),
            visited: vec![start],
            anchored: false,
        }
    }
}

impl IslandFinder {
    pub fn new(off: Vec<u32>, adj: Vec<(u32, u32)>) -> Self {
        let n = off.len() - 1;
        IslandFinder {
            off,
            adj,
            seen: vec![0; n],
            side: vec![0; n],
            stamp: 0,
        }
    }

    /// The (neighbour, spring) pairs of node v, intact or not.
    pub fn springs_of(&self, v: usize) -> &[(u32, u32)] {
        &self.adj[self.off[v] as usize..self.off[v + 1] as usize]
    }

    /// After the spring between `a` and `b` was removed: the nodes of the piece
    /// that lost its last anchor, if one did. `intact(s)` tells whether spring s
    /// still holds; `anchored(v)` whether node v is held by the boundary
    /// conditions. Pieces already unanchored before (both sides free) are
    /// reported as the smaller side.
    pub fn cut_off(
        &mut self,
        a: u32,
        b: u32,
        intact: &dyn Fn(usize) -> bool,
        anchored: &dyn Fn(usize) -> bool,
    ) -> Option<Vec<u32>> {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.seen.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
        let mut sides = [Side::new(a), Side::new(b)];
        for (k, side) in sides.iter_mut().enumerate() {
            let v = side.visited[0] as usize;
            self.seen[v] = self.stamp;
            self.side[v] = k as u8;
            side.anchored = anchored(v);
        }
        loop {
            if sides[0].anchored && sides[1].anchored {
                return None;
            }
            for k in 0..2 {
                let Some(v) = sides[k].queue.pop_front() else {
                    // side k is a closed piece
                    if !sides[k].anchored {
                        return Some(std::mem::take(&mut sides[k].visited));
                    }
                    // anchored: only the other side can still be an island;
                    // search it alone until an anchor or its end
                    let o = 1 - k;
                    while !sides[o].anchored {
                        let Some(w) = sides[o].queue.pop_front() else {
                            return Some(std::mem::take(&mut sides[o].visited));
                        };
                        if self.expand(w, o, &mut sides, intact, anchored) {
                            return None;
                        }
                    }
                    return None;
                };
                if self.expand(v, k, &mut sides, intact, anchored) {
                    return None;
                }
            }
        }
    }

    /// Visit the neighbours of v for side k; true when the sides met.
    fn expand(
        &mut self,
        v: u32,
        k: usize,
        sides: &mut [Side; 2],
        intact: &dyn Fn(usize) -> bool,
        anchored: &dyn Fn(usize) -> bool,
    ) -> bool {
        let (lo, hi) = (
            self.off[v as usize] as usize,
            self.off[v as usize + 1] as usize,
        );
        for e in lo..hi {
            let (w, s) = self.adj[e];
            if !intact(s as usize) {
                continue;
            }
            let wi = w as usize;
            if self.seen[wi] == self.stamp {
                if self.side[wi] as usize != k {
                    return true;
                }
                continue;
            }
            self.seen[wi] = self.stamp;
            self.side[wi] = k as u8;
            sides[k].queue.push_back(w);
            sides[k].visited.push(w);
            if anchored(wi) {
                sides[k].anchored = true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain 0-1-2-3-4 (springs 0..4) anchored at node 0.
    fn chain() -> IslandFinder {
        let edges = [(0u32, 1u32), (1, 2), (2, 3), (3, 4)];
        let n = 5;
        let mut off = vec![0u32; n + 1];
        for &(i, j) in &edges {
            off[i as usize + 1] += 1;
            off[j as usize + 1] += 1;
        }
        for v in 0..n {
            off[v + 1] += off[v];
        }
        let mut fill = off.clone();
        let mut adj = vec![(0, 0); off[n] as usize];
        for (s, &(i, j)) in edges.iter().enumerate() {
            adj[fill[i as usize] as usize] = (j, s as u32);
            fill[i as usize] += 1;
            adj[fill[j as usize] as usize] = (i, s as u32);
            fill[j as usize] += 1;
        }
        IslandFinder::new(off, adj)
    }

    #[test]
    fn cutting_a_chain_frees_its_tail() {
        let mut f = chain();
        let mut tail = f
            .cut_off(2, 3, &|s| s != 2, &|v| v == 0)
            .expect("nodes 3 and 4 lose their anchor");
        tail.sort();
        assert_eq!(tail, vec![3, 4]);
        // anchored at both ends: no island
        assert_eq!(f.cut_off(2, 3, &|s| s != 2, &|v| v == 0 || v == 4), None);
        // cutting nearer the anchor frees more
        assert_eq!(
            f.cut_off(1, 2, &|s| s != 1, &|v| v == 0),
            Some(vec![2, 3, 4])
        );
    }
}
