//! Checkpoints (`run.checkpoint_interval_s`) and `resume`: a run interrupted
//! after a checkpoint and continued from it gives exactly the results of an
//! uninterrupted run, under each motion model.

mod common;

use common::{case, interrupted_and_resumed, run_case};
use sootpath::run::Checkpoint;

fn interrupted_then_resumed(overrides: &[&str]) {
    let mut o = vec![
        "particles.count=4000",
        "run.end_time_s=2.5e-4",
        "run.checkpoint_interval_s=5e-5",
        "output.vtk_interval_s=1e-4",
    ];
    o.extend_from_slice(overrides);
    let c = case("cases/paper/baseline.toml", &o);
    let whole = run_case(&c, 2);
    // Interrupted at step 27: the checkpoint of step 20 is the last one.
    // Resumed on another thread count: results do not depend on it.
    let (e, resumed) = interrupted_and_resumed(&c, 27);
    assert!(e.contains("checkpoint"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(resumed.sim.step, whole.sim.step);
    assert!(
        whole.sim.counts.agglomerations > 0,
        "{:?}",
        whole.sim.counts
    );
    let out_a = dir.path().join("a");
    let out_b = dir.path().join("b");
    sootpath::output::run_dir::write_run(&out_a, &whole, false).unwrap();
    sootpath::output::run_dir::write_run(&out_b, &resumed, false).unwrap();
    for f in [
        "events.csv",
        "particles.csv",
        "lineage.csv",
        "timeseries.csv",
        "size_distribution.csv",
        "particles.pvd",
    ] {
        let a = std::fs::read(out_a.join(f)).unwrap();
        let b = std::fs::read(out_b.join(f)).unwrap();
        assert!(a == b, "{f} differs after resuming ({overrides:?})");
    }
    let (sa, sb) = (
        sootpath::output::run_dir::summary(&whole),
        sootpath::output::run_dir::summary(&resumed),
    );
    for key in [
        "counts",
        "frequencies",
        "particles",
        "growth_paths",
        "conservation",
    ] {
        assert_eq!(sa[key], sb[key], "summary.json {key}");
    }
}

#[test]
fn a_resumed_langevin_run_is_the_uninterrupted_run() {
    // Friction events carry a NaN diameter_after: the checkpoint keeps it.
    interrupted_then_resumed(&["particles.count=20000"]);
}

#[test]
fn a_resumed_run_keeps_the_cell_grid_it_had() {
    // 4 N just above 39^3: the first merges lower the preferred grid to 38
    // cells an edge, and the run keeps its 39 (every change of grid re-sorts
    // storage); the checkpoint must carry that, or the resumed run sorts
    // storage otherwise and its events come in another order.
    interrupted_then_resumed(&["particles.count=14835"]);
}

#[test]
fn a_resumed_correlated_run_is_the_uninterrupted_run() {
    // The box acceleration is state carried in the checkpoint.
    interrupted_then_resumed(&[
        "motion.model=correlated",
        "particles.count=20000",
        "particles.diameter_m=9e-6",
        "collision.hamaker_j=1e-18",
    ]);
}

#[test]
fn a_bad_checkpoint_is_refused_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.checkpoint.json");
    std::fs::write(&path, "{\"format\": 1}").unwrap();
    let e = Checkpoint::read(&path).err().unwrap().to_string();
    assert!(
        e.contains("x.checkpoint.json") && e.contains("not a sootpath checkpoint"),
        "{e}"
    );
}
