//! The CSV streams of a recording (DESIGN.md §5): `radar.csv`, `altimeter.csv`, `labels.csv`.
//!
//! Readers check the header (columns may come in any order; extra columns are ignored; a missing
//! one is an error), parse every field (a non-number is an error naming file, line and column) and
//! require non-decreasing `t_us` (an out-of-order row is an error naming its line). Lines are
//! 1-based with the header on line 1.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use uavsafe_sensors::Detection;

use crate::error::DataError;
use crate::label::Label;

/// Columns of `radar.csv`.
pub const RADAR_COLUMNS: [&str; 6] = [
    "t_us",
    "frame",
    "range_m",
    "azimuth_rad",
    "doppler_mps",
    "snr_db",
];
/// Columns of `altimeter.csv`.
pub const ALTIMETER_COLUMNS: [&str; 2] = ["t_us", "height_m"];
/// Columns of `labels.csv`.
pub const LABEL_COLUMNS: [&str; 7] = ["t_us", "frame", "present", "x1", "y1", "x2", "y2"];

/// One altimeter sample: height of the body origin (camera) above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeSample {
    /// Time in microseconds.
    pub t_us: i64,
    /// Height above the floor, metres.
    pub height_m: f32,
}

/// A CSV file read row by row with named, validated columns.
pub struct CsvRows<const N: usize> {
    path: PathBuf,
    reader: csv::Reader<BufReader<File>>,
    index: [usize; N],
    names: [&'static str; N],
    header: csv::StringRecord,
    record: csv::StringRecord,
    last_t: Option<i64>,
    first_t: Option<i64>,
}

impl<const N: usize> CsvRows<N> {
    /// Opens `path` and maps the `names` columns (the first must be `t_us`).
    pub fn open(path: &Path, names: [&'static str; N]) -> Result<Self, DataError> {
        let file = File::open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => DataError::Missing {
                path: path.to_path_buf(),
                what: "CSV stream",
            },
            _ => DataError::io(path, e),
        })?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(BufReader::new(file));
        let header = reader
            .headers()
            .map_err(|e| DataError::parse(path, 1, format!("header: {e}")))?
            .clone();
        let mut index = [0usize; N];
        for (k, name) in names.iter().enumerate() {
            index[k] = header.iter().position(|h| h == *name).ok_or_else(|| {
                DataError::parse(
                    path,
                    1,
                    format!(
                        "header {:?} has no column `{name}`; expected columns {}",
                        header.iter().collect::<Vec<_>>(),
                        names.join(",")
                    ),
                )
            })?;
        }
        Ok(CsvRows {
            path: path.to_path_buf(),
            reader,
            index,
            names,
            header,
            record: csv::StringRecord::new(),
            last_t: None,
            first_t: None,
        })
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads the next row and returns its line; `Ok(None)` at the end. Fields are then read with
    /// [`CsvRows::str`], [`CsvRows::field`] and [`CsvRows::finite`] by their position in `names`.
    pub fn next_row(&mut self) -> Result<Option<u64>, DataError> {
        let more = self.reader.read_record(&mut self.record).map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            DataError::parse(&self.path, line, e.to_string())
        })?;
        if !more {
            return Ok(None);
        }
        let line = self.record.position().map(|p| p.line()).unwrap_or(0);
        for k in 0..N {
            if self.record.get(self.index[k]).is_none() {
                return Err(DataError::parse(
                    &self.path,
                    line,
                    format!(
                        "row has {} fields, no value for column `{}`",
                        self.record.len(),
                        self.names[k]
                    ),
                ));
            }
        }
        Ok(Some(line))
    }

    /// Field `k` of the current row as text.
    pub fn str(&self, k: usize) -> &str {
        self.record.get(self.index[k]).unwrap_or("")
    }

    /// Parses field `k` of the current row (on `line`) as `T`.
    pub fn field<T: FromStr>(&self, line: u64, k: usize) -> Result<T, DataError> {
        let v = self.str(k);
        v.parse::<T>().map_err(|_| {
            DataError::parse(
                &self.path,
                line,
                format!(
                    "column `{}` = {:?}: expected a {}",
                    self.names[k],
                    v,
                    std::any::type_name::<T>()
                ),
            )
        })
    }

    /// Parses field `k` as a finite `f32`.
    pub fn finite(&self, line: u64, k: usize) -> Result<f32, DataError> {
        let v: f32 = self.field(line, k)?;
        if !v.is_finite() {
            return Err(DataError::parse(
                &self.path,
                line,
                format!("column `{}` = {v}: expected a finite number", self.names[k]),
            ));
        }
        Ok(v)
    }

    /// Header position of the optional column `name` (`None`: the file has no such column); read
    /// its values with [`CsvRows::finite_in`].
    pub fn optional_column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Parses the field at header position `col` (from [`CsvRows::optional_column`]) of the current
    /// row (on `line`) as a finite `f64`; a missing value is an error.
    pub fn finite_in(&self, line: u64, col: usize) -> Result<f64, DataError> {
        let name = self.header.get(col).unwrap_or("?");
        let Some(v) = self.record.get(col) else {
            return Err(DataError::parse(
                &self.path,
                line,
                format!(
                    "row has {} fields, no value for column `{name}`",
                    self.record.len()
                ),
            ));
        };
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(DataError::parse(
                &self.path,
                line,
                format!("column `{name}` = {v:?}: expected a finite number"),
            )),
        }
    }

    /// Checks that `t` does not go back in time from the previous row, and that the file's time
    /// span (from its first row) fits in i64 µs, so that any two times of the file can be
    /// subtracted without wrapping.
    pub fn check_time(&mut self, line: u64, t: i64) -> Result<(), DataError> {
        let first = *self.first_t.get_or_insert(t);
        if t.checked_sub(first).is_none() {
            return Err(DataError::parse(
                &self.path,
                line,
                format!(
                    "t_us = {t} is too far from the first row's {first}: expected a time span of \
                     at most {} µs",
                    i64::MAX
                ),
            ));
        }
        if let Some(prev) = self.last_t
            && t < prev
        {
            return Err(DataError::parse(
                &self.path,
                line,
                format!(
                    "t_us = {t} is before the previous row's {prev}: expected non-decreasing time"
                ),
            ));
        }
        self.last_t = Some(t);
        Ok(())
    }
}

