//! Calibration: the pixel → arena cm homography from reference tags at known
//! positions or from the platform's four corners, and writing it into a rig file's
//! `[tracker] calibration` (comments and layout kept); with a printed grid of tags, the
//! lens's radial distortion too (`lens_fit`).

use crate::{Homography, LensDistortion, TagDetector, TagSettings, VisionError};
use image::GrayImage;
use std::path::Path;

/// A fitted homography and how well it fits its points.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibrated {
    /// Pixel → cm.
    pub px_to_cm: Homography,
    /// Root-mean-square residual at the reference points, cm.
    pub rms_cm: f64,
    /// Reference tags used (ids), or empty for corners.
    pub used: Vec<u32>,
    /// The lens, when fitted from a grid ([`from_grid`]); `px_to_cm` then maps
    /// undistorted pixels.
    pub distortion: Option<LensDistortion>,
    /// Root-mean-square residual at the points in pixels (a grid fit only).
    pub rms_px: Option<f64>,
}

/// A reference tag: its id and where its centre lies on the platform, cm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Tag id (tag36h11).
    pub id: u32,
    /// Centre, cm.
    pub x_cm: f64,
    /// Centre, cm.
    pub y_cm: f64,
}

/// A calibration grid for the synthetic camera: `cols × rows` upright tags (ids from
/// `first_id`) spread evenly over a `w × h` cm platform, each `margin_cm` from the edge
/// at the outside, as a scene (tags on e-puck-sized discs) and its reference list.
pub fn grid_scene(
    w_cm: f64,
    h_cm: f64,
    (cols, rows): (u32, u32),
    margin_cm: f64,
    first_id: u32,
) -> (crate::Scene, Vec<Reference>) {
    let at = |k: u32, n: u32, size: f64| {
        margin_cm + (size - 2.0 * margin_cm) * f64::from(k) / f64::from(n.max(2) - 1)
    };
    let refs: Vec<Reference> = (0..rows)
        .flat_map(|j| (0..cols).map(move |i| (i, j)))
        .map(|(i, j)| Reference {
            id: first_id + j * cols + i,
            x_cm: at(i, cols, w_cm),
            y_cm: at(j, rows, h_cm),
        })
        .collect();
    let robots = refs
        .iter()
        .map(|r| (brids_geom::Pose::new(r.x_cm, r.y_cm, 0.0), r.id));
    let (poses, ids): (Vec<_>, Vec<_>) = robots.unzip();
    (
        crate::Scene::from_poses(w_cm, h_cm, &poses, &ids, None),
        refs,
    )
}

/// Writes `refs` as `id,x_cm,y_cm` lines under a header (what [`read_references`]
/// reads).
pub fn references_csv(refs: &[Reference]) -> String {
    let mut s = String::from("id,x_cm,y_cm\n");
    for r in refs {
        s.push_str(&format!("{},{},{}\n", r.id, r.x_cm, r.y_cm));
    }
    s
}

