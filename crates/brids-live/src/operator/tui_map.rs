//! The terminal console's map: the platform as a grid of cells (each twice as tall as
//! it is wide, like a terminal's), with the arena's inner walls, restricted zones,
//! goal and the beetle's sub-goal, the robots (their id's last digit), their action
//! points (`+`, `x` when the chosen point was replaced) and the beetle as an arrow
//! pointing along its heading. A stale pose is drawn red.

use super::view::{ConsoleView, Seen};
use brids_env::Arena;
use brids_geom::{Vec2, sector8};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::{Block, Widget};

/// The beetle's arrow for each heading sector (sector 0 points along +x).
const ARROWS: [&str; 8] = ["→", "↗", "↑", "↖", "←", "↙", "↓", "↘"];

/// Platform centimetres onto the cells of `inner`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Grid {
    /// The cells.
    pub inner: Rect,
    /// The platform, cm.
    pub width_cm: f64,
    /// The platform, cm.
    pub height_cm: f64,
}

impl Grid {
    /// The cell holding `p` (screen x, y), clamped to the grid: a robot off the
    /// platform shows on its edge.
    pub fn cell(&self, p: Vec2) -> (u16, u16) {
        let (w, h) = (f64::from(self.inner.width), f64::from(self.inner.height));
        let col = (p.x / self.width_cm * w).floor().clamp(0.0, w - 1.0);
        let row = (p.y / self.height_cm * h).floor().clamp(0.0, h - 1.0);
        (
            self.inner.x + col as u16,
            self.inner.y + (h - 1.0 - row) as u16,
        )
    }

    /// The platform point at the centre of screen cell (x, y).
    fn centre(&self, x: u16, y: u16) -> Vec2 {
        let (w, h) = (f64::from(self.inner.width), f64::from(self.inner.height));
        let col = f64::from(x - self.inner.x) + 0.5;
        let row = h - f64::from(y - self.inner.y) - 0.5;
        Vec2::new(col / w * self.width_cm, row / h * self.height_cm)
    }

    fn cells(&self) -> impl Iterator<Item = (u16, u16)> + '_ {
        let r = self.inner;
        (r.y..r.y + r.height).flat_map(move |y| (r.x..r.x + r.width).map(move |x| (x, y)))
    }
}

/// The largest grid, in cells (columns, rows), that fits `cols` × `rows` and keeps the
/// platform's shape with cells twice as tall as wide; at least 1 × 1.
pub(crate) fn fit(width_cm: f64, height_cm: f64, cols: u16, rows: u16) -> (u16, u16) {
    if !(width_cm > 0.0 && height_cm > 0.0) || cols == 0 || rows == 0 {
        return (cols.max(1), rows.max(1));
    }
    // cm per column; a row is two columns tall.
    let cm = (width_cm / f64::from(cols)).max(height_cm / (2.0 * f64::from(rows)));
    let c = (width_cm / cm).round().clamp(1.0, f64::from(cols));
    let r = (height_cm / (2.0 * cm)).round().clamp(1.0, f64::from(rows));
    (c as u16, r as u16)
}

/// The map widget: a bordered block around the grid.
pub(crate) struct MapWidget<'a> {
    pub view: &'a ConsoleView,
    pub arena: Option<&'a Arena>,
}

impl Widget for MapWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let v = self.view;
        let title = format!(
            " map {:.0} × {:.0} cm ",
            v.arena_width_cm, v.arena_height_cm
        );
        let block = Block::bordered().title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        if inner.width == 0 || inner.height == 0 {
            return;
        }
        let grid = Grid {
            inner,
            width_cm: v.arena_width_cm,
            height_cm: v.arena_height_cm,
        };
        if let Some(arena) = self.arena {
            draw_arena(&grid, arena, buf);
        }
        draw_bodies(&grid, v, buf);
    }
}

