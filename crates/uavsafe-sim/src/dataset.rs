//! `simulate_dataset`: the whole simulated KUL-UAVSAFE (the 30 acquisitions of Table II plus a
//! calibration recording) written as recording folders v1 with `dataset.toml`, acquisitions in
//! parallel, resumable (a recording folder that exists is complete — `RecordingWriter` publishes
//! it only when done — and is skipped).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use uavsafe_data::{
    DatasetEntry, DatasetManifest, Label, RadarSummary, RecordingMeta, RecordingWriter,
};
use uavsafe_sensors::{Detection, Event, Frame, Imu, Trigger};

use crate::acquisition::{self, AcquisitionSpec, AcquisitionStats, Setup, SimConfig};
use crate::calibration;
use crate::condition::Condition;
use crate::error::SimError;
use crate::labels::FrameLabel;
use crate::sink::RecordingSink;
use crate::table;

/// Options of [`simulate_dataset`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Dataset folder (created if missing).
    pub out: PathBuf,
    /// Duration of each acquisition, seconds (paper-like default 20).
    pub duration_s: f64,
    /// Simulate only these acquisitions (names of the table, e.g. `f-aisles-1`); `None` = all 30.
    pub only: Option<Vec<String>>,
    /// Dataset seed; each acquisition's seed is derived from it and its name.
    pub seed: u64,
    /// Conditions applied to every acquisition.
    pub conditions: Vec<Condition>,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
    /// Also write the calibration recording `calibration/` (and `calibration/reflector.csv`).
    pub calibration: bool,
    /// Seconds the calibration reflector stays at each spot (4 heights × 6 spots).
    pub calibration_hold_s: f64,
    /// Sensor models.
    pub config: SimConfig,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            out: PathBuf::from("dataset"),
            duration_s: 20.0,
            only: None,
            seed: 0,
            conditions: Vec::new(),
            threads: 0,
            calibration: true,
            calibration_hold_s: 1.0,
            config: SimConfig::default(),
        }
    }
}

/// Progress reports of [`simulate_dataset`] (called from worker threads).
#[derive(Debug, Clone, PartialEq)]
pub enum SimProgress {
    /// A recording is complete on disk already.
    Skipped {
        /// Recording name.
        name: String,
    },
    /// Simulated time advanced.
    Advanced {
        /// Recording name.
        name: String,
        /// Simulated seconds so far.
        t_s: f64,
        /// Total seconds of this recording.
        duration_s: f64,
    },
    /// A recording was written.
    Finished {
        /// Recording name.
        name: String,
        /// Its statistics.
        stats: AcquisitionStats,
    },
}

/// What [`simulate_dataset`] did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DatasetSummary {
    /// Dataset folder.
    pub out: PathBuf,
    /// Recordings simulated now, with their statistics.
    pub simulated: Vec<(String, AcquisitionStats)>,
    /// Recordings found complete and skipped.
    pub skipped: Vec<String>,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// [`RecordingSink`] over a `uavsafe_data::RecordingWriter`.
pub struct WriterSink {
    name: String,
    w: RecordingWriter,
}

impl WriterSink {
    /// Starts the recording folder `dir` with `meta`.
    pub fn create(dir: &Path, meta: &RecordingMeta) -> Result<Self, SimError> {
        let name = meta.name.clone();
        let w = RecordingWriter::create(dir, meta).map_err(|source| SimError::Data {
            name: name.clone(),
            source,
        })?;
        Ok(WriterSink { name, w })
    }

    /// Adds a file outside format v1 to the folder (published with it by [`WriterSink::finish`]).
    pub fn add_file(&mut self, file: &str, bytes: &[u8]) -> Result<(), SimError> {
        let r = self.w.add_file(file, bytes);
        r.map_err(self.err())
    }

    /// Completes the folder (publishes the temporary folder as `NAME`).
    pub fn finish(self) -> Result<(), SimError> {
        let name = self.name;
        self.w
            .finish()
            .map_err(|source| SimError::Data { name, source })
    }

    fn err(&self) -> impl Fn(uavsafe_data::DataError) -> SimError + '_ {
        |source| SimError::Data {
            name: self.name.clone(),
            source,
        }
    }
}

