//! A simulated episode's trace (`brids episode --trace`, read by
//! [`crate::viewer::trace`]) as one trajectory: what a camera would have seen of it (the
//! first beetle's pose, the robots' poses and pumps at every control step; the beetle's
//! hidden state is not kept). The trace does not say its preset: the caller names it.

use super::short_name;
use crate::LabError;
use crate::model::obs::DataSet;
use crate::model::sim_data::frames_obs;
use std::path::Path;

/// Whether `line` (the first of a file) is a trace's header.
pub fn is_trace_header(line: &str) -> bool {
    line.starts_with("time_s,iteration,phase,")
}

/// Reads the trace at `path` as episode 1 of preset `experiment`.
pub fn read_trace(path: &Path, experiment: &str) -> Result<DataSet, LabError> {
    let trajectory = crate::viewer::trace::read_trace_csv(path)?;
    Ok(DataSet {
        name: short_name(path),
        source: path.to_path_buf(),
        imported: false,
        episodes: Vec::new(),
        trajectories: vec![frames_obs(experiment, None, 1, &trajectory)],
    })
}

#[cfg(test)]
mod tests {
    use crate::model::data::read_data;

    #[test]
    fn a_trace_is_what_the_camera_would_have_seen() {
        // One robot and one beetle, two frames 0.1 s apart; headings in degrees in the
        // trace, radians in the poses (90° = π/2).
        let text = "time_s,iteration,phase,r0_x_cm,r0_y_cm,r0_heading_deg,r0_pump,b0_x_cm,b0_y_cm,b0_heading_deg,b0_state,b0_fear,b0_adaptation\n\
            0.00,0,start,50.0,40.0,90.0,0,20.0,20.0,0.0,hidden,0.0000,0.0000\n\
            0.10,1,spray,51.0,40.0,90.0,1,20.5,20.0,0.0,follow,0.0000,0.0000\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        std::fs::write(&path, text).unwrap();
        let ds = read_data(&path, Some("B")).unwrap();
        let t = &ds.trajectories[0];
        assert_eq!(
            (t.experiment.as_str(), t.episode, t.samples.len()),
            ("B", 1, 2)
        );
        let s = &t.samples[1];
        assert!((s.t_s - 0.1).abs() < 1e-12);
        assert_eq!(s.pumps_on, [true]);
        let b = s.beetle.unwrap();
        assert!((b.pos.x - 20.5).abs() < 1e-9 && (b.pos.y - 20.0).abs() < 1e-9);
        let r = s.robots[0].unwrap();
        assert!(
            (r.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-6,
            "{r:?}"
        );
        // Unnamed, it is refused; a bad cell names its line and column.
        let e = read_data(&path, None).unwrap_err().to_string();
        assert!(
            e.contains("t.csv: experiment: a pose file or trace does not say"),
            "{e}"
        );
        std::fs::write(&path, text.replace("20.5", "x")).unwrap();
        let e = read_data(&path, Some("B")).unwrap_err().to_string();
        assert!(e.contains("t.csv:3: column `b0_x_cm`"), "{e}");
    }
}
