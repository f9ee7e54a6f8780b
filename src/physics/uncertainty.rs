//! Confidence intervals for what a run counts (docs/model.md section 7):
//! the exact (Garwood) Poisson interval of a count, the Wilson interval of a
//! proportion such as f_a/f_c, and the test and widening for counts of
//! several runs that scatter more than Poisson counts do. Pure functions.

/// Two-sided 95 %: the standard normal quantile 0.975.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The exact two-sided 95 % interval [low, high] of the mean of a Poisson
/// count `n` (Garwood 1936): low solves P(X >= n; low) = 0.025 (0 for n = 0),
/// high solves P(X <= n; high) = 0.025.
pub fn poisson_ci95(n: u64) -> [f64; 2] {
    let nf = n as f64;
    let low = if n == 0 {
        0.0
    } else {
        // P(X >= n; mu) = P(n, mu), the regularized lower incomplete gamma.
        solve_increasing(|mu| gamma_p(nf, mu), 0.025, 0.0, nf)
    };
    // P(X <= n; mu) = Q(n + 1, mu) = 1 - P(n + 1, mu), falling in mu.
    let high_bound = nf + 10.0 * (nf + 1.0).sqrt() + 10.0;
    let high = solve_increasing(|mu| gamma_p(nf + 1.0, mu), 0.975, nf, high_bound);
    [low, high]
}

/// The 95 % Wilson score interval of a proportion k / n (n > 0); None when
/// there is nothing to divide by.
pub fn wilson_ci95(k: u64, n: u64) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some([(centre - half).max(0.0), (centre + half).min(1.0)])
}

/// The two-sided 95 % quantile of Student's t with `dof` degrees of freedom.
pub fn t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::NAN,
        d if d <= 30 => T[d - 1],
        _ => 1.96,
    }
}

/// Pearson's dispersion of the counts of several runs about their pooled
/// rate: sum (c - rate E)^2 / (rate E) / (n - 1), E each run's exposure and
/// rate the total count over the total exposure. Its expectation is 1 for
/// Poisson counts; runs whose true rates differ (the field realisations of
/// `correlated`) give more. None for fewer than two runs or no count.
pub fn dispersion(counts: &[u64], exposures: &[f64]) -> Option<f64> {
    let n = counts.len();
    let total: u64 = counts.iter().sum();
    let exposure: f64 = exposures.iter().sum();
    if n < 2 || total == 0 || exposure.is_nan() || exposure <= 0.0 {
        return None;
    }
    let rate = total as f64 / exposure;
    let chi2: f64 = counts
        .iter()
        .zip(exposures)
        .map(|(&c, &e)| (c as f64 - rate * e).powi(2) / (rate * e))
        .sum();
    Some(chi2 / (n - 1) as f64)
}

/// Whether a dispersion `phi` of `n` runs rejects Poisson counts at 5 %:
/// (n - 1) phi above the 0.95 quantile of chi-square with n - 1 degrees of
/// freedom.
pub fn overdispersed(phi: f64, n: usize) -> bool {
    if n < 2 || !phi.is_finite() {
        return false;
    }
    let dof = (n - 1) as f64;
    // P(chi2_dof <= x) = P(dof/2, x/2), the regularized lower incomplete gamma.
    gamma_p(0.5 * dof, 0.5 * dof * phi) > 0.95
}

/// The 95 % interval of a rate pooled over `n` runs with dispersion `phi`,
/// from the exact Poisson one of the total, [lo, hi] about `rate`: kept where
/// the runs are consistent with Poisson counts, else (quasi-Poisson) each
/// side scaled by phi^1/2 t_{n-1} / z, the scatter the runs show with
/// Student's t for a spread estimated from n runs (low end at least 0).
pub fn widened_ci95(rate: f64, ci: [f64; 2], phi: Option<f64>, n: usize) -> [f64; 2] {
    match phi {
        Some(phi) if overdispersed(phi, n) => {
            let f = phi.sqrt() * t95(n - 1) / Z95;
            [
                (rate - f * (rate - ci[0])).max(0.0),
                rate + f * (ci[1] - rate),
            ]
        }
        _ => ci,
    }
}

/// A run or sweep point with fewer collisions than this is warned about: its
/// f_c is known to no better than about +-40 % (95 %).
pub const FEW_COLLISIONS: u64 = 30;

/// The relative precision the warnings point to: a 95 % half-width of 10 %.
pub const ADVISED_RELATIVE_CI: f64 = 0.1;