/// Reads `id,x_cm,y_cm` lines (a header line and `#` comments allowed).
pub fn read_references(path: &Path) -> Result<Vec<Reference>, VisionError> {
    let text = std::fs::read_to_string(path).map_err(|e| VisionError::Input {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("id") {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = || VisionError::Input {
            path: path.to_path_buf(),
            message: format!("line {}: {line:?}: expected id,x_cm,y_cm", n + 1),
        };
        if f.len() != 3 {
            return Err(bad());
        }
        let id = f[0].parse().map_err(|_| bad())?;
        let (x_cm, y_cm) = (
            f[1].parse().map_err(|_| bad())?,
            f[2].parse().map_err(|_| bad())?,
        );
        out.push(Reference { id, x_cm, y_cm });
    }
    Ok(out)
}

/// Detects the reference tags in `frame` and fits the homography from their centres
/// (at least four must be seen).
pub fn from_tags(
    frame: &GrayImage,
    refs: &[Reference],
    settings: TagSettings,
) -> Result<Calibrated, VisionError> {
    let mut detector = TagDetector::new(settings)?;
    let found = detector.detect(frame)?;
    let (mut px, mut cm, mut used) = (Vec::new(), Vec::new(), Vec::new());
    for r in refs {
        if let Some(d) = found.iter().find(|d| d.id == r.id) {
            px.push(d.center_px);
            cm.push((r.x_cm, r.y_cm));
            used.push(r.id);
        }
    }
    if px.len() < 4 {
        let seen: Vec<u32> = found.iter().map(|d| d.id).collect();
        return Err(VisionError::Homography(format!(
            "only {} of the {} reference tags were found (tags seen: {seen:?}); at least 4 are needed",
            px.len(),
            refs.len()
        )));
    }
    let h = Homography::fit(&px, &cm)?;
    Ok(Calibrated {
        rms_cm: h.rms_error(&px, &cm),
        px_to_cm: h,
        used,
        distortion: None,
        rms_px: None,
    })
}

/// The arena points of a grid tag: its centre, then (with `tag_side_cm`, the black
/// border's side, tags printed upright: their +x along the arena's +x) its corners in
/// the library's order, bottom-left, bottom-right, top-right, top-left.
fn grid_points(r: &Reference, tag_side_cm: Option<f64>) -> Vec<(f64, f64)> {
    let mut out = vec![(r.x_cm, r.y_cm)];
    if let Some(side) = tag_side_cm {
        let s = 0.5 * side;
        out.extend([(-s, -s), (s, -s), (s, s), (-s, s)].map(|(dx, dy)| (r.x_cm + dx, r.y_cm + dy)));
    }
    out
}

/// Fits the lens's radial distortion (k1, k2; principal point at the image centre)
/// and the homography together from a printed grid of tags at known positions
/// (`refs`), by least squares on the tags' centres and, given `tag_side_cm`, their
/// corners (`lens_fit::fit_lens`). At least 6 grid tags must be seen; spread over the
/// whole picture, since the edges carry the distortion.
pub fn from_grid(
    frame: &GrayImage,
    refs: &[Reference],
    tag_side_cm: Option<f64>,
    settings: TagSettings,
) -> Result<Calibrated, VisionError> {
    if tag_side_cm.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(VisionError::Setting {
            field: "tag side",
            value: format!("{tag_side_cm:?}"),
            message: "must be a positive number of cm",
        });
    }
    let found = TagDetector::new(settings)?.detect(frame)?;
    let (mut px, mut cm, mut used) = (Vec::new(), Vec::new(), Vec::new());
    for r in refs {
        let Some(d) = found.iter().find(|d| d.id == r.id) else {
            continue;
        };
        let seen = std::iter::once(d.center_px).chain(d.corners_px);
        for (p, c) in seen.zip(grid_points(r, tag_side_cm)) {
            px.push(p);
            cm.push(c);
        }
        used.push(r.id);
    }
    if used.len() < 6 {
        let seen: Vec<u32> = found.iter().map(|d| d.id).collect();
        return Err(VisionError::Homography(format!(
            "only {} of the {} grid tags were found (tags seen: {seen:?}); a lens fit needs at least 6",
            used.len(),
            refs.len()
        )));
    }
    let fit = crate::lens_fit::fit_lens(&cm, &px, frame.width(), frame.height())?;
    let map = crate::PixelMap::new(fit.px_to_cm, Some(fit.distortion))?;
    let sq: f64 = px
        .iter()
        .zip(&cm)
        .map(|(&(u, v), &(x, y))| match map.to_cm(u, v) {
            Some((a, b)) => (a - x).powi(2) + (b - y).powi(2),
            None => f64::INFINITY,
        })
        .sum();
    Ok(Calibrated {
        px_to_cm: fit.px_to_cm,
        rms_cm: (sq / px.len() as f64).sqrt(),
        used,
        distortion: Some(fit.distortion),
        rms_px: Some(fit.rms_px),
    })
}

/// The homography taking the platform's corners as seen in pixels — bottom-left,
/// bottom-right, top-right, top-left, i.e. arena (0, 0), (w, 0), (w, h), (0, h) — to cm.
pub fn from_corners(px: [(f64, f64); 4], w_cm: f64, h_cm: f64) -> Result<Calibrated, VisionError> {
    let cm = [(0.0, 0.0), (w_cm, 0.0), (w_cm, h_cm), (0.0, h_cm)];
    let h = Homography::fit(&px, &cm)?;
    Ok(Calibrated {
        rms_cm: h.rms_error(&px, &cm),
        px_to_cm: h,
        used: Vec::new(),
        distortion: None,
        rms_px: None,
    })
}

/// Parses four corners `u,v;u,v;u,v;u,v` (pixels).
pub fn parse_corners(text: &str) -> Result<[(f64, f64); 4], VisionError> {
    let bad = |m: &str| VisionError::Homography(format!("corners {text:?}: {m}"));
    let pts: Vec<(f64, f64)> = text
        .split(';')
        .map(|p| {
            let (u, v) = p.split_once(',').ok_or_else(|| bad("each corner is u,v"))?;
            let u = u.trim().parse::<f64>().map_err(|_| bad("not a number"))?;
            let v = v.trim().parse::<f64>().map_err(|_| bad("not a number"))?;
            Ok((u, v))
        })
        .collect::<Result<_, VisionError>>()?;
    pts.try_into()
        .map_err(|_| bad("expected exactly four corners separated by ';'"))
}

/// Writes `h` as `tracker.calibration.homography` into the rig file at `path`, and
/// `distortion` as `tracker.calibration.distortion = { k1, k2, cx_px, cy_px,
/// radius_px }` (or removes an old one when `None`: the homography was then fitted to
/// raw pixels), keeping everything else as written; atomically (old or new file, never
/// torn).
pub fn write_into_rig(
    path: &Path,
    h: &Homography,
    distortion: Option<&LensDistortion>,
) -> Result<(), VisionError> {
    let fail = |message: String| VisionError::Input {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| fail(e.to_string()))?;
    let mut rows = toml_edit::Array::new();
    for row in h.0 {
        rows.push(row.iter().copied().collect::<toml_edit::Array>());
    }
    let cal = doc
        .get_mut("tracker")
        .and_then(|t| t.get_mut("calibration"))
        .ok_or_else(|| fail("no [tracker] calibration to write the homography into".into()))?;
    let lens = distortion.map(|d| {
        let mut t = toml_edit::InlineTable::new();
        for (k, v) in [
            ("k1", d.k1),
            ("k2", d.k2),
            ("cx_px", d.cx_px),
            ("cy_px", d.cy_px),
            ("radius_px", d.radius_px),
        ] {
            t.insert(k, v.into());
        }
        t
    });
    match cal {
        toml_edit::Item::Table(t) => {
            t.insert("homography", toml_edit::value(rows));
            match lens {
                Some(l) => t.insert("distortion", toml_edit::value(l)),
                None => t.remove("distortion"),
            };
        }
        toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
            t.insert("homography", toml_edit::Value::Array(rows));
            match lens {
                Some(l) => t.insert("distortion", toml_edit::Value::InlineTable(l)),
                None => t.remove("distortion"),
            };
        }
        _ => return Err(fail("tracker.calibration is not a table".into())),
    }
    brids_learn::atomic::write_atomic(path, doc.to_string().as_bytes(), |p, what, source| {
        VisionError::Write {
            path: p,
            source: std::io::Error::new(source.kind(), format!("{what}: {source}")),
        }
    })
}