impl RecordingSink for WriterSink {
    fn events(&mut self, ev: &[Event]) -> Result<(), SimError> {
        let r = self.w.write_events(ev);
        r.map_err(self.err())
    }
    fn frame(&mut self, f: &Frame) -> Result<(), SimError> {
        let r = self.w.write_frame(f);
        r.map_err(self.err())
    }
    fn imu(&mut self, s: &[Imu]) -> Result<(), SimError> {
        let r = self.w.write_imu(s);
        r.map_err(self.err())
    }
    fn triggers(&mut self, t: &[Trigger]) -> Result<(), SimError> {
        let r = self.w.write_triggers(t);
        r.map_err(self.err())
    }
    fn detections(&mut self, d: &[Detection]) -> Result<(), SimError> {
        let r = self.w.write_detections(d);
        r.map_err(self.err())
    }
    fn altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), SimError> {
        let r = self.w.write_altitude(t_us, height_m);
        r.map_err(self.err())
    }
    fn label(&mut self, l: &FrameLabel) -> Result<(), SimError> {
        let r = self.w.write_label(&Label {
            t_us: l.t_us,
            frame: l.frame,
            present: l.present,
            bbox: l.bbox,
        });
        r.map_err(self.err())
    }
}

/// The `recording.toml` of an acquisition.
pub fn meta_for(spec: &AcquisitionSpec, opts: &SimOptions) -> RecordingMeta {
    let mut m = RecordingMeta::new(&spec.name, &spec.set, spec.mode, spec.difficulty);
    m.background = spec.background.name().to_string();
    m.subject = spec.subject as u32;
    m.seed = spec.seed;
    m.duration_s = opts.duration_s;
    m.intrinsics = opts.config.intrinsics;
    m.mount = opts.config.mount;
    m.radar = radar_summary(&opts.config);
    m.conditions = opts.conditions.iter().map(|c| c.to_string()).collect();
    m.extra.insert(
        "simulator".into(),
        toml::Value::String(format!("uavsafe-sim {}", env!("CARGO_PKG_VERSION"))),
    );
    m
}

/// The radar summary of `cfg` for `recording.toml`.
pub fn radar_summary(cfg: &SimConfig) -> RadarSummary {
    RadarSummary {
        range_resolution_m: cfg.radar.range_resolution_m(),
        velocity_resolution_mps: cfg.radar.velocity_resolution_mps(),
        d_max_m: cfg.radar.max_range_m(),
        v_min_mps: cfg.detector.v_min_mps,
        frame_rate_hz: cfg.radar.frame_rate_hz,
    }
}

/// Simulates one acquisition into `dir` (which must not exist).
pub fn simulate_recording(
    spec: &AcquisitionSpec,
    opts: &SimOptions,
    dir: &Path,
    progress: &(dyn Fn(SimProgress) + Sync),
) -> Result<AcquisitionStats, SimError> {
    let setup = Setup::for_spec(spec, opts.duration_s);
    let mut meta = meta_for(spec, opts);
    meta.extra
        .insert("drawn".into(), toml::Value::Table(drawn(&setup)));
    let mut sink = WriterSink::create(dir, &meta)?;
    let stats = acquisition::run(
        &spec.name,
        &setup,
        &opts.config,
        &opts.conditions,
        opts.duration_s,
        spec.seed,
        &mut sink,
        &mut |t_s| {
            progress(SimProgress::Advanced {
                name: spec.name.clone(),
                t_s,
                duration_s: opts.duration_s,
            })
        },
    )?;
    sink.finish()?;
    Ok(stats)
}

