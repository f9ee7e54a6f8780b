//! Sums of a pair kernel over every unordered pair of a population, on its
//! size classes: O(classes^2) where the direct sum is O(N^2). A population
//! of few distinct diameters (one or two classes, an initial-state file of
//! a few sizes) is summed exactly; a continuous one (a lognormal) on
//! `LOG_BINS` logarithmic bins, each at its members' mean diameter.

/// Bins of a continuous population: the kernels vary slowly with the
/// diameter, so a bin of 1/64 of a decade of a lognormal's range moves a
/// sum by well under 0.1 %.
const LOG_BINS: usize = 256;
/// Populations with at most this many distinct diameters are summed exactly.
const EXACT_CLASSES: usize = 256;

/// Diameters (m) and how many particles have them.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeClasses {
    pub diameter_m: Vec<f64>,
    pub count: Vec<f64>,
}

impl SizeClasses {
    pub fn of(diameters: &[f64]) -> SizeClasses {
        let mut sorted: Vec<f64> = diameters.iter().copied().filter(|d| *d > 0.0).collect();
        sorted.sort_by(f64::total_cmp);
        let mut distinct: Vec<(f64, f64)> = Vec::new();
        for &d in &sorted {
            match distinct.last_mut() {
                Some((last, n)) if *last == d => *n += 1.0,
                _ => {
                    if distinct.len() == EXACT_CLASSES {
                        return Self::binned(&sorted);
                    }
                    distinct.push((d, 1.0));
                }
            }
        }
        SizeClasses {
            diameter_m: distinct.iter().map(|c| c.0).collect(),
            count: distinct.iter().map(|c| c.1).collect(),
        }
    }

    fn binned(sorted: &[f64]) -> SizeClasses {
        let (lo, hi) = (sorted[0].ln(), sorted[sorted.len() - 1].ln());
        let width = (hi - lo) / LOG_BINS as f64;
        let mut sum = vec![0.0; LOG_BINS];
        let mut count = vec![0.0; LOG_BINS];
        for &d in sorted {
            let k = (((d.ln() - lo) / width) as usize).min(LOG_BINS - 1);
            sum[k] += d;
            count[k] += 1.0;
        }
        let keep: Vec<usize> = (0..LOG_BINS).filter(|&k| count[k] > 0.0).collect();
        SizeClasses {
            diameter_m: keep.iter().map(|&k| sum[k] / count[k]).collect(),
            count: keep.iter().map(|&k| count[k]).collect(),
        }
    }

    /// sum over unordered pairs i != j of `kernel(d_i, d_j)`.
    pub fn pair_sum(&self, kernel: impl Fn(f64, f64) -> f64) -> f64 {
        let (d, n) = (&self.diameter_m, &self.count);
        let mut total = 0.0;
        for a in 0..d.len() {
            total += 0.5 * n[a] * (n[a] - 1.0) * kernel(d[a], d[a]);
            for b in a + 1..d.len() {
                total += n[a] * n[b] * kernel(d[a], d[b]);
            }
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(d: &[f64], k: impl Fn(f64, f64) -> f64) -> f64 {
        let mut s = 0.0;
        for i in 0..d.len() {
            for j in i + 1..d.len() {
                s += k(d[i], d[j]);
            }
        }
        s
    }

    #[test]
    fn few_sizes_are_summed_exactly() {
        let d: Vec<f64> = [4e-6, 8e-6, 4e-6, 5e-6, 8e-6, 8e-6].to_vec();
        let k = |a: f64, b: f64| (a - b).abs() * (a + b) * (a + b);
        let c = SizeClasses::of(&d);
        assert_eq!(c.diameter_m, vec![4e-6, 5e-6, 8e-6]);
        assert!((c.pair_sum(k) / direct(&d, k) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_continuous_population_is_summed_on_bins_to_a_tenth_of_a_percent() {
        // 3000 sizes spread over 2-9 um.
        let d: Vec<f64> = (0..3000)
            .map(|i| 2e-6 * (4.5f64).powf(((i * 7919) % 3000) as f64 / 3000.0))
            .collect();
        let c = SizeClasses::of(&d);
        assert!(c.diameter_m.len() <= LOG_BINS);
        for k in [
            |a: f64, b: f64| (a + b) * (a + b) * (a * a - b * b).abs(),
            |a: f64, b: f64| (a + b) * (1.0 / a + 1.0 / b),
        ] {
            assert!((c.pair_sum(k) / direct(&d, k) - 1.0).abs() < 1e-3);
        }
    }
}
