//! Per-frame labels (`labels.csv`, DESIGN.md §3, §5) and import of YOLO-format label files.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::DataError;

/// Label of one RGB frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// Frame timestamp, microseconds.
    pub t_us: i64,
    /// Frame index in the recording (0-based, in file order).
    pub frame: u32,
    /// Whether a person is visible.
    pub present: bool,
    /// (x1, y1, x2, y2), each divided by image width/height, in [0, 1]; zeros when absent.
    pub bbox: [f32; 4],
}

impl Label {
    /// Checks the box: finite, in [0, 1], x1 <= x2, y1 <= y2.
    pub fn validate(&self) -> Result<(), String> {
        let b = self.bbox;
        if b.iter().any(|v| !v.is_finite() || *v < 0.0 || *v > 1.0) {
            return Err(format!("box {b:?}: expected coordinates in [0, 1]"));
        }
        if b[0] > b[2] || b[1] > b[3] {
            return Err(format!("box {b:?}: expected x1 <= x2 and y1 <= y2"));
        }
        Ok(())
    }
}

/// Parses one YOLO label file (`class cx cy w h` per line, normalised) and returns the largest box
/// of class `person_class` as (x1, y1, x2, y2), or `None` when the file has no such box.
///
/// A box that extends past the image is clipped to [0, 1] (YOLO tools emit such boxes at the image
/// border); a line that is not five numbers, or a negative size, is an error naming file and line.
pub fn parse_yolo(
    path: &Path,
    text: &str,
    person_class: u32,
) -> Result<Option<[f32; 4]>, DataError> {
    let mut best: Option<([f32; 4], f32)> = None;
    for (i, line) in text.lines().enumerate() {
        let line_no = i as u64 + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 5 {
            return Err(DataError::parse(
                path,
                line_no,
                format!("{line:?}: expected `class cx cy w h`"),
            ));
        }
        let class: u32 = fields[0].parse().map_err(|_| {
            DataError::parse(
                path,
                line_no,
                format!("class {:?}: expected an integer", fields[0]),
            )
        })?;
        let mut v = [0f32; 4];
        for k in 0..4 {
            v[k] = fields[k + 1]
                .parse::<f32>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    DataError::parse(
                        path,
                        line_no,
                        format!("{:?}: expected a finite number", fields[k + 1]),
                    )
                })?;
        }
        if v[2] < 0.0 || v[3] < 0.0 {
            return Err(DataError::parse(
                path,
                line_no,
                format!("box size {} x {}: expected w, h >= 0", v[2], v[3]),
            ));
        }
        if class != person_class {
            continue;
        }
        let b = [
            (v[0] - v[2] / 2.0).clamp(0.0, 1.0),
            (v[1] - v[3] / 2.0).clamp(0.0, 1.0),
            (v[0] + v[2] / 2.0).clamp(0.0, 1.0),
            (v[1] + v[3] / 2.0).clamp(0.0, 1.0),
        ];
        let area = (b[2] - b[0]) * (b[3] - b[1]);
        if best.is_none_or(|(_, a)| area > a) {
            best = Some((b, area));
        }
    }
    Ok(best.map(|(b, _)| b))
}

/// Builds labels from a folder of YOLO label files, one per frame, named by frame index
/// (`<n>.txt` or any name ending in the frame number before `.txt`, e.g. `frame_000012.txt`).
/// `frames` gives (t_us, frame index) of every RGB frame of the recording; a frame without a file,
/// or whose file has no person box, is labelled absent.
pub fn import_yolo(
    dir: &Path,
    frames: &[(i64, u32)],
    person_class: u32,
) -> Result<Vec<Label>, DataError> {
    let mut by_frame = std::collections::HashMap::new();
    let entries = std::fs::read_dir(dir).map_err(|e| DataError::io(dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| DataError::io(dir, e))?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("txt") {
            continue;
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let digits: String = stem
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_digit())
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        let Ok(n) = digits.parse::<u32>() else {
            continue;
        };
        by_frame.insert(n, path);
    }
    let mut out = Vec::with_capacity(frames.len());
    for &(t_us, frame) in frames {
        let bbox = match by_frame.get(&frame) {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| DataError::io(p, e))?;
                parse_yolo(p, &text, person_class)?
            }
            None => None,
        };
        out.push(Label {
            t_us,
            frame,
            present: bbox.is_some(),
            bbox: bbox.unwrap_or([0.0; 4]),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yolo_picks_largest_person_box_and_converts_centre_size() {
        let p = Path::new("f.txt");
        let text = "2 0.5 0.5 0.9 0.9\n0 0.25 0.5 0.1 0.2\n0 0.6 0.4 0.2 0.4\n";
        let b = parse_yolo(p, text, 0).unwrap().unwrap();
        let want = [0.5, 0.2, 0.7, 0.6];
        for k in 0..4 {
            assert!((b[k] - want[k]).abs() < 1e-6, "{b:?}");
        }
        assert_eq!(parse_yolo(p, "2 0.5 0.5 0.1 0.1\n", 0).unwrap(), None);
    }

    #[test]
    fn yolo_box_past_the_border_is_clipped_into_unit_square() {
        let b = parse_yolo(Path::new("f.txt"), "0 0.95 0.5 0.2 0.2", 0)
            .unwrap()
            .unwrap();
        assert!(
            (b[2] - 1.0).abs() < 1e-6 && (b[0] - 0.85).abs() < 1e-6,
            "{b:?}"
        );
        let l = Label {
            t_us: 0,
            frame: 0,
            present: true,
            bbox: b,
        };
        assert!(l.validate().is_ok());
    }

    #[test]
    fn yolo_bad_line_names_file_and_line() {
        let e = parse_yolo(
            Path::new("f7.txt"),
            "0 0.5 0.5 0.1 0.1\n0 0.5 x 0.1 0.1\n",
            0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("f7.txt:2"), "{e}");
    }

    #[test]
    fn import_labels_frames_without_file_absent() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("frame_000001.txt"), "0 0.5 0.5 0.2 0.4\n").unwrap();
        let labels = import_yolo(d.path(), &[(0, 0), (33333, 1)], 0).unwrap();
        assert!(!labels[0].present && labels[1].present);
        assert!((labels[1].bbox[1] - 0.3).abs() < 1e-6);
    }
}
