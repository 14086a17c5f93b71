//! What the radar sees: point scatterers for the person's body parts (each moving with its own gait
//! velocity, hence micro-Doppler), the furniture and walls (one scatterer per reflector at its point
//! nearest to the radar) and any extra static targets, in the radar frame with velocities relative to
//! the moving, rotating drone.

use uavsafe_radar::Scatterer;
use uavsafe_sensors::camera::Mount;

use crate::drone::DronePose;
use crate::geom::{V3, cross, norm, sub};
use crate::person::{BODY_PARTS, Capsule};
use crate::world::World;

/// Limits of the scatterer list.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarSceneConfig {
    /// Scatterers beyond this slant range are dropped, metres (a bit beyond d_max so that the
    /// range FFT sees what leaks in).
    pub max_range_m: f64,
    /// Scatterers further than this from boresight are dropped, degrees.
    pub max_azimuth_deg: f64,
    /// At most this many static scatterers are kept (the nearest), for synthesis speed.
    pub max_static: usize,
}

impl Default for RadarSceneConfig {
    fn default() -> Self {
        RadarSceneConfig {
            max_range_m: 10.0,
            max_azimuth_deg: 75.0,
            max_static: 40,
        }
    }
}

/// A world point and its world velocity in the radar frame (position, relative velocity).
pub fn to_radar(pose: &DronePose, mount: &Mount, p: V3, v: V3) -> (V3, V3) {
    let body = pose.world_to_body(p);
    // d/dt (Rᵀ (p − x)) = Rᵀ (v − ẋ) − ω × body.
    let rel = pose.rot.transpose().mul_vec(sub(v, pose.vel));
    let vel = sub(rel, cross(pose.omega_body, body));
    (sub(body, mount.radar_offset_m), vel)
}

/// The scatterers at the drone pose `pose`: the person (capsules and their centre velocities, when
/// given), the world's reflectors and `extra` static `(world position, RCS)` targets.
pub fn scatterers(
    world: &World,
    mount: &Mount,
    pose: &DronePose,
    person: Option<(&[Capsule; BODY_PARTS], &[V3; BODY_PARTS])>,
    extra: &[(V3, f64)],
    cfg: &RadarSceneConfig,
) -> Vec<Scatterer> {
    let max_az = cfg.max_azimuth_deg.to_radians();
    let visible = |p: V3| {
        let r = norm(p);
        p[1] > 0.05 && r < cfg.max_range_m && p[0].atan2(p[1]).abs() < max_az
    };
    let radar_world = pose.body_to_world(mount.radar_offset_m);
    let mut statics: Vec<(f64, Scatterer)> = world
        .reflectors
        .iter()
        .map(|r| (r.aabb.closest_point(radar_world), r.rcs_m2))
        .chain(extra.iter().copied())
        .filter_map(|(p, rcs)| {
            let (pos, vel) = to_radar(pose, mount, p, [0.0; 3]);
            visible(pos).then(|| {
                (
                    norm(pos),
                    Scatterer {
                        pos,
                        vel,
                        rcs_m2: rcs,
                    },
                )
            })
        })
        .collect();
    statics.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Scatterer> = Vec::with_capacity(BODY_PARTS + cfg.max_static);
    if let Some((body, vels)) = person {
        for (c, v) in body.iter().zip(vels) {
            let (pos, vel) = to_radar(pose, mount, c.centre(), *v);
            if visible(pos) {
                out.push(Scatterer {
                    pos,
                    vel,
                    rcs_m2: c.part.rcs_m2(),
                });
            }
        }
    }
    // Extra targets (e.g. a calibration reflector) are always kept.
    let n_extra = extra.len();
    out.extend(
        statics
            .into_iter()
            .enumerate()
            .filter(|(i, _)| *i < cfg.max_static + n_extra)
            .map(|(_, s)| s.1),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::DroneTrajectory;

    #[test]
    fn static_point_ahead_approaches_a_forward_flying_drone() {
        let world = World::hall(-10.0, -10.0, 10.0, 20.0, 6.0, 1);
        let mount = Mount::default();
        let pose = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.5).pose(1.0);
        let s = scatterers(
            &world,
            &mount,
            &pose,
            None,
            &[([0.0, 5.5, 1.5], 1.0)],
            &RadarSceneConfig {
                max_static: 0,
                ..RadarSceneConfig::default()
            },
        );
        assert_eq!(s.len(), 1);
        assert!((s[0].pos[1] - 5.0).abs() < 1e-9 && (s[0].vel[1] + 0.5).abs() < 1e-9);
        // A yawing drone sees a static point ahead sweep sideways: v = −ω × p.
        let mut pose2 = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0).pose(0.0);
        pose2.omega_body = [0.0, 0.0, 0.1];
        let (_, v) = to_radar(&pose2, &mount, [0.0, 5.0, 1.5], [0.0; 3]);
        assert!((v[0] - 0.5).abs() < 1e-9, "{v:?}");
    }
}
