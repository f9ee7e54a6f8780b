//! Invariants of a run (docs/model.md section 7): volume conservation, particle
//! bookkeeping, one fate per initial particle, lineage consistent with
//! events.csv, thread-count independence, and ballistic momentum conservation.

mod common;
use common::read_csv;
use std::collections::HashMap;

#[test]
fn volume_bookkeeping_fates_and_lineage() {
    let case = common::merging_case(&[]);
    let r = common::run_case(&case, 2);
    let (_dir, out) = common::written(&r);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let p = &summary["particles"];
    assert!(
        p["volume_rel_error"].as_f64().unwrap() <= 1e-12,
        "{}",
        p["volume_rel_error"]
    );
    let (initial, fin, absorbed) = (
        p["initial"].as_u64().unwrap(),
        p["final"].as_u64().unwrap(),
        p["absorbed"].as_u64().unwrap(),
    );
    assert_eq!(initial, fin + absorbed);
    let agglomerations = summary["counts"]["agglomerations"].as_u64().unwrap();
    assert!(
        agglomerations > 200,
        "case should merge a lot, got {agglomerations}"
    );
    assert_eq!(agglomerations, absorbed);
    let c = &summary["counts"];
    assert_eq!(
        c["collisions"].as_u64().unwrap(),
        c["agglomerations"].as_u64().unwrap() + c["friction_collisions"].as_u64().unwrap()
    );
    assert_eq!(
        c["friction_collisions"].as_u64().unwrap(),
        c["friction_sliding"].as_u64().unwrap() + c["friction_non_sliding"].as_u64().unwrap()
    );

    // Every initial particle has exactly one fate.
    let particles = read_csv(&out.join("particles.csv"));
    assert_eq!(particles.len() as u64, initial);
    let mut ids: Vec<u64> = particles.iter().map(|r| r["id"].parse().unwrap()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len() as u64, initial);
    let mut fates: HashMap<String, u64> = HashMap::new();
    for row in &particles {
        *fates.entry(row["fate"].clone()).or_default() += 1;
    }
    assert_eq!(fates.values().sum::<u64>(), initial);
    let g = &summary["growth_paths"];
    for f in ["untouched", "grower", "absorbed"] {
        assert_eq!(
            fates.get(f).copied().unwrap_or(0),
            g[f].as_u64().unwrap(),
            "{f}"
        );
    }
    assert_eq!(
        fates.get("grower").copied().unwrap_or(0) + fates.get("untouched").copied().unwrap_or(0),
        fin
    );

    // Lineage against events.csv: each agglomeration names one absorbed particle,
    // whose particles.csv row says who absorbed it and when.
    let events = read_csv(&out.join("events.csv"));
    let by_id: HashMap<&str, &HashMap<String, String>> =
        particles.iter().map(|r| (r["id"].as_str(), r)).collect();
    let mut absorbed_seen = std::collections::HashSet::new();
    for e in events.iter().filter(|e| e["outcome"] == "agglomeration") {
        let s = e["survivor_id"].as_str();
        let b = if e["id1"] == s {
            e["id2"].as_str()
        } else {
            e["id1"].as_str()
        };
        assert!(absorbed_seen.insert(b.to_string()), "{b} absorbed twice");
        let row = by_id[b];
        assert_eq!(row["fate"], "absorbed");
        assert_eq!(row["absorbed_by"], s);
        assert_eq!(row["absorbed_at_s"], e["time_s"]);
        // The survivor is the larger one (equal: the lower id).
        let (d1, d2): (f64, f64) = (e["d1_m"].parse().unwrap(), e["d2_m"].parse().unwrap());
        let (ds, db) = if e["id1"] == s { (d1, d2) } else { (d2, d1) };
        assert!(ds > db || (ds == db && s.parse::<u64>().unwrap() < b.parse::<u64>().unwrap()));
        let after: f64 = e["diameter_after_m"].parse().unwrap();
        assert!((after.powi(3) - d1.powi(3) - d2.powi(3)).abs() <= 1e-12 * after.powi(3));
    }
    assert_eq!(absorbed_seen.len() as u64, absorbed);

    // Each survivor's tree holds exactly the particles whose root it is, and its
    // volume is theirs.
    let lineage = read_csv(&out.join("lineage.csv"));
    let mut tree_size: HashMap<&str, u64> = HashMap::new();
    for l in &lineage {
        *tree_size.entry(l["root_id"].as_str()).or_default() += 1;
    }
    assert_eq!(lineage.len() as u64, absorbed);
    let mut root_volume: HashMap<&str, f64> = HashMap::new();
    for row in &particles {
        let d0: f64 = row["initial_diameter_m"].parse().unwrap();
        *root_volume.entry(row["root_id"].as_str()).or_default() += d0.powi(3);
    }
    for row in particles.iter().filter(|r| r["fate"] == "grower") {
        let id = row["id"].as_str();
        assert_eq!(
            tree_size[id],
            row["absorbed_total"].parse::<u64>().unwrap(),
            "tree of {id}"
        );
        let d: f64 = row["final_diameter_m"].parse().unwrap();
        assert!(
            (d.powi(3) / root_volume[id] - 1.0).abs() < 1e-12,
            "volume of {id}"
        );
    }
    // The largest particle's story is in the summary and in the lineage.
    let largest = &g["largest"];
    let lid = largest["id"].as_u64().unwrap().to_string();
    let direct: Vec<u64> = largest["absorbed_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let from_lineage: Vec<u64> = lineage
        .iter()
        .filter(|l| l["parent_id"] == lid)
        .map(|l| l["child_id"].parse().unwrap())
        .collect();
    assert_eq!(direct, from_lineage);
    assert_eq!(
        largest["diameter_m"].as_f64().unwrap(),
        p["d_max_m"].as_f64().unwrap()
    );
}

#[test]
fn results_do_not_depend_on_thread_count() {
    // The three detection modes, and with gravity and Brownian motion on
    // (their draws come from per-particle streams too).
    let forces = [
        "forces.gravity_m_s2=[0.0, 0.0, -9.81]",
        "forces.brownian=true",
    ];
    for (detection, extra) in [
        ("trajectory", &[][..]),
        ("stochastic", &[]),
        ("paper", &[]),
        ("trajectory", &forces[..]),
        ("stochastic", &forces[..1]),
    ] {
        let mut o = vec![
            "particles.count=4000".to_string(),
            format!("collision.detection=\"{detection}\""),
        ];
        o.extend(extra.iter().map(|s| s.to_string()));
        let o: Vec<&str> = o.iter().map(|s| s.as_str()).collect();
        let case = common::merging_case(&o);
        let dir = tempfile::tempdir().unwrap();
        let mut texts = Vec::new();
        for threads in [1, 3] {
            let r = common::run_case(&case, threads);
            let out = dir.path().join(format!("t{threads}"));
            sootpath::output::run_dir::write_run(&out, &r, false).unwrap();
            let mut summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            // Only these describe the machine rather than the result.
            summary["run"]["threads"] = serde_json::Value::Null;
            summary["run"]["wall_time_s"] = serde_json::Value::Null;
            summary["run"]["stage_wall_time_s"] = serde_json::Value::Null;
            let files: Vec<String> = [
                "events.csv",
                "particles.csv",
                "lineage.csv",
                "timeseries.csv",
                "size_distribution.csv",
            ]
            .iter()
            .map(|f| std::fs::read_to_string(out.join(f)).unwrap())
            .collect();
            texts.push((summary.to_string(), files));
        }
        // eq. (1)'s P_c is about 1e-3 here, so paper mode has contacts but few collisions:
        // its contact count (in the summary) is what is compared.
        let events = texts[0].1[0].lines().count();
        let rejected = texts[0].0.contains("\"paper_rejected_contacts\":0");
        assert!(
            if detection == "paper" {
                !rejected
            } else {
                events > 10
            },
            "{detection}: too little to compare"
        );
        assert_eq!(texts[0], texts[1], "{detection}: 1 and 3 threads differ");
    }
}

#[test]
fn ballistic_collisions_conserve_momentum_and_never_add_energy() {
    let case = common::merging_case(&[
        "motion.model=\"ballistic\"",
        "motion.velocity_std_m_s=0.2",
        "collision.hamaker_j=3e-19",
    ]);
    let r = common::run_case(&case, 2);
    assert!(
        r.sim.counts.agglomerations > 20 && r.sim.counts.friction_collisions > 20,
        "{:?}",
        r.sim.counts
    );
    let (p1, ke1) = r.final_momentum_and_energy();
    let m = case.particles.density_kg_m3 * std::f64::consts::PI / 6.0
        * case.particles.diameter_m().powi(3);
    let scale = case.particles.count() as f64 * m * 0.2;
    assert!(
        (p1 - r.initial_momentum).norm() <= 1e-12 * scale,
        "{p1:?} vs {:?}",
        r.initial_momentum
    );
    assert!(ke1 < r.initial_kinetic_energy);
}

#[test]
fn every_collision_is_an_approach_and_paper_mode_rejects_some() {
    let case = common::merging_case(&["collision.detection=\"paper\""]);
    let r = common::run_case(&case, 2);
    assert!(r.sim.events.iter().all(|e| e.normal_velocity > 0.0));
    // eq. (1)'s RN < P_c turns down most trajectory contacts at this P_c.
    assert!(r.sim.counts.paper_rejected_contacts > r.sim.counts.collisions);
}

#[test]
fn laminar_pipe_flow_is_flagged_not_hidden() {
    // v = 0.15 m/s in the 0.12 m pipe: Re about 1200.
    let case = common::case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=500",
            "gas.velocity_m_s=0.15",
            "run.end_time_s=1e-5",
        ],
    );
    let r = common::run_case(&case, 1);
    assert!(r.resolved.turbulence.laminar);
    assert!(
        r.resolved.warnings.iter().any(|w| w.contains("laminar")),
        "{:?}",
        r.resolved.warnings
    );
    let s = sootpath::output::run_dir::summary(&r);
    assert_eq!(s["turbulence"]["laminar"], serde_json::Value::Bool(true));
    assert!(s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("Re = 1195")));
}

#[test]
fn turbulence_command_prints_the_resolved_scales() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_sootpath"))
        .args(["turbulence", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The built-in baseline: the Fluent estimate at 2 m/s, 20 C (k 0.013671, eps 0.031268).
    assert!((v["turbulence"]["k_m2_s2"].as_f64().unwrap() - 0.0136710).abs() < 1e-6);
    assert!((v["turbulence"]["epsilon_m2_s3"].as_f64().unwrap() - 0.0312681).abs() < 1e-6);
    assert!(v["stokes"]["paper_eq12"].as_f64().unwrap() > 0.0);
}
