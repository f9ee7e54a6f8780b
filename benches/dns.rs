//! One `dns` step (docs/dns.md section 3) at 64^3 and 128^3 on this
//! machine: the Heun step of the field (two right-hand sides of 9
//! transforms each), one forward plus inverse real transform of a component
//! beside the same pair in NumPy (`numpy.fft.rfftn` / `irfftn`, measured in
//! the same run where python3 has NumPy), the interpolation of the fluid
//! velocity at 1e5 particles, and the peak resident memory after 128^3.
//!
//! Run with `cargo bench --bench dns`; `-- --threads N` sets the thread
//! count (default: all). Medians of 5. A benchmark, not a test: nothing here
//! asserts.

use rand::Rng;
use sootpath::fluid::dns::fft::Fft3;
use sootpath::fluid::dns::forcing::Forcing;
use sootpath::fluid::dns::spectral::{Grid, Solver};
use sootpath::fluid::dns::{initial_field, interp};
use sootpath::periodic::Vec3;
use std::process::Command;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time(mut f: impl FnMut()) -> f64 {
    median(
        (0..5)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn numpy_pair(n: usize) -> Option<f64> {
    let script = format!(
        "import time, numpy as np\n\
         u = np.random.default_rng(1).standard_normal(({n},{n},{n}))\n\
         ts = []\n\
         for _ in range(5):\n    t = time.perf_counter(); c = np.fft.rfftn(u); v = np.fft.irfftn(c, u.shape); ts.append(time.perf_counter() - t)\n\
         print(sorted(ts)[2])"
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .output()
        .ok()?;
    String::from_utf8(out.stdout).ok()?.trim().parse().ok()
}

fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads = args
        .iter()
        .position(|a| a == "--threads")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .expect("thread pool");
    println!("threads: {}", rayon::current_num_threads());
    for n in [64usize, 128] {
        let grid = Grid::new(n, std::f64::consts::TAU);
        let zero = Solver::zero_field(&grid);
        let mut s = Solver::new(grid, 0.01, Forcing::fixed_power(0.1), zero);
        initial_field(&mut s, 0.5, 1);
        let step = time(|| s.step(1e-3));
        let mut fft = Fft3::new(n);
        let mut u = vec![0.0; n * n * n];
        let mut c = vec![Default::default(); fft.spectral_len()];
        rand_pcg::Pcg64Mcg::new(3).fill(&mut u[..]);
        let pair = time(|| {
            fft.forward(&u, &mut c);
            fft.inverse(&c, &mut u);
        });
        let numpy = numpy_pair(n).map_or("n/a".to_string(), |t| format!("{:.1} ms", 1e3 * t));
        println!(
            "{n}^3: field step {:.1} ms; rfft+irfft of one component {:.1} ms (NumPy {numpy})",
            1e3 * step,
            1e3 * pair
        );
        if n == 64 {
            let mut on_grid: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; n * n * n]);
            s.velocity_on_grid(&mut on_grid);
            let mut rng = rand_pcg::Pcg64Mcg::new(5);
            let xs: Vec<Vec3> = (0..100_000)
                .map(|_| Vec3::new(rng.gen(), rng.gen(), rng.gen()) * s.grid.edge_m)
                .collect();
            let mut sink = Vec3::zeros();
            let t = time(|| {
                for x in &xs {
                    sink += interp::velocity(&on_grid, n, s.grid.edge_m, x);
                }
            });
            println!(
                "64^3: interpolation at 1e5 particles {:.1} ms (one thread; checksum {:.3e})",
                1e3 * t,
                sink.norm()
            );
        }
    }
    if let Some(mb) = peak_rss_mb() {
        println!("peak resident memory after 128^3: {mb:.0} MB");
    }
}
