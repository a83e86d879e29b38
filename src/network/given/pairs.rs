//! Pairs of node ids (springs, cells' edges) grouped by their smaller end:
//! each node's larger ends, sorted, handed over node by node in id order.
//! The duplicate springs' check and the cells' unique edges read them.
//!
//! A sort of all the pairs would hold 8 to 24 bytes per pair beside them;
//! this holds a count per node (4 bytes) and the larger ends of one batch
//! of nodes at a time (4 bytes a pair, about a quarter of the pairs per
//! batch), at the price of one pass over the pairs per batch. Written by
//! hand: a counting sort by the smaller end, then a sort of each node's
//! few ends (no crate groups pairs this way within a memory budget).

/// At most this many pairs' larger ends in memory at once, unless one
/// node alone has more.
fn budget(count: usize) -> usize {
    (count / 4).max(1 << 20)
}

/// Group `count` pairs `(i, j)`, i <= j, both below `n`, by `i`: `pairs`
/// hands every pair to its argument (it is called once to count them and
/// once per batch, the same pairs each time), and `each(i, js)` is called
/// for every node `i` with pairs, in increasing `i`, with its `js` sorted
/// (repeats kept). None, and nothing called, when `n` or `count` does not
/// fit a u32 (the callers fall back to a sort of all the pairs then).
pub(super) fn by_smaller_end(
    n: usize,
    count: usize,
    pairs: impl Fn(&mut dyn FnMut(u32, u32)),
    mut each: impl FnMut(u32, &mut [u32]),
) -> Option<()> {
    if u32::try_from(n).is_err() || u32::try_from(count).is_err() {
        return None;
    }
    // deg[i]: the pairs of node i; in a batch, its fill cursor (then its
    // end in the batch's buffer)
    let mut deg = vec![0u32; n];
    pairs(&mut |i, _| deg[i as usize] += 1);
    let budget = budget(count);
    let mut buf: Vec<u32> = Vec::new();
    let mut lo = 0usize;
    while lo < n {
        let mut hi = lo;
        let mut total = 0usize;
        while hi < n && (hi == lo || total + deg[hi] as usize <= budget) {
            total += deg[hi] as usize;
            hi += 1;
        }
        // each node's start in the batch
        let mut at = 0u32;
        for d in &mut deg[lo..hi] {
            let k = *d;
            *d = at;
            at += k;
        }
        buf.clear();
        buf.resize(total, 0);
        let (lo32, hi32) = (lo as u32, hi as u32);
        pairs(&mut |i, j| {
            if (lo32..hi32).contains(&i) {
                let c = &mut deg[(i - lo32) as usize + lo];
                buf[*c as usize] = j;
                *c += 1;
            }
        });
        let mut start = 0usize;
        for v in lo..hi {
            let end = deg[v] as usize;
            if end > start {
                let js = &mut buf[start..end];
                js.sort_unstable();
                each(v as u32, js);
            }
            start = end;
        }
        lo = hi;
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_come_grouped_by_their_smaller_end_in_order_and_sorted() {
        let pairs: Vec<(u32, u32)> = vec![(3, 5), (0, 2), (3, 4), (0, 1), (3, 5), (1, 2)];
        let mut got = Vec::new();
        by_smaller_end(
            6,
            pairs.len(),
            |f| pairs.iter().for_each(|&(i, j)| f(i, j)),
            |i, js| got.push((i, js.to_vec())),
        )
        .unwrap();
        assert_eq!(got, vec![(0, vec![1, 2]), (1, vec![2]), (3, vec![4, 5, 5])]);
    }

    #[test]
    fn batches_give_the_same_groups_as_one_sort() {
        // more pairs than one batch holds
        let n = 5000u32;
        let count = 3 << 20;
        let pair = |k: u32| {
            let a = k.wrapping_mul(2654435761) % n;
            let b = k.wrapping_mul(40503).wrapping_add(7) % n;
            (a.min(b), a.max(b))
        };
        let mut want: Vec<(u32, u32)> = (0..count).map(pair).collect();
        want.sort_unstable();
        let mut got = Vec::with_capacity(count as usize);
        by_smaller_end(
            n as usize,
            count as usize,
            |f| {
                (0..count).for_each(|k| {
                    let (i, j) = pair(k);
                    f(i, j)
                })
            },
            |i, js| got.extend(js.iter().map(|&j| (i, j))),
        )
        .unwrap();
        assert_eq!(got, want);
    }
}
