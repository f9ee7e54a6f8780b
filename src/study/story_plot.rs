//! The growth story as a picture (`<prefix>_story.svg` and `.png`), as the
//! paper's Figs. 10-11 show it: the trajectories of the particle and of the
//! partners it absorbed, projected on the plane in which they spread most,
//! each merge marked where it happened and numbered in the order of the story
//! table; beside it the particle's diameter against time, stepping up at each
//! numbered merge.

use crate::lineage::Fate;
use crate::study::plot::{colour, framed_chart, pt, register_font, Axis, FrameStyle, FONT};
use crate::study::story::{Story, Trajectories};
use crate::study::text::Kerned;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

type Res = Result<(), Box<dyn std::error::Error>>;

/// Size of the picture: one panel, inches, and the resolution.
#[derive(Debug, Clone, Copy)]
pub struct PictureSize {
    pub panel_in: (f64, f64),
    pub dpi: f64,
}

impl Default for PictureSize {
    fn default() -> Self {
        PictureSize {
            panel_in: (6.5, 5.5),
            dpi: 120.0,
        }
    }
}

/// The two coordinates (0 = x, 1 = y, 2 = z) in which the members' points
/// spread most: the projection that shows the region they cross.
pub fn projection(t: &Trajectories) -> (usize, usize) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in t.points.iter().flatten() {
        for a in 0..3 {
            lo[a] = lo[a].min(q.2[a]);
            hi[a] = hi[a].max(q.2[a]);
        }
    }
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| (hi[b] - lo[b]).total_cmp(&(hi[a] - lo[a])));
    let (a, b) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
    (a, b)
}

/// A merge drawn in the picture: where (unwrapped position, m), when, its
/// number in the story table (direct merges of the particle) or none (a
/// merge among the partners before they were absorbed).
#[derive(Debug, Clone, PartialEq)]
pub struct MergeMark {
    pub at: [f64; 3],
    pub time_s: f64,
    pub number: Option<usize>,
    pub absorbed_id: u32,
}

/// Every merge of the story's tree, located at the absorbed particle's last
/// recorded position (the trajectories are aligned so it ends beside its absorber).
pub fn merge_marks(story: &Story, t: &Trajectories) -> Vec<MergeMark> {
    let h = &story.history;
    story
        .tree
        .iter()
        .filter_map(|(_, parent, m)| {
            let k = t.ids.iter().position(|&id| id == m.absorbed_id)?;
            let last = t.points[k].last()?;
            let number = if *parent == h.id {
                h.merges
                    .iter()
                    .position(|d| d.absorbed_id == m.absorbed_id)
                    .map(|n| n + 1)
            } else {
                None
            };
            Some(MergeMark {
                at: [last.2.x, last.2.y, last.2.z],
                time_s: m.time_s,
                number,
                absorbed_id: m.absorbed_id,
            })
        })
        .collect()
}

fn axis_name(a: usize) -> &'static str {
    ["x", "y", "z"][a]
}

/// The frame both panels of the picture share: a light grid at the
/// labelled ticks only.
fn frame() -> FrameStyle {
    FrameStyle {
        y_label_area_pt: 52.0,
        bold_grid: RGBColor(225, 225, 225).stroke_width(1),
        light_grid: WHITE.mix(0.0).into(),
        axes: None,
    }
}

/// Merge labels placed so that none covers another: each tries the four
/// corners beside its marker, then the same farther out, and takes the first
/// whose box (about the text's size at font size `h` px) overlaps no label
/// placed before; labels are anchored at their bottom-left corner.
struct Labels {
    h: i32,
    boxes: Vec<(i32, i32, i32, i32)>,
}

impl Labels {
    fn new(h: f64) -> Labels {
        Labels {
            h: h.round() as i32,
            boxes: Vec::new(),
        }
    }

