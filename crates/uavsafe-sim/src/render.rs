//! Per-pixel ray casting of the hall, its furniture and the person into a linear RGB image at the
//! camera's resolution, plus a person mask for the labels.
//!
//! Speed comes from structure: per-pixel ray directions are precomputed in the body frame; every
//! box and capsule is projected once per image to a screen rectangle and binned into 16×16 tiles,
//! sorted by nearest camera depth, so a pixel tests only the few primitives that can cover it and
//! stops as soon as the nearest remaining one lies behind its current hit; rows run in parallel.
//! Textures are averaged over each pixel's footprint on the surface (its cone of rays), as a
//! pixel integrates light over its area.

use rayon::prelude::*;
use uavsafe_sensors::camera::{Intrinsics, Mount};

use crate::drone::DronePose;
use crate::geom::{V3, add, dot, normalize, scale};
use crate::person::Capsule;
use crate::world::World;

const TILE: usize = 16;
const NEAR: f64 = 0.05;

/// A rendered image: linear RGB (scene reflectance × irradiance, ~0.5 for a white wall under normal
/// light) and a mask that is 1 where the person is the nearest surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Linear (R, G, B), row-major.
    pub rgb: Vec<[f32; 3]>,
    /// 1 where the person is visible, else 0.
    pub mask: Vec<u8>,
    /// Smallest camera-to-surface distance of the background seen in the image, metres.
    pub min_depth_m: f64,
}

impl Image {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        Image {
            width,
            height,
            rgb: vec![[0.0; 3]; width * height],
            mask: vec![0; width * height],
            min_depth_m: f64::INFINITY,
        }
    }

    /// Luminance (Rec. 601 weights) of every pixel into `out`.
    pub fn luminance_into(&self, out: &mut Vec<f32>) {
        out.clear();
        out.extend(
            self.rgb
                .iter()
                .map(|c| 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]),
        );
    }
}

/// The ray caster for one camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera mounting on the drone.
    pub mount: Mount,
    /// Average the textures over each pixel's footprint
    /// ([`crate::texture::Material::albedo_filtered`]); off, each pixel takes the texture at its
    /// centre (a point sample).
    pub filter_textures: bool,
    rays: Vec<V3>,
    /// Per pixel, the angle between its ray and its neighbours' (the mean of the horizontal and
    /// vertical spacing), radians: the spread of its cone of rays.
    cone: Vec<f64>,
    tiles_x: usize,
    tiles_y: usize,
}

#[derive(Clone, Copy)]
enum Prim {
    Box(usize),
    Person(usize),
}

