//! Nodes whose spring ends look alike share one list of them. A lattice's
//! interior nodes all see the same neighbours at the same index offsets,
//! with the same springs and the same free components: a node is then its
//! pattern's number, and a product streams 4 bytes a node instead of 8 a
//! spring end (the 144 of an s18 node). The ends are relative to the node
//! (`Patterned` in the operator's docs), so the pattern is all a kernel
//! reads. A network with more distinct patterns than the cap (a random
//! network: every node its own) keeps its lists.

use std::hash::Hash;

use rayon::prelude::*;
use rustc_hash::FxHashMap;

use crate::solve::csr::chunk_ranges;

/// The distinct lists of ends of a network's nodes.
pub struct Patterns<E> {
    /// Per node its pattern.
    of: Vec<u32>,
    /// Pattern p's ends are `ends[ptr[p]..ptr[p + 1]]`.
    ptr: Vec<u32>,
    ends: Vec<E>,
}

/// Nodes a task finds the patterns of (its patterns are merged in order).
const NODES: usize = 1 << 16;

/// Most patterns kept: the few hundred of a lattice with its supports fit in
/// the core's cache; past this many, or past a quarter of the nodes (a
/// pattern's end takes 16 bytes where a listed one takes 8), the lists are
/// as cheap.
const CAP: usize = 1 << 12;

impl<E: Copy + Eq + Hash + Send + Sync> Patterns<E> {
    /// The patterns of `n` nodes, node v's ends written into the list by
    /// `ends(v, list)`: None past `CAP` or n / 4 distinct ones. Found chunk by chunk
    /// in parallel and numbered in chunk order, so the numbers do not depend
    /// on the thread count.
    pub fn find(n: usize, ends: impl Fn(usize, &mut Vec<E>) + Sync) -> Option<Self> {
        let cap = CAP.min(n / 4);
        type Local<E> = Option<(Vec<u32>, Vec<Vec<E>>)>;
        let locals: Vec<Local<E>> = chunk_ranges(n, NODES)
            .into_par_iter()
            .map(|nodes| {
                let mut seen: FxHashMap<Vec<E>, u32> = FxHashMap::default();
                let mut found = Vec::new();
                let mut of = Vec::with_capacity(nodes.len());
                let mut list = Vec::new();
                for v in nodes {
                    list.clear();
                    ends(v, &mut list);
                    let id = match seen.get(list.as_slice()) {
                        Some(&id) => id,
                        None => {
                            if found.len() == cap {
                                return None;
                            }
                            seen.insert(list.clone(), found.len() as u32);
                            found.push(list.clone());
                            found.len() as u32 - 1
                        }
                    };
                    of.push(id);
                }
                Some((of, found))
            })
            .collect();
        let mut global: FxHashMap<&[E], u32> = FxHashMap::default();
        let mut ptr = vec![0u32];
        let mut all = Vec::new();
        let mut remaps = Vec::with_capacity(locals.len());
        for local in &locals {
            let (_, found) = local.as_ref()?;
            let mut remap = Vec::with_capacity(found.len());
            for list in found {
                let id = *global.entry(list.as_slice()).or_insert_with(|| {
                    all.extend_from_slice(list);
                    ptr.push(all.len() as u32);
                    ptr.len() as u32 - 2
                });
                remap.push(id);
            }
            if ptr.len() - 1 > cap {
                return None;
            }
            remaps.push(remap);
        }
        drop(global);
        let of = locals
            .into_par_iter()
            .zip(remaps)
            .flat_map_iter(|(local, remap)| {
                let (of, _) = local.expect("checked above");
                of.into_iter().map(move |p| remap[p as usize])
            })
            .collect();
        Some(Patterns { of, ptr, ends: all })
    }

    /// One pattern per node, in node order: the lists themselves, relative.
    pub fn each(n: usize, ends: impl Fn(usize, &mut Vec<E>)) -> Self {
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0u32);
        let mut all = Vec::new();
        for v in 0..n {
            ends(v, &mut all);
            ptr.push(u32::try_from(all.len()).expect("spring ends fit in u32"));
        }
        Patterns {
            of: (0..n as u32).collect(),
            ptr,
            ends: all,
        }
    }

    /// Node v's ends.
    #[inline(always)]
    pub fn of(&self, v: usize) -> &[E] {
        let p = self.of[v] as usize;
        &self.ends[self.ptr[p] as usize..self.ptr[p + 1] as usize]
    }

    /// Node v's pattern.
    #[inline(always)]
    pub fn id(&self, v: usize) -> u32 {
        self.of[v]
    }

    /// Pattern p's ends.
    #[inline(always)]
    pub fn ends(&self, p: u32) -> &[E] {
        &self.ends[self.ptr[p as usize] as usize..self.ptr[p as usize + 1] as usize]
    }

    /// Whether nodes v..v + L share a pattern.
    #[inline(always)]
    pub fn shared<const L: usize>(&self, v: usize) -> bool {
        let p = self.of[v];
        self.of[v + 1..v + L].iter().all(|&q| q == p)
    }

    /// Distinct patterns.
    pub fn count(&self) -> usize {
        self.ptr.len() - 1
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        (self.of.len() + self.ptr.len()) * 4 + self.ends.len() * std::mem::size_of::<E>()
    }
}