    /// The offset from the marker at pixel `at` (radius `r`) for `text`.
    fn place(&mut self, at: (i32, i32), text: &str, r: i32) -> (i32, i32) {
        let (w, h) = (
            (0.62 * self.h as f64 * text.len() as f64).ceil() as i32,
            self.h,
        );
        let overlaps = |b: &(i32, i32, i32, i32), x: i32, y: i32| {
            x < b.2 && x + w > b.0 && y - h < b.3 && y > b.1
        };
        let mut choice = (r, -r);
        'search: for ring in 0..4 {
            let d = ring * h;
            for (dx, dy) in [
                (r + d, -r - d),
                (r + d, r + h + d),
                (-r - w - d, -r - d),
                (-r - w - d, r + h + d),
            ] {
                let (x, y) = (at.0 + dx, at.1 + dy);
                if !self.boxes.iter().any(|b| overlaps(b, x, y)) {
                    choice = (dx, dy);
                    break 'search;
                }
            }
        }
        let (x, y) = (at.0 + choice.0, at.1 + choice.1);
        self.boxes.push((x, y - h, x + w, y));
        choice
    }
}

fn draw_trajectories<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    story: &Story,
    t: &Trajectories,
    size: &PictureSize,
) -> Res
where
    DB::ErrorType: 'static,
{
    let px = |p: f64| pt(size.dpi, p);
    let (a, b) = projection(t);
    let um = |q: &[f64; 3]| (q[a] * 1e6, q[b] * 1e6);
    let pts = || t.points.iter().flatten().map(|q| [q.2.x, q.2.y, q.2.z]);
    let xs: Vec<f64> = pts().map(|q| um(&q).0).collect();
    let ys: Vec<f64> = pts().map(|q| um(&q).1).collect();
    let mut xa = Axis::fit(xs.iter().cloned(), false, false);
    let mut ya = Axis::fit(ys.iter().cloned(), false, false);
    // Equal scales on both axes: widen the narrower range about its centre.
    let (w, h) = area.dim_in_pixel();
    let legend_w = px(150.0);
    let plot_w = (w as f64 - legend_w - px(70.0)).max(50.0);
    let plot_h = (h as f64 - px(60.0)).max(50.0);
    let per_px = ((xa.hi - xa.lo) / plot_w).max((ya.hi - ya.lo) / plot_h);
    let widen = |ax: &Axis, span: f64| {
        let c = 0.5 * (ax.lo + ax.hi);
        Axis::new(c - span / 2.0, c + span / 2.0, false)
    };
    xa = widen(&xa, per_px * plot_w);
    ya = widen(&ya, per_px * plot_h);
    let (plot_area, legend_area) = area.split_horizontally(w - legend_w as u32);
    let caption = format!(
        "trajectories of particle {} and its partners ({}-{} plane)",
        story.history.id,
        axis_name(a),
        axis_name(b)
    );
    let x_desc = format!("{} (μm, unwrapped)", axis_name(a));
    let y_desc = format!("{} (μm, unwrapped)", axis_name(b));
    let mut chart = framed_chart(
        &plot_area,
        &caption,
        (&xa, &x_desc),
        (&ya, &y_desc),
        size.dpi,
        &frame(),
    )?;
    let line_w = px(1.0).round().max(1.0) as u32;
    let r = px(2.5).round().max(2.0) as i32;
    let tracked = story.history.id;
    let style_of = |k: usize, id: u32| {
        if id == tracked {
            BLACK
        } else {
            colour(k % 6)
        }
    };
    // Partners first, the tracked particle on top.
    let mut order: Vec<usize> = (0..t.ids.len()).collect();
    order.sort_by_key(|&k| t.ids[k] == tracked);
    for &k in &order {
        let id = t.ids[k];
        let c = style_of(k, id);
        let path: Vec<(f64, f64)> = t.points[k]
            .iter()
            .map(|q| um(&[q.2.x, q.2.y, q.2.z]))
            .collect();
        let width = if id == tracked { line_w + 1 } else { line_w };
        chart.draw_series(std::iter::once(PathElement::new(
            path.clone(),
            c.stroke_width(width),
        )))?;
        if let Some(&start) = path.first() {
            // Where it was at t = 0: an open circle.
            chart.draw_series(std::iter::once(
                EmptyElement::at(start) + Circle::new((0, 0), r, c.stroke_width(line_w)),
            ))?;
        }
    }
    let label = TextStyle::from((FONT, px(10.0)).into_font().style(FontStyle::Bold))
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    let mut placed = Labels::new(px(10.0));
    for m in merge_marks(story, t) {
        let at = um(&m.at);
        match m.number {
            Some(n) => {
                // A ring, not a disc: the paths that meet there stay visible.
                let text = n.to_string();
                let off = placed.place(chart.backend_coord(&at), &text, r + 3);
                chart.draw_series(std::iter::once(
                    EmptyElement::at(at)
                        + Circle::new((0, 0), r + 3, RGBColor(200, 0, 0).stroke_width(line_w + 1))
                        + Text::new(text, off, label.clone()),
                ))?;
            }
            None => {
                chart.draw_series(std::iter::once(
                    EmptyElement::at(at)
                        + Polygon::new(
                            vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                            RGBColor(200, 0, 0).mix(0.5).filled(),
                        ),
                ))?;
            }
        }
    }
    // Legend beside the plot: the tracked particle, then the partners (at most 14).
    let text = TextStyle::from((FONT, px(9.0)).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let line_h = px(9.0) * 1.6;
    let mut y = px(30.0);
    let mut legend: Vec<(RGBColor, String)> = Vec::new();
    for (k, &id) in t.ids.iter().enumerate() {
        let role = if id == tracked {
            "(tracked)".to_string()
        } else {
            match story
                .history
                .merges
                .iter()
                .position(|m| m.absorbed_id == id)
            {
                Some(n) => format!("(merge {})", n + 1),
                None => "(earlier merge)".into(),
            }
        };
        legend.push((style_of(k, id), format!("particle {id} {role}")));
    }
    legend.sort_by_key(|(_, l)| !l.ends_with("(tracked)"));
    let shown = legend.len().min(14);
    for (c, l) in &legend[..shown] {
        legend_area.draw(&PathElement::new(
            vec![(px(4.0) as i32, y as i32), (px(22.0) as i32, y as i32)],
            c.stroke_width(line_w + 1),
        ))?;
        legend_area.draw_text(l, &text, (px(27.0) as i32, y as i32))?;
        y += line_h;
    }
    if legend.len() > shown {
        legend_area.draw_text(
            &format!("... and {} more", legend.len() - shown),
            &text,
            (px(27.0) as i32, y as i32),
        )?;
        y += line_h;
    }
    y += line_h * 0.5;
    legend_area.draw(&Circle::new(
        (px(13.0) as i32, y as i32),
        r + 2,
        RGBColor(200, 0, 0).filled(),
    ))?;
    legend_area.draw_text("merge n of the story", &text, (px(27.0) as i32, y as i32))?;
    y += line_h;
    if story.tree.len() > story.history.merges.len() {
        let (cx, cy) = (px(13.0) as i32, y as i32);
        legend_area.draw(&Polygon::new(
            vec![
                (cx, cy - r - 1),
                (cx + r + 1, cy),
                (cx, cy + r + 1),
                (cx - r - 1, cy),
            ],
            RGBColor(200, 0, 0).mix(0.5).filled(),
        ))?;
        legend_area.draw_text("merge among partners", &text, (px(27.0) as i32, y as i32))?;
        y += line_h;
    }
    legend_area.draw(&Circle::new(
        (px(13.0) as i32, y as i32),
        r,
        BLACK.stroke_width(line_w),
    ))?;
    legend_area.draw_text("position at t = 0", &text, (px(27.0) as i32, y as i32))?;
    Ok(())
}

fn draw_diameter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    story: &Story,
    size: &PictureSize,
) -> Res
where
    DB::ErrorType: 'static,
{
    let px = |p: f64| pt(size.dpi, p);
    let h = &story.history;
    let end = match h.fate {
        Fate::Absorbed => h.absorbed_at_s.unwrap_or(story.end_time_s),
        _ => story.end_time_s,
    };
    // The diameter as steps: constant between merges.
    let mut path = vec![(0.0, h.initial_diameter_m * 1e6)];
    let mut d = h.initial_diameter_m * 1e6;
    for m in &h.merges {
        path.push((m.time_s, d));
        d = m.diameter_after_m * 1e6;
        path.push((m.time_s, d));
    }
    path.push((end, d));
    let xa = Axis::fit([0.0, story.end_time_s].into_iter(), false, true);
    let ya = Axis::fit(path.iter().map(|p| p.1), false, false);
    let caption = format!("diameter of particle {} against time", h.id);
    let mut chart = framed_chart(
        area,
        &caption,
        (&xa, "time t (s)"),
        (&ya, "diameter d (μm)"),
        size.dpi,
        &frame(),
    )?;
    let line_w = px(1.0).round().max(1.0) as u32;
    let r = px(2.5).round().max(2.0) as i32;
    chart.draw_series(std::iter::once(PathElement::new(
        path,
        BLACK.stroke_width(line_w + 1),
    )))?;
    let label = TextStyle::from((FONT, px(10.0)).into_font().style(FontStyle::Bold))
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    let mut placed = Labels::new(px(10.0));
    for (n, m) in h.merges.iter().enumerate() {
        let at = (m.time_s, m.diameter_after_m * 1e6);
        let text = (n + 1).to_string();
        let off = placed.place(chart.backend_coord(&at), &text, r + 3);
        chart.draw_series(std::iter::once(
            EmptyElement::at(at)
                + Circle::new((0, 0), r + 3, RGBColor(200, 0, 0).stroke_width(line_w + 1))
                + Text::new(text, off, label.clone()),
        ))?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    story: &Story,
    t: Option<&Trajectories>,
    size: &PictureSize,
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let h = &story.history;
    let title = format!(
        "Growth of particle {}: {:.3} μm → {:.3} μm, {} merge{} ({} initial particles absorbed in all)",
        h.id,
        h.initial_diameter_m * 1e6,
        h.final_diameter_m * 1e6,
        h.merges.len(),
        if h.merges.len() == 1 { "" } else { "s" },
        h.absorbed_total
    );
    let root = root.titled(&title, (FONT, pt(size.dpi, 12.0)).into_font())?;
    match t {
        Some(t) => {
            let (w, _) = root.dim_in_pixel();
            let (left, right) = root.split_horizontally(w * 11 / 20);
            draw_trajectories(&left, story, t, size)?;
            draw_diameter(&right, story, size)?;
        }
        None => draw_diameter(&root, story, size)?,
    }
    root.present()?;
    Ok(())
}

fn with_suffix(prefix: &Path, suffix: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Draws `<prefix>_story.svg` and `<prefix>_story.png`: the trajectories (when
/// recorded) and the diameter against time.
pub fn draw_story(
    story: &Story,
    t: Option<&Trajectories>,
    prefix: &Path,
    size: &PictureSize,
) -> Result<Vec<PathBuf>, String> {
    register_font();
    let panels = if t.is_some() { 2.0 } else { 1.0 };
    let px = (
        (size.panel_in.0 * panels * size.dpi).round() as u32,
        (size.panel_in.1 * size.dpi + pt(size.dpi, 12.0) * 2.0).round() as u32,
    );
    let svg = with_suffix(prefix, "_story.svg");
    let png = with_suffix(prefix, "_story.png");
    draw(
        SVGBackend::new(&svg, px).into_drawing_area(),
        story,
        t,
        size,
    )
    .map_err(|e| format!("cannot draw {}: {e}", svg.display()))?;
    draw(
        Kerned(BitMapBackend::new(&png, px)).into_drawing_area(),
        story,
        t,
        size,
    )
    .map_err(|e| format!("cannot draw {}: {e}", png.display()))?;
    Ok(vec![svg, png])
}

#[cfg(test)]
mod tests {
    use super::Labels;

    #[test]
    fn merge_labels_at_one_point_do_not_cover_each_other() {
        let mut labels = Labels::new(14.0);
        // Six merges at (nearly) one place, as a burst of merges is drawn.
        for k in 0..6 {
            labels.place((200 + k % 2, 150), &format!("{}", 10 + k), 6);
        }
        let b = &labels.boxes;
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                let apart =
                    b[i].2 <= b[j].0 || b[j].2 <= b[i].0 || b[i].3 <= b[j].1 || b[j].3 <= b[i].1;
                assert!(apart, "labels {i} and {j} overlap: {:?} {:?}", b[i], b[j]);
            }
        }
    }
}
