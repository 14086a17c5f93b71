//! `calibration.toml` and the correspondence CSV across versions: old files with
//! `slant_correction = true/false` (or neither) still load and map to the ground-depth models they
//! meant; the new `[ground_depth]` table round-trips; contradictory or impossible settings are clear
//! errors; the CSV's optional `reflector_height_m` column is read (0 without it).

use std::path::Path;

use uavsafe_data::Calibration;
use uavsafe_data::calibration::read_correspondences;
use uavsafe_data::projection::{DEFAULT_REFLECTOR_HEIGHT_M, GroundDepth};

const BODY: &str = r#"homography = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
reprojection_px_median = 0.1
reprojection_px_max = 0.3
radar_dz_m = -0.05
correspondences = 24

[intrinsics]
width = 346
height = 260
fx = 250.0
fy = 250.0
cx = 173.0
cy = 130.0
"#;

fn load(dir: &Path, text: &str) -> Result<Calibration, String> {
    let p = dir.join("calibration.toml");
    std::fs::write(&p, text).unwrap();
    Calibration::load(&p).map_err(|e| e.to_string())
}

#[test]
fn old_calibration_files_load_with_the_model_they_meant() {
    let dir = tempfile::tempdir().unwrap();
    let old = |line: &str| load(dir.path(), &format!("{line}\n{BODY}")).unwrap();
    // true (and absent, whose default was true) corrected the slant range: now with the person prior.
    for c in [old("slant_correction = true"), old("")] {
        assert_eq!(
            c.ground_depth,
            GroundDepth::Slant {
                reflector_height_m: DEFAULT_REFLECTOR_HEIGHT_M
            }
        );
        assert_eq!((c.radar_dz_m, c.correspondences), (-0.05, 24));
    }
    assert_eq!(
        old("slant_correction = false").ground_depth,
        GroundDepth::Literal
    );
}

#[test]
fn ground_depth_round_trips_and_bad_settings_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let base = load(dir.path(), BODY).unwrap();
    for g in [
        GroundDepth::Literal,
        GroundDepth::FLOOR,
        GroundDepth::Slant {
            reflector_height_m: 1.25,
        },
    ] {
        let c = Calibration {
            ground_depth: g,
            ..base.clone()
        };
        let p = dir.path().join("out.toml");
        c.save(&p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.contains("[ground_depth]") && !text.contains("slant_correction"),
            "{text}"
        );
        assert_eq!(Calibration::load(&p).unwrap(), c, "{text}");
    }
    // Written by hand: the prior height has a default.
    let c = load(
        dir.path(),
        &format!("{BODY}\n[ground_depth]\nmodel = \"slant\"\n"),
    )
    .unwrap();
    assert_eq!(c.ground_depth, GroundDepth::default());
    let both = format!("slant_correction = false\n{BODY}\n[ground_depth]\nmodel = \"literal\"\n");
    let e = load(dir.path(), &both).unwrap_err();
    assert!(
        e.contains("slant_correction") && e.contains("ground_depth"),
        "{e}"
    );
    let negative =
        format!("{BODY}\n[ground_depth]\nmodel = \"slant\"\nreflector_height_m = -1.0\n");
    let e = load(dir.path(), &negative).unwrap_err();
    assert!(e.contains("reflector_height_m"), "{e}");
    let unknown = format!("{BODY}\n[ground_depth]\nmodel = \"flat\"\n");
    assert!(load(dir.path(), &unknown).is_err());
}

/// A kill could once leave `calibration.toml` cut anywhere (the issue: every resume then failed;
/// a file cut before `[ground_depth]` or within its last number still parses, as another
/// calibration). A written file starts with the CRC-32 of the rest: every cut, at every byte,
/// fails to load with an error naming the file; a flipped digit too; the file without its first
/// line (edited by hand) loads.
#[test]
fn a_cut_calibration_file_is_an_error_never_another_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let c = Calibration {
        ground_depth: GroundDepth::Slant {
            reflector_height_m: 0.8,
        },
        ..load(dir.path(), BODY).unwrap()
    };
    let p = dir.path().join("calibration.toml");
    c.save(&p).unwrap();
    let full = std::fs::read_to_string(&p).unwrap();
    assert_eq!(Calibration::load(&p).unwrap(), c);
    for cut in 0..full.len() {
        std::fs::write(&p, &full[..cut]).unwrap();
        let e = Calibration::load(&p).expect_err(&format!("cut at byte {cut} loaded"));
        assert!(e.to_string().contains("calibration.toml"), "{e}");
    }
    std::fs::write(&p, full.replace("cy = 130.0", "cy = 131.0")).unwrap();
    let e = Calibration::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("calibration.toml") && e.contains("CRC-32"),
        "{e}"
    );
    let (_, body) = full.split_once('\n').unwrap();
    std::fs::write(&p, body).unwrap();
    assert_eq!(Calibration::load(&p).unwrap(), c);
}

#[test]
fn the_csv_reflector_height_column_is_optional() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("corr.csv");
    std::fs::write(
        &p,
        "range_m,azimuth_rad,height_m,u_px,v_px\n4.2,0.1,1.5,180.0,200.0\n",
    )
    .unwrap();
    let c = read_correspondences(&p).unwrap();
    assert_eq!(c[0].reflector_height_m, 0.0);
    std::fs::write(
        &p,
        "range_m,azimuth_rad,height_m,u_px,v_px,reflector_height_m\n4.2,0.1,1.5,180.0,200.0,0.75\n",
    )
    .unwrap();
    let c = read_correspondences(&p).unwrap();
    assert_eq!((c[0].height_m, c[0].reflector_height_m), (1.5, 0.75));
    std::fs::write(
        &p,
        "range_m,azimuth_rad,height_m,u_px,v_px,reflector_height_m\n4.2,0.1,1.5,180.0,200.0,high\n",
    )
    .unwrap();
    let e = read_correspondences(&p).unwrap_err().to_string();
    assert!(e.contains("reflector_height_m") && e.contains(":2:"), "{e}");
}
