//! What the build asks of the processor. A build for x86-64-v3 (the
//! repository's `.cargo/config.toml`) executes AVX2 and FMA instructions,
//! which a processor without them answers with SIGILL; `check` says so in
//! words first, naming the rebuild that runs anywhere.

/// Err with a message when the processor lacks an instruction set this
/// build was compiled for, else Ok.
pub fn check() -> Result<(), String> {
    let missing = missing_features();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(refusal(&missing))
    }
}

/// What a processor lacking `missing` is told.
fn refusal(missing: &[&str]) -> String {
    format!(
        "this sootpath was built for x86-64-v3 (the repository's .cargo/config.toml), but this \
         processor lacks {}: rebuild for any x86-64 with RUSTFLAGS=\"-C target-cpu=x86-64\" \
         cargo build --release (the results are the same to the bit)",
        missing.join(", ")
    )
}

/// The instruction sets the build was compiled for that the processor lacks,
/// read with CPUID (std's feature detection answers from the build's own
/// flags for a feature the build enables, so it cannot tell).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
fn missing_features() -> Vec<&'static str> {
    use std::arch::x86_64::__cpuid_count;
    let leaf1 = __cpuid_count(1, 0);
    let leaf7 = __cpuid_count(7, 0);
    let bit = |reg: u32, k: u32| reg >> k & 1 == 1;
    [
        ("AVX", bit(leaf1.ecx, 28)),
        ("FMA", bit(leaf1.ecx, 12)),
        ("AVX2", bit(leaf7.ebx, 5)),
        ("BMI2", bit(leaf7.ebx, 8)),
    ]
    .into_iter()
    .filter(|&(_, present)| !present)
    .map(|(name, _)| name)
    .collect()
}

/// A build for the baseline target asks nothing beyond it.
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
fn missing_features() -> Vec<&'static str> {
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_processor_that_runs_the_tests_runs_the_build() {
        assert_eq!(check(), Ok(()));
    }

    #[test]
    fn a_refusal_names_what_is_missing_and_the_rebuild() {
        let m = refusal(&["AVX2", "FMA"]);
        assert!(m.contains("lacks AVX2, FMA"), "{m}");
        assert!(
            m.contains("RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release"),
            "{m}"
        );
    }
}
