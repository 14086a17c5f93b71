//! uavsafe-sim: a simulated KUL-UAVSAFE dataset (paper §III): indoor industrial scenes, a walking
//! person, a hovering or flying drone and models of its sensors (DAVIS346 APS + DVS, AWR1443 radar,
//! TF-Mini altimeter, IMU), written as recording folders (DESIGN.md §5).
//!
//! Entry point: [`simulate_dataset`] with [`SimOptions`]. The pieces, in data-flow order:
//! [`scene`]/[`world`]/[`texture`] (static hall), [`person`] (walker) with [`walk`] (its plan) and
//! [`view`] (what the camera can see, for the plan), [`drone`] (flight),
//! [`render`] (ray caster), [`lens`] + [`aps`] (RGB frames), [`dvs`] (events), [`radar_scene`]
//! (scatterers for `uavsafe_radar`), [`altimeter`], [`imu`], [`labels`], [`acquisition`] (one
//! recording), [`calibration`] (corner-reflector recording), [`table`] (Table II), [`dataset`];
//! [`lanes`] holds the f32 functions (logarithm, sine, normal draws) that the sensor models
//! evaluate in vectorised loops.

pub mod acquisition;
pub mod altimeter;
pub mod aps;
pub mod bench;
pub mod calibration;
pub mod condition;
pub mod dataset;
pub mod drone;
pub mod dvs;
pub mod error;
pub mod geom;
pub mod imu;
pub mod labels;
pub mod lanes;
pub mod lens;
pub mod person;
pub mod radar_scene;
pub mod render;
pub mod scene;
pub mod sink;
pub mod table;
pub mod texture;
pub mod view;
pub mod walk;
pub mod world;

pub use acquisition::{AcquisitionSpec, AcquisitionStats, SimConfig};
pub use condition::{Condition, TimeSpan};
pub use dataset::{DatasetSummary, SimOptions, SimProgress, simulate_dataset};
pub use error::SimError;