/// What the acquisition's seed drew (DESIGN.md "What the simulator varies"), for `recording.toml`.
pub fn drawn(setup: &Setup) -> toml::Table {
    let mut t = toml::Table::new();
    let mut put = |k: &str, v: f64| {
        // Rounded: the figures are for reading, the seed reproduces them exactly.
        t.insert(k.into(), toml::Value::Float((v * 1e3).round() / 1e3));
    };
    put("light_level", setup.world.light_level as f64);
    put("drone_altitude_m", setup.drone.base_altitude_m());
    put("drone_speed_mps", setup.drone.speed_mps());
    if let Some(w) = &setup.walker {
        let s = &w.subject;
        put("subject_height_m", s.height_m);
        put("subject_build", s.build);
        put("subject_pace_mps", s.speed_mps);
        let rgb = |c: [f32; 3]| {
            toml::Value::Array(
                c.iter()
                    .map(|&v| toml::Value::Float((v as f64 * 1e3).round() / 1e3))
                    .collect(),
            )
        };
        t.insert("shirt_rgb".into(), rgb(s.shirt));
        t.insert("trousers_rgb".into(), rgb(s.trousers));
    }
    t
}

fn is_complete(dir: &Path) -> bool {
    dir.join("recording.toml").is_file()
}

/// Simulates the dataset into `opts.out`: the selected acquisitions in parallel (skipping complete
/// ones), the calibration recording, then `dataset.toml` listing every complete acquisition of the
/// table (the calibration recording is not listed: it is no training data).
pub fn simulate_dataset(
    opts: &SimOptions,
    progress: &(dyn Fn(SimProgress) + Sync),
) -> Result<DatasetSummary, SimError> {
    let t0 = Instant::now();
    if !(opts.duration_s > 0.0 && opts.duration_s <= 3600.0) {
        return Err(SimError::option(
            "duration_s",
            opts.duration_s,
            "seconds in (0, 3600]",
        ));
    }
    let all = table::acquisitions(opts.seed);
    let selected: Vec<AcquisitionSpec> = match &opts.only {
        None => all.clone(),
        Some(names) => {
            let mut v = Vec::new();
            for n in names {
                match all.iter().find(|a| &a.name == n) {
                    Some(a) => v.push(a.clone()),
                    None => {
                        return Err(SimError::UnknownAcquisition {
                            name: n.clone(),
                            known: all
                                .iter()
                                .map(|a| a.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", "),
                        });
                    }
                }
            }
            v
        }
    };
    std::fs::create_dir_all(&opts.out).map_err(|source| SimError::Io {
        path: opts.out.clone(),
        source,
    })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| {
            SimError::option(
                "threads",
                opts.threads,
                format!("a usable thread count ({e})"),
            )
        })?;
    let skipped = Mutex::new(Vec::new());
    let results: Result<Vec<(String, AcquisitionStats)>, SimError> = pool.install(|| {
        let mut jobs: Vec<Option<&AcquisitionSpec>> = selected.iter().map(Some).collect();
        if opts.calibration {
            jobs.push(None);
        }
        jobs.par_iter()
            .filter_map(|job| {
                let (name, dir) = match job {
                    Some(spec) => (spec.name.clone(), opts.out.join(&spec.name)),
                    None => (
                        calibration::NAME.to_string(),
                        opts.out.join(calibration::NAME),
                    ),
                };
                if is_complete(&dir) {
                    skipped.lock().expect("lock").push(name.clone());
                    progress(SimProgress::Skipped { name });
                    return None;
                }
                let r = match job {
                    Some(spec) => simulate_recording(spec, opts, &dir, progress),
                    None => calibration::simulate_calibration(opts, &dir, progress),
                };
                Some(r.map(|stats| {
                    progress(SimProgress::Finished {
                        name: name.clone(),
                        stats: stats.clone(),
                    });
                    (name, stats)
                }))
            })
            .collect()
    });
    let mut simulated = results?;
    simulated.sort_by(|a, b| a.0.cmp(&b.0));
    let manifest = DatasetManifest {
        recordings: all
            .iter()
            .filter(|a| is_complete(&opts.out.join(&a.name)))
            .map(|a| {
                let m = meta_for(a, opts);
                DatasetEntry {
                    name: a.name.clone(),
                    path: PathBuf::from(&a.name),
                    set: a.set.clone(),
                    difficulty: m.difficulty,
                    mode: m.mode,
                }
            })
            .collect(),
    };
    manifest.save(&opts.out).map_err(|source| SimError::Data {
        name: "dataset.toml".into(),
        source,
    })?;
    let mut skipped = skipped.into_inner().expect("lock");
    skipped.sort();
    Ok(DatasetSummary {
        out: opts.out.clone(),
        simulated,
        skipped,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