/// The homography in a rig's calibration, if any.
pub fn rig_homography(cal: &brids_live::Calibration) -> Option<Homography> {
    cal.homography.map(Homography)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_files_are_read_and_bad_lines_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("refs.csv");
        std::fs::write(&p, "id,x_cm,y_cm\n# corners\n20, 6, 6\n21,114,6.5\n").unwrap();
        let r = read_references(&p).unwrap();
        assert_eq!(
            r,
            [
                Reference {
                    id: 20,
                    x_cm: 6.0,
                    y_cm: 6.0
                },
                Reference {
                    id: 21,
                    x_cm: 114.0,
                    y_cm: 6.5
                }
            ]
        );
        std::fs::write(&p, "20,6,6\n21,114\n").unwrap();
        let e = read_references(&p).unwrap_err().to_string();
        assert!(e.contains("refs.csv") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn four_corners_give_the_platform_scale() {
        // The 120 × 90 cm platform seen from (100, 900) bottom-left to (1300, 0)
        // top-right: 10 px per cm, rows down. Pixel (700, 450) → (60, 45) cm.
        let c = parse_corners("100,900; 1300,900; 1300,0; 100,0").unwrap();
        let cal = from_corners(c, 120.0, 90.0).unwrap();
        let (x, y) = cal.px_to_cm.apply(700.0, 450.0).unwrap();
        assert!((x - 60.0).abs() < 1e-9 && (y - 45.0).abs() < 1e-9);
        assert!(cal.rms_cm < 1e-9);
        assert!(parse_corners("1,2;3,4;5,6").is_err());
        assert!(parse_corners("1,2;3,4;5,6;a,8").is_err());
    }
}