/// Streaming reader of `radar.csv`.
pub struct RadarReader(CsvRows<6>);

impl RadarReader {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self, DataError> {
        Ok(RadarReader(CsvRows::open(path, RADAR_COLUMNS)?))
    }
}

impl Iterator for RadarReader {
    type Item = Result<Detection, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        let r = &mut self.0;
        let parse = |r: &mut CsvRows<6>| -> Result<Option<Detection>, DataError> {
            let Some(line) = r.next_row()? else {
                return Ok(None);
            };
            let d = Detection {
                t_us: r.field(line, 0)?,
                frame: r.field(line, 1)?,
                range_m: r.finite(line, 2)?,
                azimuth_rad: r.finite(line, 3)?,
                doppler_mps: r.finite(line, 4)?,
                snr_db: r.finite(line, 5)?,
            };
            if d.range_m < 0.0 {
                return Err(DataError::parse(
                    r.path(),
                    line,
                    format!("range_m = {}: expected a range >= 0", d.range_m),
                ));
            }
            r.check_time(line, d.t_us)?;
            Ok(Some(d))
        };
        parse(r).transpose()
    }
}

/// Streaming reader of `altimeter.csv`.
pub struct AltimeterReader(CsvRows<2>);

impl AltimeterReader {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self, DataError> {
        Ok(AltimeterReader(CsvRows::open(path, ALTIMETER_COLUMNS)?))
    }
}

impl Iterator for AltimeterReader {
    type Item = Result<AltitudeSample, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        let parse = |r: &mut CsvRows<2>| -> Result<Option<AltitudeSample>, DataError> {
            let Some(line) = r.next_row()? else {
                return Ok(None);
            };
            let s = AltitudeSample {
                t_us: r.field(line, 0)?,
                height_m: r.finite(line, 1)?,
            };
            r.check_time(line, s.t_us)?;
            Ok(Some(s))
        };
        parse(&mut self.0).transpose()
    }
}

/// Streaming reader of `labels.csv`.
pub struct LabelReader(CsvRows<7>);

impl LabelReader {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self, DataError> {
        Ok(LabelReader(CsvRows::open(path, LABEL_COLUMNS)?))
    }
}

impl Iterator for LabelReader {
    type Item = Result<Label, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        let parse = |r: &mut CsvRows<7>| -> Result<Option<Label>, DataError> {
            let Some(line) = r.next_row()? else {
                return Ok(None);
            };
            let present = match r.str(2) {
                "1" | "true" => true,
                "0" | "false" => false,
                other => {
                    return Err(DataError::parse(
                        r.path(),
                        line,
                        format!("column `present` = {other:?}: expected 0 or 1"),
                    ));
                }
            };
            let mut bbox = [0f32; 4];
            for (k, b) in bbox.iter_mut().enumerate() {
                *b = r.finite(line, 3 + k)?;
            }
            let l = Label {
                t_us: r.field(line, 0)?,
                frame: r.field(line, 1)?,
                present,
                bbox,
            };
            l.validate()
                .map_err(|msg| DataError::parse(r.path(), line, msg))?;
            r.check_time(line, l.t_us)?;
            Ok(Some(l))
        };
        parse(&mut self.0).transpose()
    }
}

