//! Parallel passes over struct-of-arrays storage, a foundation every folder
//! may use: the chunk size of a pass, and the permutations that re-sort
//! storage into cell order.

use rayon::prelude::*;

/// Particles per parallel task of a pass over storage: each task runs a plain
/// loop, which costs less per particle than rayon's zipped per-item
/// iterators (the end-positions stage took half the time this way).
pub const PASS_CHUNK: usize = 1024;

/// Visits `len` slots in batches of four, for the four-lane arithmetic of
/// the passes: `f(first, count, slots)` with the batch's first slot, how
/// many of its four are real and the four slots to read (a batch short of
/// four repeats its last slot, whose results are then dropped).
#[inline(always)]
pub fn for_each_four(len: usize, mut f: impl FnMut(usize, usize, [usize; 4])) {
    for first in (0..len).step_by(4) {
        let count = (len - first).min(4);
        f(first, count, [0, 1, 2, 3].map(|j| first + j.min(count - 1)));
    }
}

/// `v` rearranged so that slot k holds what was at `order[k]`, through
/// `scratch` (which is left holding the old contents).
pub fn gather<T: Copy + Send + Sync + Default>(
    v: &mut Vec<T>,
    order: &[u32],
    scratch: &mut Vec<T>,
) {
    scratch.resize(order.len(), T::default());
    let from = &v[..];
    scratch
        .par_chunks_mut(PASS_CHUNK)
        .zip(order.par_chunks(PASS_CHUNK))
        .for_each(|(out, order)| {
            for (o, &i) in out.iter_mut().zip(order) {
                *o = from[i as usize];
            }
        });
    std::mem::swap(v, scratch);
}

/// As `gather` for a full permutation `order`, in place by following its
/// cycles: no second copy of `v`, for the largest arrays of a step.
pub fn permute_in_place<T: Copy>(v: &mut [T], order: &[u32]) {
    debug_assert_eq!(v.len(), order.len());
    let mut done = vec![false; v.len()];
    for start in 0..v.len() {
        if done[start] {
            continue;
        }
        let first = v[start];
        let mut k = start;
        loop {
            done[k] = true;
            let from = order[k] as usize;
            if from == start {
                v[k] = first;
                break;
            }
            v[k] = v[from];
            k = from;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_in_place_is_the_gather() {
        use rand::seq::SliceRandom;
        let mut rng = crate::rng::stream(3, crate::rng::Purpose::Placement, 0, 0);
        let mut order: Vec<u32> = (0..1000).collect();
        order.shuffle(&mut rng);
        let v: Vec<f64> = (0..1000).map(|i| i as f64 * 0.5).collect();
        let mut w = v.clone();
        permute_in_place(&mut w, &order);
        let mut g = v.clone();
        gather(&mut g, &order, &mut Vec::new());
        assert_eq!(w, g);
    }
}