fn draw_arena(grid: &Grid, arena: &Arena, buf: &mut Buffer) {
    let dim = |c: Color| Style::default().fg(c).add_modifier(Modifier::DIM);
    for (x, y) in grid.cells() {
        let p = grid.centre(x, y);
        if arena.in_restricted(p) {
            buf.set_string(x, y, "░", dim(Color::Red));
        } else if arena.in_goal(p) {
            buf.set_string(x, y, "·", dim(Color::Green));
        }
    }
    let (w, h) = (grid.width_cm, grid.height_cm);
    let on_edge = |a: Vec2, b: Vec2| {
        let same =
            |f: fn(Vec2) -> f64, at: f64| (f(a) - at).abs() < 1e-9 && (f(b) - at).abs() < 1e-9;
        same(|p| p.x, 0.0) || same(|p| p.x, w) || same(|p| p.y, 0.0) || same(|p| p.y, h)
    };
    // Sample each inner wall at a quarter of the smaller cell side.
    let step = (w / f64::from(grid.inner.width)).min(h / f64::from(grid.inner.height)) / 4.0;
    for s in arena.walls().iter().filter(|s| !on_edge(s.a, s.b)) {
        let n = ((s.b - s.a).norm() / step).ceil().max(1.0) as usize;
        for i in 0..=n {
            let p = s.a + (s.b - s.a) * (i as f64 / n as f64);
            let (x, y) = grid.cell(p);
            buf.set_string(x, y, "#", Style::default().fg(Color::White));
        }
    }
}

fn draw_bodies(grid: &Grid, v: &ConsoleView, buf: &mut Buffer) {
    let style = |c: Color, stale: bool| {
        let c = if stale { Color::Red } else { c };
        Style::default().fg(c).add_modifier(Modifier::BOLD)
    };
    if let Some(s) = v.subgoal {
        let (x, y) = grid.cell(s.at_cm);
        buf.set_string(x, y, "*", Style::default().fg(Color::Magenta));
    }
    for r in &v.robots {
        if let Some(t) = r.target {
            let (x, y) = grid.cell(t.point);
            let mark = if t.clamped { "x" } else { "+" };
            buf.set_string(x, y, mark, Style::default().fg(Color::Green));
        }
    }
    for r in &v.robots {
        if let Some(s) = r.pose {
            let (x, y) = grid.cell(s.position());
            let digit = (r.id % 10).to_string();
            buf.set_string(x, y, digit, style(Color::Cyan, s.stale));
        }
    }
    if let Some(Seen { pose, stale, .. }) = v.beetle_pose {
        let (x, y) = grid.cell(Vec2::new(pose.x_cm, pose.y_cm));
        let arrow = ARROWS[sector8(pose.heading_rad)];
        buf.set_string(x, y, arrow, style(Color::Yellow, stale));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_of_hand_placed_points() {
        // 120 × 90 cm on 48 × 18 cells: 2.5 cm per column, 5 cm per row.
        let grid = Grid {
            inner: Rect::new(1, 2, 48, 18),
            width_cm: 120.0,
            height_cm: 90.0,
        };
        // (40, 20): column 40 / 2.5 = 16, row 20 / 5 = 4 from the bottom = 13 from the top.
        assert_eq!(grid.cell(Vec2::new(40.0, 20.0)), (1 + 16, 2 + 13));
        // The corners, and a point off the platform clamped to the edge.
        assert_eq!(grid.cell(Vec2::new(0.0, 0.0)), (1, 2 + 17));
        assert_eq!(grid.cell(Vec2::new(120.0, 90.0)), (1 + 47, 2));
        assert_eq!(grid.cell(Vec2::new(-5.0, 45.0)), (1, 2 + 8));
        // The centre of the top-left cell: (1.25, 87.5).
        assert_eq!(grid.centre(1, 2), Vec2::new(1.25, 87.5));
    }

    #[test]
    fn the_grid_keeps_the_platforms_shape() {
        // 120 × 90 in 60 × 18: cm per column = max(120/60, 90/36) = 2.5 → 48 × 18.
        assert_eq!(fit(120.0, 90.0, 60, 18), (48, 18));
        // In 48 × 40: max(2.5, 90/80) = 2.5 → 48 × 18.
        assert_eq!(fit(120.0, 90.0, 48, 40), (48, 18));
        assert_eq!(fit(0.0, 90.0, 10, 5), (10, 5));
    }
}