impl Renderer {
    /// A renderer for camera `k` mounted as `mount`.
    pub fn new(k: Intrinsics, mount: Mount) -> Self {
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let c = k.unproject([u as f64 + 0.5, v as f64 + 0.5]);
                rays.push(normalize(mount.camera_to_body(c)));
            }
        }
        // Unit rays of a pinhole: the angle to the next pixel's is that between the unprojected
        // points one pixel apart, the same in the camera and body frames.
        let cone = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                let c = normalize(k.unproject([u, v]));
                let angle = |q: [f64; 2]| dot(c, normalize(k.unproject(q))).min(1.0).acos();
                0.5 * (angle([u + 1.0, v]) + angle([u, v + 1.0]))
            })
            .collect();
        Renderer {
            intrinsics: k,
            mount,
            filter_textures: true,
            rays,
            cone,
            tiles_x: w.div_ceil(TILE),
            tiles_y: h.div_ceil(TILE),
        }
    }

    /// Width × height.
    pub fn size(&self) -> (usize, usize) {
        (
            self.intrinsics.width as usize,
            self.intrinsics.height as usize,
        )
    }

    /// Camera coordinates of a world point seen from `pose`.
    pub fn world_to_camera(&self, pose: &DronePose, p: V3) -> V3 {
        self.mount.body_to_camera(pose.world_to_body(p))
    }

    /// Pixel position of a world point, if in front of the camera.
    pub fn project(&self, pose: &DronePose, p: V3) -> Option<[f64; 2]> {
        self.intrinsics.project(self.world_to_camera(pose, p))
    }

    /// Screen rectangle `(u0, v0, u1, v1)` and nearest camera depth of the box `lo`..`hi`, clipped at
    /// the near plane; `None` when it is entirely behind the camera or off screen.
    fn screen_rect(&self, pose: &DronePose, lo: V3, hi: V3) -> Option<([f64; 4], f64)> {
        let corners: [V3; 8] = std::array::from_fn(|i| {
            let p = [
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            ];
            self.world_to_camera(pose, p)
        });
        let mut r = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut zmin = f64::INFINITY;
        let k = &self.intrinsics;
        let grow = |q: V3, r: &mut [f64; 4]| {
            let u = k.cx + k.fx * q[0] / q[2];
            let v = k.cy + k.fy * q[1] / q[2];
            r[0] = r[0].min(u);
            r[1] = r[1].min(v);
            r[2] = r[2].max(u);
            r[3] = r[3].max(v);
        };
        let mut any = false;
        for (i, c) in corners.iter().enumerate() {
            zmin = zmin.min(c[2]);
            if c[2] > NEAR {
                grow(*c, &mut r);
                any = true;
            }
            for bit in [1, 2, 4] {
                if i & bit == 0 {
                    let d = corners[i | bit];
                    if (c[2] > NEAR) != (d[2] > NEAR) {
                        let s = (NEAR - c[2]) / (d[2] - c[2]);
                        grow(add(*c, scale(crate::geom::sub(d, *c), s)), &mut r);
                    }
                }
            }
        }
        let (w, h) = self.size();
        if !any && zmin <= NEAR && r[0] > r[2] {
            return None;
        }
        if r[2] < 0.0 || r[3] < 0.0 || r[0] >= w as f64 || r[1] >= h as f64 {
            return None;
        }
        Some((r, zmin.max(0.0)))
    }

    /// The tiles (x0, y0, x1, y1), inclusive, that the screen rectangle `rect` touches.
    fn tile_range(&self, rect: [f64; 4]) -> (usize, usize, usize, usize) {
        let (w, h) = self.size();
        let tx0 = (rect[0].max(0.0) as usize / TILE).min(self.tiles_x - 1);
        let ty0 = (rect[1].max(0.0) as usize / TILE).min(self.tiles_y - 1);
        let tx1 = (rect[2].min(w as f64 - 1.0).max(0.0) as usize / TILE).min(self.tiles_x - 1);
        let ty1 = (rect[3].min(h as f64 - 1.0).max(0.0) as usize / TILE).min(self.tiles_y - 1);
        (tx0, ty0, tx1, ty1)
    }

    fn bin(&self, lists: &mut [Vec<(f64, Prim)>], rect: [f64; 4], z: f64, p: Prim) {
        let (tx0, ty0, tx1, ty1) = self.tile_range(rect);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                lists[ty * self.tiles_x + tx].push((z, p));
            }
        }
    }

    /// Number of 16×16 tiles of the image (the length of the flags of [`Renderer::render_tiles`]).
    pub fn tile_count(&self) -> usize {
        self.tiles_x * self.tiles_y
    }

    /// Sets the flag of every tile (row-major, 16×16 pixels) that the `person` capsules can cover
    /// seen from `pose`: the person is nowhere else in the image.
    pub fn mark_person_tiles(&self, pose: &DronePose, person: &[Capsule], tiles: &mut [bool]) {
        for c in person {
            let (lo, hi) = c.bounds();
            if let Some((r, _)) = self.screen_rect(pose, lo, hi) {
                let (tx0, ty0, tx1, ty1) = self.tile_range(r);
                for ty in ty0..=ty1 {
                    tiles[ty * self.tiles_x + tx0..=ty * self.tiles_x + tx1].fill(true);
                }
            }
        }
    }

    /// The primitives that can cover each 16×16 tile, nearest camera depth first.
    fn tile_lists(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
    ) -> Vec<Vec<(f64, Prim)>> {
        let mut lists: Vec<Vec<(f64, Prim)>> = vec![Vec::new(); self.tiles_x * self.tiles_y];
        for (i, b) in world.boxes.iter().enumerate() {
            if let Some((r, z)) = self.screen_rect(pose, b.aabb.min, b.aabb.max) {
                self.bin(&mut lists, r, z, Prim::Box(i));
            }
        }
        for (i, c) in person.iter().enumerate() {
            let (lo, hi) = c.bounds();
            if let Some((r, z)) = self.screen_rect(pose, lo, hi) {
                self.bin(&mut lists, r, z, Prim::Person(i));
            }
        }
        for l in &mut lists {
            l.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        lists
    }

    /// The nearest surface along the ray `o + t d` (`inv = 1 / d`) among the hall and the tile's
    /// primitives `list`: distance, the primitive hit (with the box face's axis) if any, and the hall
    /// surface and axis where the ray leaves the hall. (Always inlined: it is the renderer's inner
    /// loop, and a call per pixel costs some 7 % of a render.)
    #[inline(always)]
    fn nearest(
        world: &World,
        person: &[Capsule],
        list: &[(f64, Prim)],
        o: V3,
        d: V3,
        inv: V3,
    ) -> Hit {
        let (mut best, surface, axis) = world.exit_room(o, inv);
        let mut hit: Option<(Prim, usize)> = None;
        for &(z, p) in list {
            if z > best {
                break;
            }
            match p {
                Prim::Box(i) => {
                    if let Some((t, ax)) = world.boxes[i].aabb.hit(o, inv, 1e-4, best) {
                        best = t;
                        hit = Some((p, ax));
                    }
                }
                Prim::Person(i) => {
                    if let Some(t) = person[i].hit(o, d)
                        && t < best
                    {
                        best = t;
                        hit = Some((p, 0));
                    }
                }
            }
        }
        Hit {
            t: best,
            prim: hit,
            surface,
            axis,
        }
    }

    /// Renders `world` and the `person` capsules seen from `pose` into `out` (resized as needed).
    pub fn render(&self, world: &World, pose: &DronePose, person: &[Capsule], out: &mut Image) {
        let (w, h) = self.size();
        if out.width != w || out.height != h || out.rgb.len() != w * h {
            *out = Image::new(w, h);
        }
        out.min_depth_m = self.render_impl(world, pose, person, out, None);
    }

    /// Renders like [`Renderer::render`] the pixels of the tiles flagged in `tiles` (see
    /// [`Renderer::mark_person_tiles`]); the other pixels of `out` and its `min_depth_m` are left
    /// as they are. Where the person alone moves fast, the rest of the image need not be rendered
    /// again as often.
    pub fn render_tiles(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        out: &mut Image,
        tiles: &[bool],
    ) {
        let (w, h) = self.size();
        if out.width != w || out.height != h || out.rgb.len() != w * h {
            *out = Image::new(w, h);
        }
        self.render_impl(world, pose, person, out, Some(tiles));
    }

    /// Renders the pixels of the flagged tiles (all without `filter`) and returns the smallest
    /// background depth among them.
    fn render_impl(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        out: &mut Image,
        filter: Option<&[bool]>,
    ) -> f64 {
        let w = self.size().0;
        let lists = self.tile_lists(world, pose, person);
        // Only lights near the drone matter (inverse-square fall-off).
        let lit = world.lighting_near(pose.pos, 6);
        let o = pose.pos;
        let rot = pose.rot;
        let tiles_x = self.tiles_x;
        let smooth = self.filter_textures;
        out.rgb
            .par_chunks_mut(w)
            .zip(out.mask.par_chunks_mut(w))
            .enumerate()
            .map(|(v, (rgb_row, mask_row))| {
                let mut row_min = f64::INFINITY;
                let row_tiles = (v / TILE) * tiles_x;
                for u in 0..w {
                    if let Some(f) = filter
                        && !f[row_tiles + u / TILE]
                    {
                        continue;
                    }
                    let d = rot.mul_vec(self.rays[v * w + u]);
                    let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
                    let Hit {
                        t: best,
                        prim: hit,
                        surface,
                        axis,
                    } = Self::nearest(world, person, &lists[row_tiles + u / TILE], o, d, inv);
                    let x = add(o, scale(d, best));
                    let (albedo, n, is_person) = match hit {
                        Some((Prim::Person(i), _)) => (person[i].colour, person[i].normal(x), true),
                        Some((Prim::Box(i), ax)) => {
                            let b = &world.boxes[i];
                            let mut n = [0.0; 3];
                            n[ax] = -d[ax].signum();
                            let spread = smooth.then(|| self.cone[v * w + u] * best);
                            (
                                surface_albedo(world, b.material, x, ax, d, spread),
                                n,
                                false,
                            )
                        }
                        None => {
                            let mut n = [0.0; 3];
                            n[axis] = -d[axis].signum();
                            let m = world.room_materials[surface];
                            let spread = smooth.then(|| self.cone[v * w + u] * best);
                            (surface_albedo(world, m, x, axis, d, spread), n, false)
                        }
                    };
                    if !is_person {
                        row_min = row_min.min(best);
                    }
                    let e = lit.irradiance(x, n);
                    rgb_row[u] = [albedo[0] * e, albedo[1] * e, albedo[2] * e];
                    mask_row[u] = is_person as u8;
                }
                row_min
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// The person mask that [`Renderer::render`] would give (1 where the person is the nearest
    /// surface), without shading and only on the tiles the person's capsules can cover: the labels'
    /// ground truth at a small fraction of a render's cost. `mask` is resized to width × height.
    pub fn person_mask(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        mask: &mut Vec<u8>,
    ) {
        let (w, h) = self.size();
        mask.clear();
        mask.resize(w * h, 0);
        if person.is_empty() {
            return;
        }
        let lists = self.tile_lists(world, pose, person);
        let o = pose.pos;
        for (ti, list) in lists.iter().enumerate() {
            if !list.iter().any(|(_, p)| matches!(p, Prim::Person(_))) {
                continue;
            }
            let (tx, ty) = (ti % self.tiles_x, ti / self.tiles_x);
            for v in ty * TILE..((ty + 1) * TILE).min(h) {
                for u in tx * TILE..((tx + 1) * TILE).min(w) {
                    let d = pose.rot.mul_vec(self.rays[v * w + u]);
                    let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
                    let hit = Self::nearest(world, person, list, o, d, inv);
                    mask[v * w + u] = matches!(hit.prim, Some((Prim::Person(_), _))) as u8;
                }
            }
        }
    }
}

/// What a pixel's ray hits first.
struct Hit {
    t: f64,
    prim: Option<(Prim, usize)>,
    surface: usize,
    axis: usize,
}

/// The albedo of the face of normal `axis` at `x`, seen along the unit ray `d`: a point sample, or
/// with `spread` (the width of the pixel's cone of rays where it meets the face, metres) averaged
/// over the pixel's footprint on the face.
#[inline]
fn surface_albedo(
    world: &World,
    material: usize,
    x: V3,
    axis: usize,
    d: V3,
    spread: Option<f64>,
) -> [f32; 3] {
    let m = &world.materials[material];
    let (a, b) = match axis {
        2 => (0, 1),
        0 => (1, 2),
        _ => (0, 2),
    };
    match spread {
        None => m.albedo_at(x[a], x[b]),
        Some(s) => {
            // The cone's ellipse on the face spans s·√(1 + d_c² / d_n²) = s·√(d_n² + d_c²) / |d_n|
            // along face axis c.
            let dn = d[axis].abs().max(1e-3);
            let k = s / dn;
            let along = |c: usize| k * (dn * dn + d[c] * d[c]).sqrt();
            m.albedo_filtered(x[a], x[b], along(a), along(b))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::DroneTrajectory;
    use crate::person::{Subject, Walker};
    use crate::texture::Material;

    #[test]
    fn a_box_ahead_appears_where_the_camera_projects_it() {
        let mut world = World::hall(-10.0, -10.0, 10.0, 20.0, 6.0, 1);
        let white = world.add_material(Material::plain([0.9, 0.9, 0.9]));
        for m in 0..3 {
            world.materials[m] = Material::plain([0.1, 0.1, 0.1]);
        }
        world.add_box([-0.5, 5.0, 1.0], [0.5, 5.5, 2.0], white);
        let k = Intrinsics::default();
        let mount = Mount::default();
        let r = Renderer::new(k, mount);
        let pose = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0).pose(0.0);
        let mut img = Image::new(1, 1);
        r.render(&world, &pose, &[], &mut img);
        // The front face's corners project through the pinhole model.
        let a = r.project(&pose, [-0.5, 5.0, 2.0]).unwrap();
        let b = r.project(&pose, [0.5, 5.0, 1.0]).unwrap();
        let inside = ((a[0] + b[0]) / 2.0) as usize + ((a[1] + b[1]) / 2.0) as usize * 346;
        let outside = (b[0] + 5.0) as usize + ((a[1] + b[1]) / 2.0) as usize * 346;
        assert!(img.rgb[inside][0] > 3.0 * img.rgb[outside][0]);
        assert!(img.min_depth_m > 1.0 && img.min_depth_m < 6.0);
        // Without a person the mask is empty.
        assert!(img.mask.iter().all(|&m| m == 0));
        // With one, the mask covers its projected feet-to-head extent.
        let walker = Walker::standing(Subject::get(1), 1.5, 4.0, 0.0);
        r.render(&world, &pose, &walker.body(0.0), &mut img);
        let head = r.project(&pose, [1.5, 4.0, 1.6]).unwrap();
        let i = head[0] as usize + head[1] as usize * 346;
        assert_eq!(img.mask[i], 1);
    }

    #[test]
    fn person_mask_is_the_rendered_mask() {
        let world = crate::scene::build(crate::scene::Background::Aisles, 4);
        let r = Renderer::new(Intrinsics::default(), Mount::default());
        let pose = DroneTrajectory::steady([0.1, 0.3, 1.7], 0.05, 0.0).pose(0.0);
        let mut img = Image::new(1, 1);
        let mut mask = Vec::new();
        let mut covered = 0;
        // In the open, partly behind a rack, at the edge of the view, out of it.
        for (x, y) in [(0.5, 4.0), (2.6, 6.0), (3.5, 9.0), (-2.0, 2.2), (4.0, 0.5)] {
            let body = Walker::standing(Subject::get(3), x, y, 0.7).body(0.0);
            r.render(&world, &pose, &body, &mut img);
            r.person_mask(&world, &pose, &body, &mut mask);
            assert!(mask == img.mask, "masks differ at ({x}, {y})");
            covered += mask.iter().filter(|&&m| m != 0).count();
        }
        assert!(covered > 1000, "{covered}");
        r.person_mask(&world, &pose, &[], &mut mask);
        assert!(mask.len() == 346 * 260 && mask.iter().all(|&m| m == 0));
    }

    #[test]
    fn filtered_textures_come_near_the_pixel_area_average() {
        // The truth for a pixel is the mean over its area: 4 × 4 rays per pixel, averaged. Point
        // samples of the far floor's joints and noise stray from it; the footprint-filtered
        // textures come nearer, and change as much as it does when the view turns a little.
        let world = crate::scene::build(crate::scene::Background::Aisles, 4);
        let k = crate::acquisition::SimConfig::quarter_resolution().intrinsics;
        let fine = Intrinsics {
            width: k.width * 4,
            height: k.height * 4,
            fx: k.fx * 4.0,
            fy: k.fy * 4.0,
            cx: k.cx * 4.0,
            cy: k.cy * 4.0,
        };
        let (w, h) = (k.width as usize, k.height as usize);
        let lum = |r: &Renderer, pose: &DronePose| {
            let mut img = Image::new(1, 1);
            r.render(&world, pose, &[], &mut img);
            let mut l = Vec::new();
            img.luminance_into(&mut l);
            l
        };
        let area = |pose: &DronePose| {
            let mut r = Renderer::new(fine, Mount::default());
            r.filter_textures = false;
            let l = lum(&r, pose);
            let mut out = vec![0.0f32; w * h];
            for (i, v) in l.iter().enumerate() {
                out[(i / (4 * w) / 4) * w + (i % (4 * w)) / 4] += v / 16.0;
            }
            out
        };
        let mut point = Renderer::new(k, Mount::default());
        point.filter_textures = false;
        let filtered = Renderer::new(k, Mount::default());
        let mean_abs = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() as f64)
                .sum::<f64>()
                / a.len() as f64
        };
        let pose = DroneTrajectory::steady([0.2, 0.1, 1.4], 0.0, 0.0).pose(0.0);
        let truth = area(&pose);
        let (p, f) = (lum(&point, &pose), lum(&filtered, &pose));
        let (ep, ef) = (mean_abs(&p, &truth), mean_abs(&f, &truth));
        assert!(
            ef < 0.85 * ep,
            "filtered {ef} vs point-sampled {ep} from the area average"
        );
        // A tenth of a pixel of yaw: how much the image changes, against how much the area
        // averages change.
        let turned = DroneTrajectory::steady([0.2, 0.1, 1.4], 0.1 / k.fx, 0.0).pose(0.0);
        let truth_change = mean_abs(&truth, &area(&turned));
        let change = |r: &Renderer| mean_abs(&lum(r, &pose), &lum(r, &turned));
        let (cp, cf) = (change(&point), change(&filtered));
        assert!(
            (cf - truth_change).abs() < 0.5 * (cp - truth_change).abs(),
            "change filtered {cf}, point-sampled {cp}, area averages {truth_change}"
        );
    }

    #[test]
    fn render_tiles_renders_the_flagged_tiles_only() {
        let world = crate::scene::build(crate::scene::Background::Shelves, 2);
        let r = Renderer::new(Intrinsics::default(), Mount::default());
        let tr = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.3);
        let walker = Walker::straight(Subject::get(5), -1.0, 3.0, 1.4, 0.0, 1.0);
        let (p0, p1) = (tr.pose(0.0), tr.pose(0.01));
        let (b0, b1) = (walker.body(0.0), walker.body(0.01));
        let mut old = Image::new(1, 1);
        r.render(&world, &p0, &b0, &mut old);
        let mut whole = Image::new(1, 1);
        r.render(&world, &p1, &b1, &mut whole);
        let mut flags = vec![false; r.tile_count()];
        r.mark_person_tiles(&p0, &b0, &mut flags);
        r.mark_person_tiles(&p1, &b1, &mut flags);
        let n = flags.iter().filter(|&&f| f).count();
        assert!(n > 5 && n < flags.len() / 2, "{n} tiles");
        let mut part = old.clone();
        r.render_tiles(&world, &p1, &b1, &mut part, &flags);
        let mut changed = 0;
        for i in 0..346 * 260 {
            let tile = (i / 346 / TILE) * r.tiles_x + (i % 346) / TILE;
            let want = if flags[tile] { &whole } else { &old };
            assert_eq!(
                (part.rgb[i], part.mask[i]),
                (want.rgb[i], want.mask[i]),
                "pixel {i}"
            );
            changed += (flags[tile] && old.rgb[i] != whole.rgb[i]) as usize;
        }
        // The person is wholly inside the flagged tiles, before and after.
        assert_eq!(part.mask, whole.mask);
        assert!(changed > 100 && part.min_depth_m == old.min_depth_m);
    }
}