/// The fewest events whose exact 95 % interval has a relative half-width of
/// at most `rel` (0 < rel < 1): a little above (Z95 / rel)^2, where the normal
/// approximation puts it (384.1 for 10 %), because the exact interval is
/// slightly wider.
pub fn count_for_relative_ci(rel: f64) -> u64 {
    let mut n = ((Z95 / rel).powi(2).floor() as u64).max(1);
    while relative_half_width(n) > rel {
        n += 1;
    }
    n
}

/// The 95 % interval's half-width relative to the count, (high - low) / 2n;
/// infinite for a count of 0 (nothing to be relative to).
pub fn relative_half_width(n: u64) -> f64 {
    if n == 0 {
        return f64::INFINITY;
    }
    let [lo, hi] = poisson_ci95(n);
    (hi - lo) / (2.0 * n as f64)
}

/// The warning for `collisions` counted over `runs` runs (1 for a single
/// run), or None when there are at least [`FEW_COLLISIONS`]: how precise f_c
/// is, and how many more seeds (or how much longer runs) would bring its
/// interval to +-10 % (395 collisions), on the rate seen (on the interval's upper end when
/// none was seen, so the advice is a lower bound then).
pub fn few_collisions_warning(collisions: u64, runs: usize) -> Option<String> {
    if collisions >= FEW_COLLISIONS || runs == 0 {
        return None;
    }
    let need = count_for_relative_ci(ADVISED_RELATIVE_CI);
    let runs_f = runs as f64;
    let in_runs = if runs == 1 {
        "in the run".to_string()
    } else {
        format!("over {runs} runs")
    };
    let [lo, hi] = poisson_ci95(collisions);
    let (seen, about, what) = if collisions == 0 {
        (hi, "at least about", format!(
            "no collision {in_runs}: f_a/f_c is undefined and f_c only bounded (95 %: below {:.3} collisions per run)",
            hi / runs_f
        ))
    } else {
        let n = collisions as f64;
        (
            n,
            "about",
            format!(
                "only {collisions} collision{} {in_runs}: f_c is known to -{:.0} %/+{:.0} % (95 %)",
                if collisions == 1 { "" } else { "s" },
                100.0 * (n - lo) / n,
                100.0 * (hi - n) / n
            ),
        )
    };
    let more_seeds = ((need as f64 * runs_f / seen).ceil() - runs_f).max(1.0);
    let longer = need as f64 / seen;
    Some(format!(
        "{what}; {about} {more_seeds:.0} more seed{} (or {} {about} {longer:.1} times longer) would reach +-{:.0} % ({need} collisions)",
        if more_seeds == 1.0 { "" } else { "s" },
        if runs == 1 { "a run" } else { "runs" },
        100.0 * ADVISED_RELATIVE_CI
    ))
}

