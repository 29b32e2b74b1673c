//! Frames of the arena: the lab's SVG frame (brids-lab's `snapshot_svg`, the episode
//! picture's glyphs) rasterised with resvg, and a text frame for `render_mode="ansi"`.

use crate::core::EnvCore;
use brids_env::Status;
use brids_lab::viewer::snapshot_svg::snapshot_svg;

/// The SVG frame of `env` now, `width_px` wide.
pub fn svg(env: &EnvCore, width_px: u32) -> Result<String, String> {
    let obs = env
        .observation()
        .ok_or_else(|| "call reset before render".to_string())?;
    // The robots blow during the iteration just run, unless the episode is over.
    let spraying = env.last_step().is_some() && env.status().is_running();
    Ok(snapshot_svg(
        env.world().env().arena(),
        &obs.now,
        spraying,
        f64::from(width_px),
    ))
}

/// The frame as RGB rows: (height, width, bytes of height × width × 3).
pub fn rgb(env: &EnvCore, width_px: u32) -> Result<(usize, usize, Vec<u8>), String> {
    let text = svg(env, width_px)?;
    let tree = resvg::usvg::Tree::from_str(&text, &resvg::usvg::Options::default())
        .map_err(|e| format!("the frame's SVG did not parse: {e}"))?;
    let size = tree.size().to_int_size();
    let (w, h) = (size.width(), size.height());
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(w, h).ok_or_else(|| format!("no {w}×{h} frame"))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    // The background is opaque white, so the premultiplied RGBA is plain RGB.
    let rgb = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((h as usize, w as usize, rgb))
}

/// A few lines of text: time, iteration, status, the target beetle and every robot.
pub fn ansi(env: &EnvCore) -> String {
    let Some(obs) = env.observation() else {
        return "brids: not reset\n".to_string();
    };
    let status = match env.status() {
        Status::Running => "running".to_string(),
        s => s
            .end_reason()
            .map_or_else(String::new, |r| r.name().to_string()),
    };
    let mut out = format!(
        "t = {:.1} s  iteration {}  {status}\n",
        obs.now.time_s, obs.iteration
    );
    if let Some(b) = obs.now.target() {
        out.push_str(&format!(
            "beetle ({:.1}, {:.1}) cm heading {:.0}°  field {}  sub-goal ({:.1}, {:.1})\n",
            b.pose.pos.x,
            b.pose.pos.y,
            b.pose.heading_rad.to_degrees(),
            b.field + 1,
            b.subgoal.x,
            b.subgoal.y
        ));
    }
    for (k, r) in obs.now.robots.iter().enumerate() {
        out.push_str(&format!(
            "robot_{k} ({:.1}, {:.1}) cm heading {:.0}°  reward {:+.3}\n",
            r.pos.x,
            r.pos.y,
            r.heading_rad.to_degrees(),
            env.rewards()[k]
        ));
    }
    out
}
