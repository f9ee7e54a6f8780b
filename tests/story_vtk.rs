//! `sootpath story` against the run's own events.csv, its trajectories from
//! the verified re-run, and the ParaView files read back through vtkio.

mod common;
use common::read_csv;
use sootpath::study::story;
use std::collections::HashMap;
use vtkio::model::{Attribute, DataSet, Piece, VertexNumbers};

#[test]
fn story_matches_events_and_trajectories_reproduce() {
    let case = common::merging_case(&[]);
    let r = common::run_case(&case, 2);
    let (dir, out) = common::written(&r);

    let run = story::load_run_dir(&out).unwrap();
    let s = story::story(&run, None).unwrap();
    let id = s.history.id;
    assert!(
        s.history.merges.len() >= 2,
        "the largest should have merged"
    );

    // Its direct merges are exactly the agglomerations in events.csv it survived.
    let events = read_csv(&out.join("events.csv"));
    let mine: Vec<&HashMap<String, String>> = events
        .iter()
        .filter(|e| e["outcome"] == "agglomeration" && e["survivor_id"] == id.to_string())
        .collect();
    assert_eq!(mine.len(), s.history.merges.len());
    for (e, m) in mine.iter().zip(&s.history.merges) {
        let other = if e["id1"] == id.to_string() {
            &e["id2"]
        } else {
            &e["id1"]
        };
        assert_eq!(other.parse::<u32>().unwrap(), m.absorbed_id);
        assert_eq!(e["time_s"].parse::<f64>().unwrap(), m.time_s);
        assert_eq!(
            e["diameter_after_m"].parse::<f64>().unwrap(),
            m.diameter_after_m
        );
    }
    // Its final diameter is the volume-equivalent diameter of all its members.
    let d0 = case.particles.diameter_m();
    let d = (s.members.len() as f64).cbrt() * d0;
    assert!((s.history.final_diameter_m - d).abs() < 1e-12 * d);
    assert_eq!(s.members.len(), s.history.absorbed_total + 1);
    // Its final diameter is the largest at the end.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["particles"]["d_max_m"].as_f64().unwrap(),
        s.history.final_diameter_m
    );
    // The three growth paths as in the summary.
    let g = &summary["growth_paths"];
    assert_eq!(g["untouched"].as_u64().unwrap() as usize, s.untouched);
    assert_eq!(g["grower"].as_u64().unwrap() as usize, s.grower);
    assert_eq!(g["absorbed"].as_u64().unwrap() as usize, s.absorbed);
    assert_eq!(s.untouched + s.grower + s.absorbed, 10000);
    let text = s.text();
    assert!(text.contains(&format!("Particle {id}")), "{text}");

    let prefix = dir.path().join("st/p");
    let files = story::write_story(&s, &prefix).unwrap();
    let rows = read_csv(&files[0]);
    assert_eq!(rows.len(), s.history.merges.len());
    let tree = read_csv(&files[1]);
    assert_eq!(tree.len(), s.history.absorbed_total);

    // Trajectories from the re-run (on another thread count): one per member,
    // the survivor's over every step, each absorbed one ending beside its absorber.
    let t = story::trace(&run, &s, 1).unwrap();
    assert_eq!(t.ids.len(), s.members.len());
    let k = t.ids.iter().position(|&i| i == id).unwrap();
    assert_eq!(t.points[k].len() as u64, case.steps() + 1);
    let slot: HashMap<u32, usize> = t.ids.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    for (_, parent, m) in &s.tree {
        let c = &t.points[slot[&m.absorbed_id]];
        let (step, _, cx, _) = *c.last().unwrap();
        let p = t.points[slot[parent]].iter().find(|q| q.0 == step).unwrap();
        let gap = (p.2 - cx).norm();
        assert!(
            gap < 30e-6,
            "{} ended {gap:e} m from {parent}",
            m.absorbed_id
        );
    }
    let files = story::write_trajectories(&s, &t, &prefix).unwrap();
    let csv = read_csv(&files[0]);
    assert_eq!(csv.len(), t.points.iter().map(|p| p.len()).sum::<usize>());
    let vtk = vtkio::Vtk::import(&files[1]).unwrap();
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not poly data")
    };
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline")
    };
    let lines = match piece.lines.as_ref().unwrap() {
        VertexNumbers::XML { offsets, .. } => offsets.len(),
        VertexNumbers::Legacy { num_cells, .. } => *num_cells as usize,
    };
    assert_eq!(lines, s.members.len());

    // A summary whose counts disagree with events.csv is refused on reading.
    let mut bad = summary.clone();
    bad["counts"]["collisions"] = serde_json::json!(1);
    std::fs::write(out.join("summary.json"), bad.to_string()).unwrap();
    let e = story::load_run_dir(&out).err().expect("must refuse");
    assert!(e.contains("counts.collisions"), "{e}");
    // A run directory whose record the re-run cannot reproduce is refused.
    let mut bad = summary.clone();
    bad["case"]["run"]["seed"] = serde_json::json!(12345);
    std::fs::write(out.join("summary.json"), bad.to_string()).unwrap();
    let run = story::load_run_dir(&out).unwrap();
    let e = story::trace(&run, &s, 1).err().expect("must refuse");
    assert!(e.contains("does not reproduce"), "{e}");
}

fn array_f64(attrs: &[Attribute], name: &str) -> Vec<f64> {
    for a in attrs {
        if let Attribute::DataArray(d) = a {
            if d.name == name {
                return d.data.clone().cast_into::<f64>().unwrap();
            }
        }
    }
    panic!("no array {name}")
}

