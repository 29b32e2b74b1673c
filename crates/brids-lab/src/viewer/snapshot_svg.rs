//! One instant of an episode as a small picture: the arena, the robots with their plumes
//! while they spray, and the beetles, drawn with the episode picture's own glyphs. What
//! the Python package rasterises for `render_mode="rgb_array"` (docs/PYTHON.md), so that
//! a frame and `brids episode --svg` never disagree on how the arena looks.

use super::draw::{self, Detail, Map, robot_colour};
use crate::plot::Svg;
use brids_env::{Arena, Snapshot};

/// Margin round the platform, px.
const MARGIN_PX: f64 = 4.0;
/// The target beetle's fill (the others are grey).
const TARGET_FILL: &str = "#5b3a1a";

/// The SVG of `now` in `arena`, `width_px` wide (the height follows the platform's
/// aspect); `spraying` draws each robot's odor plume. Shapes only, no text, so that a
/// rasteriser needs no fonts.
pub fn snapshot_svg(arena: &Arena, now: &Snapshot, spraying: bool, width_px: f64) -> String {
    let inner_w = (width_px - 2.0 * MARGIN_PX).max(1.0);
    let inner_h = inner_w * arena.height_cm() / arena.width_cm();
    let height_px = (inner_h + 2.0 * MARGIN_PX).round();
    let map = Map::fit(arena, MARGIN_PX, MARGIN_PX, inner_w, inner_h);
    let mut svg = Svg::new(width_px, height_px, 10);
    svg.rect(0, 0, width_px, height_px)
        .attr("fill", "white")
        .end();
    draw::arena(&mut svg, &map, arena, Detail::Plain);
    if spraying {
        for (k, pose) in now.robots.iter().enumerate() {
            draw::plume(&mut svg, &map, pose, robot_colour(k));
        }
    }
    for (k, pose) in now.robots.iter().enumerate() {
        draw::robot(&mut svg, &map, pose, robot_colour(k), None);
    }
    for (b, beetle) in now.beetles.iter().enumerate().rev() {
        let fill = if b == 0 { TARGET_FILL } else { "#999999" };
        draw::beetle(&mut svg, &map, &beetle.pose, fill);
    }
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_env::BeetleObs;
    use brids_geom::{Pose, Vec2};

    #[test]
    fn a_frame_draws_every_robot_and_the_beetle_without_text() {
        let arena = Arena::v1();
        let now = Snapshot {
            time_s: 0.0,
            beetles: vec![BeetleObs {
                pose: Pose::new(20.0, 20.0, 0.0),
                field: 0,
                subgoal: Vec2::new(60.0, 20.0),
            }],
            robots: vec![Pose::new(40.0, 20.0, 3.1), Pose::new(20.0, 50.0, -1.5)],
        };
        let svg = snapshot_svg(&arena, &now, true, 400.0);
        assert_eq!(svg.matches("class=\"robot\"").count(), 2);
        assert_eq!(svg.matches("class=\"plume\"").count(), 2);
        assert_eq!(svg.matches("class=\"beetle\"").count(), 1);
        assert!(!svg.contains("<text"), "a frame has no text");
        // 400 px wide: the platform's aspect (arena v1) sets the height.
        let h = (392.0 * arena.height_cm() / arena.width_cm() + 8.0).round();
        assert!(svg.contains(&format!("height=\"{h}\"")), "{}", &svg[..200]);
        assert!(!snapshot_svg(&arena, &now, false, 400.0).contains("plume"));
    }
}