/// The x in [lo, hi] where the increasing function f reaches `target`, by
/// bisection to the last bits.
fn solve_increasing(f: impl Fn(f64) -> f64, target: f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// ln Gamma(x) for x > 0 (Lanczos, g = 7, nine terms: about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized lower incomplete gamma P(a, x), a > 0, x >= 0: the
/// series below x = a + 1, the continued fraction (modified Lentz) above.
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let front = (a * x.ln() - x - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..100_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * front).min(1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - front * h).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garwood_intervals_match_published_tables() {
        // Exact 95 % limits from the chi-square relation low = chi2(0.025, 2n)/2,
        // high = chi2(0.975, 2n + 2)/2 (values from SciPy's chi2.ppf).
        let table = [
            (0, 0.0, 3.688_879),
            (1, 0.025_318, 5.571_643),
            (5, 1.623_486, 11.668_332),
            (10, 4.795_389, 18.390_356),
            (100, 81.363_991, 121.626_794),
        ];
        for (n, lo, hi) in table {
            let [l, h] = poisson_ci95(n);
            assert!(
                (l - lo).abs() < 2e-6 * (1.0 + lo),
                "n {n}: low {l} against {lo}"
            );
            assert!((h - hi).abs() < 2e-6 * hi, "n {n}: high {h} against {hi}");
        }
        // Large counts approach n +- 1.96 sqrt(n).
        let [l, h] = poisson_ci95(1_000_000);
        assert!((l - (1e6 - Z95 * 1e3)).abs() < 2.0, "{l}");
        assert!((h - (1e6 + Z95 * 1e3)).abs() < 3.0, "{h}");
    }

    #[test]
    fn few_collisions_advice() {
        // The normal approximation says (1.96 / 0.1)^2 = 384.1; the exact
        // interval reaches +-10 % at 395.
        // (SciPy: smallest n with chi2 limits' half-width <= 10 %, 20 %, 3 % of n.)
        assert_eq!(count_for_relative_ci(0.1), 395);
        assert_eq!(count_for_relative_ci(0.2), 102);
        assert_eq!(count_for_relative_ci(0.03), 4302);
        assert!(relative_half_width(395) <= 0.1 && relative_half_width(394) > 0.1);
        assert!(relative_half_width(0).is_infinite());
        assert_eq!(few_collisions_warning(30, 1), None);
        // 5 collisions in 1 run: 395 / 5 = 79 times longer, 78 more seeds.
        let w = few_collisions_warning(5, 1).unwrap();
        assert!(w.contains("only 5 collisions in the run"), "{w}");
        assert!(
            w.contains("about 78 more seeds") && w.contains("a run about 79.0 times longer"),
            "{w}"
        );
        // 6 over 4 runs (1.5 a run): 395 / 1.5 = 263.3 -> 264 runs, 260 more.
        let w = few_collisions_warning(6, 4).unwrap();
        assert!(
            w.contains("over 4 runs") && w.contains("about 260 more seeds"),
            "{w}"
        );
        assert!(w.contains("65.8 times longer"), "{w}");
        // None in 2 runs: at most 3.689 in all, so at least 395 / 3.689 = 107.1 times.
        let w = few_collisions_warning(0, 2).unwrap();
        assert!(
            w.contains("no collision over 2 runs") && w.contains("f_a/f_c is undefined"),
            "{w}"
        );
        assert!(
            w.contains("at least about 213 more seeds") && w.contains("107.1 times"),
            "{w}"
        );
    }

    #[test]
    fn wilson_interval() {
        assert_eq!(wilson_ci95(0, 0), None);
        // 1 of 1: [0.2065, 1]; 0 of 10: [0, 0.2775]; 50 of 100: 0.5 +- 0.0963.
        let [l, h] = wilson_ci95(1, 1).unwrap();
        assert!((l - 0.206_549).abs() < 1e-5 && h == 1.0, "{l} {h}");
        let [l, h] = wilson_ci95(0, 10).unwrap();
        assert!(l == 0.0 && (h - 0.277_533).abs() < 1e-5, "{h}");
        let [l, h] = wilson_ci95(50, 100).unwrap();
        assert!(
            (l - 0.403_831).abs() < 1e-5 && (h - 0.596_169).abs() < 1e-5,
            "{l} {h}"
        );
    }

    #[test]
    fn dispersion_tells_poisson_runs_from_scattered_ones() {
        // Equal counts: no scatter at all; Poisson-like counts are kept; the
        // 0.9 s correlated baseline's six seeds (8556-10111 collisions,
        // validation/time-to-answer) reject Poisson far beyond 5 %.
        assert_eq!(dispersion(&[100, 100], &[1.0, 1.0]), Some(0.0));
        assert_eq!(dispersion(&[5], &[1.0]), None);
        assert_eq!(dispersion(&[0, 0], &[1.0, 1.0]), None);
        // Exposures count: 10 in 1 and 20 in 2 are the same rate.
        assert_eq!(dispersion(&[10, 20], &[1.0, 2.0]), Some(0.0));
        let phi = dispersion(&[90, 110, 95, 105], &[1.0; 4]).unwrap();
        assert!((phi - 250.0 / 300.0).abs() < 1e-12, "{phi}");
        assert!(!overdispersed(phi, 4));
        let seeds = [9771, 8556, 9420, 10111, 9335, 8850];
        let phi = dispersion(&seeds, &[1.0; 6]).unwrap();
        assert!(phi > 25.0 && overdispersed(phi, 6), "{phi}");
        // The chi-square quantiles (SciPy chi2.ppf(0.95, dof) / dof): 3.841
        // for 1 degree of freedom, 1.8307 for 10.
        assert!(overdispersed(3.85, 2) && !overdispersed(3.83, 2));
        assert!(overdispersed(1.832, 11) && !overdispersed(1.829, 11));
        // Widening: Poisson kept; scattered runs widened by phi^1/2 t / z.
        let ci = [90.0, 110.0];
        assert_eq!(widened_ci95(100.0, ci, Some(1.0), 5), ci);
        assert_eq!(widened_ci95(100.0, ci, None, 1), ci);
        let [lo, hi] = widened_ci95(100.0, ci, Some(9.0), 5);
        let f = 3.0 * 2.776 / Z95;
        assert!((lo - (100.0 - 10.0 * f)).abs() < 1e-9 && (hi - (100.0 + 10.0 * f)).abs() < 1e-9);
        assert_eq!(widened_ci95(100.0, ci, Some(400.0), 2)[0], 0.0);
    }

    #[test]
    fn t_quantiles_fall_to_the_normal_one() {
        assert_eq!(t95(19), 2.093);
        assert!(t95(0).is_nan());
        for d in 1..40 {
            assert!(t95(d) >= t95(d + 1) && t95(d) >= 1.96);
        }
    }
}
