//! Confidence intervals for what a run counts (docs/model.md section 7):
//! the exact (Garwood) Poisson interval of a count, and the Wilson interval
//! of a proportion such as f_a/f_c. Pure functions.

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
}