#[test]
fn paraview_snapshots_round_trip() {
    let case = common::merging_case(&["output.vtk_interval_s=1e-4", "run.end_time_s=2e-4"]);
    let r = common::run_case(&case, 2);
    assert_eq!(r.particle_snapshots.len(), 3);
    let (_dir, out) = common::written(&r);
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 3);
    for snap in &r.particle_snapshots {
        let file = format!("vtk/particles_{:06}.vtp", snap.step);
        assert!(pvd.contains(&file));
        let vtk = vtkio::Vtk::import(out.join(&file)).unwrap();
        let DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("not poly data")
        };
        let Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline")
        };
        let pts = piece.points.cast_into::<f64>().unwrap();
        let want: Vec<f64> = snap.pos.iter().flatten().copied().collect();
        assert_eq!(pts, want);
        let p = &piece.data.point;
        let ids: Vec<u32> = array_f64(p, "id").iter().map(|&v| v as u32).collect();
        assert_eq!(ids, snap.id);
        assert_eq!(array_f64(p, "diameter_m"), snap.diameter_m);
        let vel: Vec<f64> = snap.vel.iter().flatten().copied().collect();
        assert_eq!(array_f64(p, "velocity_m_s"), vel);
        let fate: Vec<u8> = array_f64(p, "fate").iter().map(|&v| v as u8).collect();
        assert_eq!(fate, snap.fate);
    }
    // The last snapshot is the end state: its growers are the run's.
    let last = r.particle_snapshots.last().unwrap();
    assert_eq!(last.id.len(), r.sim.particles.len());
    let growers = last.fate.iter().filter(|&&f| f == 1).count();
    assert_eq!(growers, r.lineage.count(sootpath::lineage::Fate::Grower));
}

/// Snapshots are written zlib-compressed (VTK's block format) and read back
/// exactly, also where an array fills its 32 KiB compression blocks exactly
/// (4096 f64 values) or ends in a partial block; the compressed file is
/// smaller than the same arrays base64-encoded raw.
#[test]
fn compressed_snapshots_read_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for n in [1usize, 4096, 5000] {
        // Positions and velocities from a simple LCG, so they are not all alike.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let snap = sootpath::run::ParticleSnapshot {
            step: 7,
            time_s: 1.5e-3,
            id: (0..n as u32).map(|i| 3 * i).collect(),
            pos: (0..n).map(|_| [next(), next(), next()]).collect(),
            vel: (0..n)
                .map(|_| [next() - 0.5, next() - 0.5, next() - 0.5])
                .collect(),
            diameter_m: (0..n)
                .map(|i| 5e-6 * (1.0 + (i % 7) as f64 / 7.0))
                .collect(),
            fate: (0..n).map(|i| (i % 3 == 0) as u8).collect(),
            absorbed_direct: (0..n as u32).map(|i| i % 5).collect(),
        };
        let path = dir.path().join(format!("s{n}.vtp"));
        sootpath::output::vtk::write_snapshot(&path, &snap).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("<VTKFile type=\"PolyData\"")
                && text.contains("compressor=\"vtkZLibDataCompressor\"")
                && text.contains("header_type=\"UInt64\""),
            "{}",
            &text[..200.min(text.len())]
        );
        // raw: 3+3 f64 vectors, one f64 diameter twice (m, um), u32 id and
        // absorbed, u8 fate, u64 connectivity and offsets; base64 is 4/3 of it.
        let raw = n * (8 * 3 * 2 + 8 * 2 + 4 * 2 + 1 + 8 * 2);
        if n > 1 {
            assert!(
                text.len() < raw * 4 / 3,
                "{} bytes compressed against {} raw base64",
                text.len(),
                raw * 4 / 3
            );
        }
        let vtk = vtkio::Vtk::import(&path).unwrap();
        let DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("not poly data")
        };
        let Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline")
        };
        let pts = piece.points.cast_into::<f64>().unwrap();
        assert_eq!(
            pts,
            snap.pos.iter().flatten().copied().collect::<Vec<f64>>()
        );
        let p = &piece.data.point;
        let ids: Vec<u32> = array_f64(p, "id").iter().map(|&v| v as u32).collect();
        assert_eq!(ids, snap.id);
        assert_eq!(array_f64(p, "diameter_m"), snap.diameter_m);
        let um: Vec<f64> = snap.diameter_m.iter().map(|d| d * 1e6).collect();
        assert_eq!(array_f64(p, "diameter_um"), um);
        let vel: Vec<f64> = snap.vel.iter().flatten().copied().collect();
        assert_eq!(array_f64(p, "velocity_m_s"), vel);
        let fate: Vec<u8> = array_f64(p, "fate").iter().map(|&v| v as u8).collect();
        assert_eq!(fate, snap.fate);
        let absorbed: Vec<u32> = array_f64(p, "absorbed_direct")
            .iter()
            .map(|&v| v as u32)
            .collect();
        assert_eq!(absorbed, snap.absorbed_direct);
        match piece.verts.as_ref().unwrap() {
            VertexNumbers::XML {
                connectivity,
                offsets,
            } => {
                assert_eq!(connectivity, &(0..n as u64).collect::<Vec<_>>());
                assert_eq!(offsets, &(1..=n as u64).collect::<Vec<_>>());
            }
            VertexNumbers::Legacy { .. } => panic!("XML cells expected"),
        }
    }
}
