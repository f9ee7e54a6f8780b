//! The story picture: trajectories in the plane they spread most in, every
//! merge marked where it happened and the particle's own merges numbered as
//! in the story table, and the diameter against time.

mod common;
use sootpath::study::story;
use sootpath::study::story_plot::{draw_story, merge_marks, projection, PictureSize};

#[test]
fn the_story_picture_marks_and_numbers_every_merge() {
    let case = common::merging_case(&[]);
    let r = common::run_case(&case, 2);
    let (dir, out) = common::written(&r);
    let run = story::load_run_dir(&out).unwrap();
    let s = story::story(&run, None).unwrap();
    let t = story::trace(&run, &s, 2).unwrap();

    let marks = merge_marks(&s, &t);
    assert_eq!(marks.len(), s.tree.len());
    let mut numbers: Vec<usize> = marks.iter().filter_map(|m| m.number).collect();
    numbers.sort();
    let n = s.history.merges.len();
    assert_eq!(numbers, (1..=n).collect::<Vec<_>>());
    // Merge k is where and when the story table says.
    for m in marks.iter().filter(|m| m.number.is_some()) {
        let d = &s.history.merges[m.number.unwrap() - 1];
        assert_eq!((m.absorbed_id, m.time_s), (d.absorbed_id, d.time_s));
        let k = t.ids.iter().position(|&id| id == d.absorbed_id).unwrap();
        let last = t.points[k].last().unwrap().2;
        assert_eq!(m.at, [last.x, last.y, last.z]);
    }

    // The projection keeps the two widest coordinates.
    let (a, b) = projection(&t);
    let spread = |axis: usize| {
        let v: Vec<f64> = t.points.iter().flatten().map(|q| q.2[axis]).collect();
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let dropped = 3 - a - b;
    assert!(a < b && spread(dropped) <= spread(a) && spread(dropped) <= spread(b));

    let size = PictureSize {
        panel_in: (5.0, 4.0),
        dpi: 100.0,
    };
    let prefix = dir.path().join("story");
    let files = draw_story(&s, Some(&t), &prefix, &size).unwrap();
    assert_eq!(files.len(), 2);
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    let texts: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .map(|t| t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim())
        .collect();
    for k in 1..=n {
        // Numbered once beside its trajectory mark and once on the diameter curve.
        let label = k.to_string();
        assert!(
            texts.iter().filter(|t| **t == label).count() >= 2,
            "merge {k} unnumbered: {texts:?}"
        );
    }
    assert!(texts.contains(&format!("particle {} (tracked)", s.history.id).as_str()));
    let png = std::fs::read(&files[1]).unwrap();
    assert_eq!(
        u32::from_be_bytes([png[16], png[17], png[18], png[19]]),
        1000
    );
    // Without the re-run: the diameter alone.
    let files = draw_story(&s, None, &dir.path().join("alone"), &size).unwrap();
    let png = std::fs::read(&files[1]).unwrap();
    assert_eq!(
        u32::from_be_bytes([png[16], png[17], png[18], png[19]]),
        500
    );
}