/// Reads a whole `radar.csv`.
pub fn read_radar(path: &Path) -> Result<Vec<Detection>, DataError> {
    RadarReader::open(path)?.collect()
}

/// Reads a whole `altimeter.csv`.
pub fn read_altimeter(path: &Path) -> Result<Vec<AltitudeSample>, DataError> {
    AltimeterReader::open(path)?.collect()
}

/// Reads a whole `labels.csv`.
pub fn read_labels(path: &Path) -> Result<Vec<Label>, DataError> {
    LabelReader::open(path)?.collect()
}

/// A buffered CSV writer that writes the header on creation.
pub struct CsvWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl CsvWriter {
    /// Creates `path` and writes the header `columns`.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self, DataError> {
        let file = File::create(path).map_err(|e| DataError::io(path, e))?;
        let mut w = CsvWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        };
        w.line(format_args!("{}", columns.join(",")))?;
        Ok(w)
    }

    /// Writes one line (a newline is appended).
    pub fn line(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), DataError> {
        self.out
            .write_fmt(args)
            .and_then(|_| self.out.write_all(b"\n"))
            .map_err(|e| DataError::io(&self.path, e))
    }

    /// Writes one detection row.
    pub fn detection(&mut self, d: &Detection) -> Result<(), DataError> {
        self.line(format_args!(
            "{},{},{},{},{},{}",
            d.t_us, d.frame, d.range_m, d.azimuth_rad, d.doppler_mps, d.snr_db
        ))
    }

    /// Writes one altimeter row.
    pub fn altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), DataError> {
        self.line(format_args!("{t_us},{height_m}"))
    }

    /// Writes one label row.
    pub fn label(&mut self, l: &Label) -> Result<(), DataError> {
        let b = l.bbox;
        self.line(format_args!(
            "{},{},{},{},{},{},{}",
            l.t_us, l.frame, l.present as u8, b[0], b[1], b[2], b[3]
        ))
    }

    /// Flushes and closes the file, syncing it to disk.
    pub fn finish(self) -> Result<(), DataError> {
        let file = self
            .out
            .into_inner()
            .map_err(|e| DataError::io(&self.path, e.into_error()))?;
        file.sync_all().map_err(|e| DataError::io(&self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn columns_in_any_order_and_extra_columns() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "altimeter.csv",
            "note,height_m,t_us\nx,1.5,100\ny,1.75,200\n",
        );
        let s = read_altimeter(&p).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[1].t_us, s[1].height_m), (200, 1.75));
    }

    #[test]
    fn missing_column_names_file_line_and_column() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "radar.csv",
            "t_us,frame,range_m,azimuth_rad,snr_db\n1,0,2,0,10\n",
        );
        let e = read_radar(&p).unwrap_err().to_string();
        assert!(
            e.contains("radar.csv:1") && e.contains("doppler_mps"),
            "{e}"
        );
    }

    #[test]
    fn non_number_names_file_and_line() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), "altimeter.csv", "t_us,height_m\n0,1.0\n10,abc\n");
        let e = read_altimeter(&p).unwrap_err().to_string();
        assert!(
            e.contains("altimeter.csv:3") && e.contains("height_m"),
            "{e}"
        );
        let p = write(d.path(), "a2.csv", "t_us,height_m\n0,NaN\n");
        let e = read_altimeter(&p).unwrap_err().to_string();
        assert!(e.contains("a2.csv:2") && e.contains("finite"), "{e}");
    }

    #[test]
    fn out_of_order_time_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), "altimeter.csv", "t_us,height_m\n100,1\n50,1\n");
        let e = read_altimeter(&p).unwrap_err().to_string();
        assert!(
            e.contains("altimeter.csv:3") && e.contains("non-decreasing"),
            "{e}"
        );
    }

    #[test]
    fn box_outside_unit_square_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "labels.csv",
            "t_us,frame,present,x1,y1,x2,y2\n0,0,1,0.1,0.2,0.5,0.6\n33333,1,1,0.1,0.2,1.5,0.6\n",
        );
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains("labels.csv:3") && e.contains("[0, 1]"), "{e}");
    }

    #[test]
    fn writer_reader_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("radar.csv");
        let det = Detection {
            t_us: 33333,
            frame: 1,
            range_m: 3.25,
            azimuth_rad: -0.1,
            doppler_mps: 0.48,
            snr_db: 17.5,
        };
        let mut w = CsvWriter::create(&p, &RADAR_COLUMNS).unwrap();
        w.detection(&det).unwrap();
        w.finish().unwrap();
        assert_eq!(read_radar(&p).unwrap(), vec![det]);
    }
}
