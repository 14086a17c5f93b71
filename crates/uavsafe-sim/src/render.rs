//! Per-pixel ray casting of the hall, its furniture and the person into a linear RGB image at the
//! camera's resolution, plus a person mask for the labels.
//!
//! Speed comes from structure: per-pixel ray directions are precomputed in the body frame; every
//! box and capsule is projected once per image to a screen rectangle and binned into 16×16 tiles,
//! sorted by nearest camera depth, so a tile row's rays test only the few primitives that can
//! cover them and stop as soon as the nearest remaining one lies behind all their current hits;
//! rows run in parallel.
//! Textures are averaged over each pixel's footprint on the surface (its cone of rays), as a
//! pixel integrates light over its area. The work runs in lanes the compiler vectorises (AVX2
//! where the CPU has it, with the same values on every CPU): the rays of a tile's row are tested
//! against each box together, and a row's textures and lights are shaded material by material.

use rayon::prelude::*;
use uavsafe_sensors::camera::{Intrinsics, Mount};

use crate::drone::DronePose;
use crate::geom::{V3, add, dot, normalize, scale};
use crate::lanes::with_avx2;
use crate::person::Capsule;
use crate::world::{Lighting, World};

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
        out.resize(self.rgb.len(), 0.0);
        luminance_lanes(&self.rgb, out);
    }
}

with_avx2! {
    /// The luminance of each of `rgb` into `out`, in lanes.
    fn luminance_lanes(rgb: &[[f32; 3]], out: &mut [f32]) = luminance_generic;
}

/// See [`luminance_lanes`].
#[inline(always)]
fn luminance_generic(rgb: &[[f32; 3]], out: &mut [f32]) {
    for (o, c) in out.iter_mut().zip(rgb) {
        *o = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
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
    /// The pixels' unit rays in the body frame, x, y and z, by spans (a tile's part of a row:
    /// row-major, `tiles_x` spans a row; lanes past the image's edge repeat its last pixel).
    rays: Vec<[[f32; TILE]; 3]>,
    /// Per pixel, by spans as `rays`, the angle between its ray and its neighbours' (the mean of
    /// the horizontal and vertical spacing), radians: the spread of its cone of rays.
    cone: Vec<[f32; TILE]>,
    tiles_x: usize,
    tiles_y: usize,
}

/// A primitive binned to a tile: its nearest camera depth, itself, and the rows (top, bottom)
/// of its screen rectangle.
type Binned = (f64, Prim, [f64; 2]);

/// Every tile's [`Binned`] primitives, tile after tile in one buffer: tile `t`'s are
/// `items[start[t]..start[t + 1]]`.
struct TileLists {
    start: Vec<u32>,
    items: Vec<Binned>,
}

impl TileLists {
    /// The primitives of tile `t` (row-major).
    fn tile(&self, t: usize) -> &[Binned] {
        &self.items[self.start[t] as usize..self.start[t + 1] as usize]
    }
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
        let tiles_x = w.div_ceil(TILE);
        let (mut rays, mut cone) = (Vec::new(), Vec::new());
        for v in 0..h {
            for tx in 0..tiles_x {
                let (mut r, mut c) = ([[0.0; TILE]; 3], [0.0; TILE]);
                for l in 0..TILE {
                    let (u, v) = ((tx * TILE + l).min(w - 1) as f64 + 0.5, v as f64 + 0.5);
                    let d = normalize(mount.camera_to_body(k.unproject([u, v])));
                    for (r, d) in r.iter_mut().zip(d) {
                        r[l] = d as f32;
                    }
                    // Unit rays of a pinhole: the angle to the next pixel's is that between the
                    // unprojected points one pixel apart, the same in the camera and body frames.
                    let p = normalize(k.unproject([u, v]));
                    let angle = |q: [f64; 2]| dot(p, normalize(k.unproject(q))).min(1.0).acos();
                    c[l] = (0.5 * (angle([u + 1.0, v]) + angle([u, v + 1.0]))) as f32;
                }
                rays.push(r);
                cone.push(c);
            }
        }
        Renderer {
            intrinsics: k,
            mount,
            filter_textures: true,
            rays,
            cone,
            tiles_x,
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

    /// The primitives that can cover each 16×16 tile (of those flagged in `filter`, if given),
    /// nearest camera depth first, primitives of equal depth in the order boxes then capsules.
    fn tile_lists(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        filter: Option<&[bool]>,
    ) -> TileLists {
        let boxes = world.boxes.iter().enumerate();
        let boxes = boxes.map(|(i, b)| (b.aabb.min, b.aabb.max, Prim::Box(i)));
        let capsules = person.iter().enumerate().map(|(i, c)| {
            let (lo, hi) = c.bounds();
            (lo, hi, Prim::Person(i))
        });
        let mut prims: Vec<(f64, Prim, [f64; 4])> = boxes
            .chain(capsules)
            .filter_map(|(lo, hi, p)| self.screen_rect(pose, lo, hi).map(|(r, z)| (z, p, r)))
            .collect();
        // One stable sort of them all orders every tile's list: a tile takes its primitives in
        // this order.
        prims.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Calls `f` with each flagged tile that a screen rectangle touches.
        let tiles_of = |r: [f64; 4], f: &mut dyn FnMut(usize)| {
            let (tx0, ty0, tx1, ty1) = self.tile_range(r);
            for ty in ty0..=ty1 {
                for t in ty * self.tiles_x + tx0..=ty * self.tiles_x + tx1 {
                    if filter.is_none_or(|flags| flags[t]) {
                        f(t);
                    }
                }
            }
        };
        let n = self.tile_count();
        let mut start = vec![0u32; n + 1];
        for &(_, _, r) in &prims {
            tiles_of(r, &mut |t| start[t + 1] += 1);
        }
        for t in 0..n {
            start[t + 1] += start[t];
        }
        let mut next = start.clone();
        let mut items = vec![(0.0, Prim::Box(0), [0.0; 2]); start[n] as usize];
        for &(z, p, r) in &prims {
            tiles_of(r, &mut |t| {
                items[next[t] as usize] = (z, p, [r[1], r[3]]);
                next[t] += 1;
            });
        }
        TileLists { start, items }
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
    /// background depth among them. Row by row, in passes over f32 lanes that the compiler
    /// vectorises: what each pixel's ray hits (a tile's span of the row at a time), then the
    /// textures of each material (its runs of the row gathered, see
    /// [`crate::texture::Material::shade_into`]) and the lights over the whole row at once.
    fn render_impl(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        out: &mut Image,
        filter: Option<&[bool]>,
    ) -> f64 {
        let w = self.size().0;
        let lists = self.tile_lists(world, pose, person, filter);
        // Only lights near the drone matter (inverse-square fall-off).
        let lit = world.lighting_near(pose.pos, 6);
        out.rgb
            .par_chunks_mut(w)
            .zip(out.mask.par_chunks_mut(w))
            .enumerate()
            .map_init(RowPoints::default, |pts, (v, (rgb_row, mask_row))| {
                let row = Row {
                    v,
                    rgb: rgb_row,
                    mask: mask_row,
                };
                render_row(self, world, pose, person, &lists, &lit, filter, row, pts)
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// The surface each flagged pixel of row `v` sees, into `pts`; returns the smallest background
    /// depth among them.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn trace_row(
        &self,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        lists: &TileLists,
        filter: Option<&[bool]>,
        v: usize,
        pts: &mut RowPoints,
    ) -> f64 {
        let w = self.size().0;
        let o = pose.pos;
        let row_tiles = (v / TILE) * self.tiles_x;
        let mut row_min = f64::INFINITY;
        let mut span = Span::default();
        for tx in 0..self.tiles_x {
            if let Some(f) = filter
                && !f[row_tiles + tx]
            {
                continue;
            }
            let (u0, u1) = (tx * TILE, ((tx + 1) * TILE).min(w));
            trace_span_generic(
                world,
                person,
                lists.tile(row_tiles + tx),
                pose,
                v as f64 + 0.5,
                &self.rays[v * self.tiles_x + tx],
                &mut span,
            );
            let cone = self
                .filter_textures
                .then(|| &self.cone[v * self.tiles_x + tx]);
            row_min = row_min.min(pts.push_span(&span, u0, u1 - u0, o, cone, world, person));
        }
        row_min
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
        // Only the tiles the person's capsules can cover need their lists.
        let mut tiles = vec![false; self.tile_count()];
        self.mark_person_tiles(pose, person, &mut tiles);
        let lists = self.tile_lists(world, pose, person, Some(&tiles));
        let mut span = Span::default();
        for ti in (0..self.tile_count()).filter(|&t| tiles[t]) {
            let list = lists.tile(ti);
            let (tx, ty) = (ti % self.tiles_x, ti / self.tiles_x);
            let (u0, u1) = (tx * TILE, ((tx + 1) * TILE).min(w));
            for v in ty * TILE..((ty + 1) * TILE).min(h) {
                let rays = &self.rays[v * self.tiles_x + tx];
                trace_span(world, person, list, pose, v as f64 + 0.5, rays, &mut span);
                for (l, m) in mask[v * w + u0..v * w + u1].iter_mut().enumerate() {
                    *m = matches!(span.hit(l), Surface::Person(_)) as u8;
                }
            }
        }
    }
}

/// One row of an image being rendered: its index and its pixels.
struct Row<'a> {
    v: usize,
    rgb: &'a mut [[f32; 3]],
    mask: &'a mut [u8],
}

with_avx2! {
    /// Renders row `row` (see [`Renderer::render_impl`]) with `pts` as scratch, and returns the
    /// smallest background depth it sees.
    #[allow(clippy::too_many_arguments)]
    fn render_row(
        r: &Renderer,
        world: &World,
        pose: &DronePose,
        person: &[Capsule],
        lists: &TileLists,
        lit: &Lighting,
        filter: Option<&[bool]>,
        row: Row<'_>,
        pts: &mut RowPoints,
    ) -> f64 = render_row_generic;
}

/// See [`render_row`]: the tracing, shading and writing of a row, compiled in one piece so that
/// their lanes are as wide as the CPU allows.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn render_row_generic(
    r: &Renderer,
    world: &World,
    pose: &DronePose,
    person: &[Capsule],
    lists: &TileLists,
    lit: &Lighting,
    filter: Option<&[bool]>,
    row: Row<'_>,
    pts: &mut RowPoints,
) -> f64 {
    let w = r.size().0;
    pts.clear(w);
    let row_min = r.trace_row(world, pose, person, lists, filter, row.v, pts);
    pts.shade(world, lit);
    for &(what, b, e, _) in &pts.runs {
        let (b, e) = (b as usize, e as usize);
        let c = match what & PERSON {
            0 => world.materials[what as usize].albedo,
            _ => person[(what & !PERSON) as usize].colour,
        };
        let pixels = pts.k[b..e].iter().zip(&pts.e[b..e]);
        let pixels = pixels.map(|(&k, &e)| [c[0] * k * e, c[1] * k * e, c[2] * k * e]);
        let is_person = (what & PERSON != 0) as u8;
        if filter.is_none() {
            // Every pixel of the row, in order.
            for (px, rgb) in row.rgb[b..e].iter_mut().zip(pixels) {
                *px = rgb;
            }
            row.mask[b..e].fill(is_person);
        } else {
            for (&u, rgb) in pts.col[b..e].iter().zip(pixels) {
                row.rgb[u as usize] = rgb;
                row.mask[u as usize] = is_person;
            }
        }
    }
    row_min
}

with_avx2! {
    /// The nearest surface along each ray of a span of up to [`TILE`] pixels of one row in one
    /// tile (`rays`, body frame), among the hall and the tile's primitives `list`. The boxes are
    /// tested against all the span's rays at once, branch-free, so that the compiler vectorises
    /// the lanes; the walk through `list` (nearest camera depth first) stops at the first
    /// primitive behind every ray's current hit, since no point of it can come nearer (a ray's
    /// distance is at least the camera depth it reaches), and skips those whose screen rectangle
    /// misses the pixel row whose centre is at `row`.
    fn trace_span(
        world: &World,
        person: &[Capsule],
        list: &[Binned],
        pose: &DronePose,
        row: f64,
        rays: &[[f32; TILE]; 3],
        s: &mut Span,
    ) = trace_span_generic;
}

/// See [`trace_span`].
#[inline(always)]
fn trace_span_generic(
    world: &World,
    person: &[Capsule],
    list: &[Binned],
    pose: &DronePose,
    row: f64,
    rays: &[[f32; TILE]; 3],
    s: &mut Span,
) {
    let o = pose.pos;
    s.leave_room(world, pose, rays);
    // Each box's test reads the hits from one buffer and writes them whole to the other: hits
    // updated in place are stored under a mask, which some CPUs take slowly.
    let mut bufs = [(s.t, s.code), ([0.0; TILE], [0; TILE])];
    let (a, b) = bufs.split_at_mut(1);
    let (mut cur, mut next) = (&mut a[0], &mut b[0]);
    let mut far = farthest(&cur.0) as f64;
    for &(z, p, rows) in list {
        if z > far {
            break;
        }
        // The primitive's screen rectangle may cover the tile but not this row.
        if row < rows[0] - 1.0 || row > rows[1] + 1.0 {
            continue;
        }
        match p {
            Prim::Box(i) => {
                s.hit_box(&world.boxes[i].aabb, o, Span::prim(i, false), cur, next);
                std::mem::swap(&mut cur, &mut next);
                far = farthest(&cur.0) as f64;
            }
            Prim::Person(i) => {
                let (t, code) = &mut *cur;
                for l in 0..TILE {
                    let d = [s.d[0][l], s.d[1][l], s.d[2][l]].map(f64::from);
                    if let Some(h) = person[i].hit(o, d)
                        && (h as f32) < t[l]
                    {
                        t[l] = h as f32;
                        code[l] = Span::prim(i, true);
                    }
                }
                far = farthest(t) as f64;
            }
        }
    }
    (s.t, s.code) = *cur;
}

/// Distances and codes of the lanes' nearest hits so far.
type Hits = ([f32; TILE], [u32; TILE]);

/// The largest of the lanes' distances.
#[inline(always)]
fn farthest(t: &[f32; TILE]) -> f32 {
    t.iter().fold(0.0, |m, &t| if t > m { t } else { m })
}

/// The rays of a span of one row in one tile ([`trace_span`]), lane by lane: their
/// directions, and the distance to and the code of the nearest surface found so far. In f32,
/// eight lanes to an AVX2 register: relative to the drone, a hall's distances keep some
/// micrometres.
#[derive(Default)]
struct Span {
    d: [[f32; TILE]; 3],
    inv: [[f32; TILE]; 3],
    t: [f32; TILE],
    /// [`Span::room`] or [`Span::prim`].
    code: [u32; TILE],
}

/// What a ray of a [`Span`] hits first.
enum Surface {
    /// The hall's surface (0 floor, 1 ceiling, 2 wall).
    Room(usize),
    /// A box of [`World::boxes`].
    Box(usize),
    /// A capsule of the person.
    Person(usize),
}

impl Span {
    /// The code of the hall's `surface`, its normal along `axis`.
    fn room(surface: usize, axis: usize) -> u32 {
        ((surface as u32) << 2) | axis as u32
    }

    /// The code of box or capsule `i`; a box's face axis goes in the low two bits.
    fn prim(i: usize, person: bool) -> u32 {
        (1 << 31) | ((person as u32) << 30) | ((i as u32) << 2)
    }

    fn hit(&self, lane: usize) -> Surface {
        let c = self.code[lane];
        // The face's axis, in the low two bits, is read in lanes by `RowPoints::push_span`.
        let i = ((c & !(3 << 30)) >> 2) as usize;
        match (c >> 30) & 3 {
            0 | 1 => Surface::Room(i),
            2 => Surface::Box(i),
            _ => Surface::Person(i),
        }
    }

    /// Sets the span to its rays (`rays`, body frame, turned by `pose`) and where each leaves the
    /// hall, as [`World::exit_room`] gives it.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes index several arrays alike
    fn leave_room(&mut self, world: &World, pose: &DronePose, rays: &[[f32; TILE]; 3]) {
        let s = self;
        let m = pose.rot.0.map(|r| r.map(|x| x as f32));
        let [rx, ry, rz] = rays;
        for c in 0..3 {
            for l in 0..TILE {
                s.d[c][l] = m[c][0] * rx[l] + m[c][1] * ry[l] + m[c][2] * rz[l];
            }
        }
        let (o, room) = (pose.pos, &world.room);
        let mut exit = [[0.0f32; TILE]; 3];
        for c in 0..3 {
            let (lo, hi) = ((room.min[c] - o[c]) as f32, (room.max[c] - o[c]) as f32);
            for l in 0..TILE {
                let inv = 1.0 / s.d[c][l];
                s.inv[c][l] = inv;
                exit[c][l] = if inv > 0.0 { hi * inv } else { lo * inv };
            }
        }
        for l in 0..TILE {
            let (x, y, z) = (exit[0][l], exit[1][l], exit[2][l]);
            // The first axis of the nearest exit; walls are surface 2, the floor 0 (looking
            // down) and the ceiling 1.
            let (t, code) = if (x <= y) & (x <= z) {
                (x, Span::room(2, 0))
            } else if y <= z {
                (y, Span::room(2, 1))
            } else {
                let floor = s.d[2][l] < 0.0;
                (z, Span::room(if floor { 0 } else { 1 }, 2))
            };
            s.t[l] = t;
            s.code[l] = code;
        }
    }

    /// The slab test of box `b` against every lane (see [`crate::world::Aabb::hit`]): a ray
    /// enters where it has crossed the last of the three slabs' near planes, in front of its
    /// origin (the origin is outside) and before it leaves any slab or reaches its current hit;
    /// the face is that of the last near plane crossed. Written without branches, in lanes.
    #[inline(always)]
    fn hit_box(
        &self,
        b: &crate::world::Aabb,
        o: V3,
        code: u32,
        (t_in, code_in): &Hits,
        (t_out, code_out): &mut Hits,
    ) {
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let mut near = [[0.0f32; TILE]; 3];
        let mut far = *t_in;
        for c in 0..3 {
            let (lo, hi) = ((b.min[c] - o[c]) as f32, (b.max[c] - o[c]) as f32);
            for l in 0..TILE {
                let ta = lo * self.inv[c][l];
                let tb = hi * self.inv[c][l];
                near[c][l] = min(ta, tb);
                far[l] = min(far[l], max(ta, tb));
            }
        }
        for l in 0..TILE {
            let (n0, n1, n2) = (near[0][l], near[1][l], near[2][l]);
            let t = max(max(n0, n1), n2);
            let axis = if (n0 >= n1) & (n0 >= n2) {
                0
            } else if n1 >= n2 {
                1
            } else {
                2
            };
            let hit = (t > 1e-4) & (t <= far[l]);
            t_out[l] = if hit { t } else { t_in[l] };
            code_out[l] = if hit { code | axis } else { code_in[l] };
        }
    }
}

with_avx2! {
    /// See [`RowPoints::footprints`]: `s` and `dn` become the footprints along u and v.
    fn footprints_lanes(s: &mut [f32], dn: &mut [f32], da: &[f32], db: &[f32]) = footprints_generic;
}

/// See [`footprints_lanes`].
#[inline(always)]
fn footprints_generic(s: &mut [f32], dn: &mut [f32], da: &[f32], db: &[f32]) {
    for (((s, dn), da), db) in s.iter_mut().zip(dn).zip(da).zip(db) {
        let m = dn.abs().max(1e-3);
        let k = *s / m;
        (*s, *dn) = (k * (m * m + da * da).sqrt(), k * (m * m + db * db).sqrt());
    }
}

/// The place in [`RowPoints::gathered`] of a run shaded where it lies.
const NOT_GATHERED: u32 = u32::MAX;

/// The flag of [`RowPoints::what`] for the person: `PERSON | j` is capsule `j`.
const PERSON: u32 = 1 << 31;

/// One row's visible surface points between the passes of [`Renderer::render_impl`], one entry
/// per rendered pixel, field by field so that the shading passes run in lanes. The fields keep
/// the length of the longest row seen, plus a span; the first `len` entries are the row's.
#[derive(Default)]
struct RowPoints {
    /// Entries of this row.
    len: usize,
    /// Column of the pixel.
    col: Vec<u32>,
    /// Index of the surface's material in [`World::materials`], or the person's capsule
    /// ([`PERSON`]).
    what: Vec<u32>,
    /// World position, x, y, z.
    p: [Vec<f32>; 3],
    /// Unit normal, x, y, z.
    n: [Vec<f32>; 3],
    /// Face coordinates u, v and the footprint along them (metres; zero for the person): until
    /// [`RowPoints::footprints`], the cone's width and the ray's components along the normal, u
    /// and v in the place of the footprint.
    tex: [Vec<f32>; 6],
    /// Texture factor of the material's albedo (1 for the person).
    k: Vec<f32>,
    /// Irradiance.
    e: Vec<f32>,
    /// The row's runs of points of one surface (`what`, begin, end) and, for a material of
    /// several runs, where the run's points sit in `gathered` (else [`NOT_GATHERED`]), each
    /// material's together: `tex`'s first four, then their factors.
    runs: Vec<(u32, u32, u32, u32)>,
    gathered: [Vec<f32>; 5],
    /// The row's materials (not the person), each with its count of points (then, if gathered,
    /// where its points begin in `gathered`), its count of runs, and where its next gathered run
    /// goes.
    materials: Vec<(u32, usize, usize, usize)>,
}

impl RowPoints {
    /// Empties the row for one of `width` pixels.
    fn clear(&mut self, width: usize) {
        self.len = 0;
        let width = width + TILE;
        if self.col.len() < width {
            self.col.resize(width, 0);
            self.what.resize(width, 0);
            for v in self.p.iter_mut().chain(&mut self.n).chain(&mut self.tex) {
                v.resize(width, 0.0);
            }
            self.k.resize(width, 0.0);
            self.e.resize(width, 0.0);
            for g in &mut self.gathered {
                g.resize(width, 0.0);
            }
        }
    }

    /// Appends the first `n` lanes of `span` (the pixels from column `u0` on; `cone`, the spread
    /// of their cones of rays, where textures are filtered) and returns the smallest background
    /// depth among them. The positions, normals and face coordinates are taken in lanes: a ray's
    /// face axis (in its hit code) picks the components by selection, not by indexing.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    #[inline(always)]
    fn push_span(
        &mut self,
        span: &Span,
        u0: usize,
        n: usize,
        o: V3,
        cone: Option<&[f32; TILE]>,
        world: &World,
        person: &[Capsule],
    ) -> f64 {
        let mut x = [[0.0f32; TILE]; 3];
        let mut nrm = [[0.0f32; TILE]; 3];
        let mut tex = [[0.0f32; TILE]; 6];
        let [o0, o1, o2] = o.map(|c| c as f32);
        let spread = cone.unwrap_or(&[0.0; TILE]);
        // One select per output and lane, no branches and no indexing by the axis, so that the
        // lanes vectorise.
        for l in 0..TILE {
            let t = span.t[l];
            let (d0, d1, d2) = (span.d[0][l], span.d[1][l], span.d[2][l]);
            let (p0, p1, p2) = (o0 + d0 * t, o1 + d1 * t, o2 + d2 * t);
            let axis = span.code[l] & 3;
            let (on0, on1) = (axis == 0, axis == 1);
            let on2 = !on0 & !on1;
            (x[0][l], x[1][l], x[2][l]) = (p0, p1, p2);
            // The face looks back along the ray: −signum(d) on its axis.
            nrm[0][l] = if on0 { -(1.0f32.copysign(d0)) } else { 0.0 };
            nrm[1][l] = if on1 { -(1.0f32.copysign(d1)) } else { 0.0 };
            nrm[2][l] = if on2 { -(1.0f32.copysign(d2)) } else { 0.0 };
            // Face axes (a, b): (1, 2) facing x, (0, 2) facing y, (0, 1) facing z.
            tex[0][l] = if on0 { p1 } else { p0 };
            tex[1][l] = if on2 { p1 } else { p2 };
            tex[2][l] = spread[l] * t;
            tex[3][l] = if on0 {
                d0
            } else if on1 {
                d1
            } else {
                d2
            };
            tex[4][l] = if on0 { d1 } else { d0 };
            tex[5][l] = if on2 { d1 } else { d2 };
        }
        // All the lanes go in (the fields have a span's room past the row), so that the copies
        // have a fixed length; those past `n` are overwritten by the next span or left unread.
        let at = self.len;
        let r = at..at + TILE;
        for c in 0..3 {
            self.p[c][r.clone()].copy_from_slice(&x[c]);
            self.n[c][r.clone()].copy_from_slice(&nrm[c]);
        }
        for (dst, src) in self.tex.iter_mut().zip(&tex) {
            dst[r.clone()].copy_from_slice(src);
        }
        let mut nearest = f32::INFINITY;
        for l in 0..n {
            let i = at + l;
            self.col[i] = (u0 + l) as u32;
            let m = match span.hit(l) {
                Surface::Person(j) => {
                    let d = [span.d[0][l], span.d[1][l], span.d[2][l]].map(f64::from);
                    let normal = person[j].normal(add(o, scale(d, span.t[l] as f64)));
                    for c in 0..3 {
                        self.n[c][i] = normal[c] as f32;
                    }
                    for t in &mut self.tex {
                        t[i] = 0.0;
                    }
                    self.what[i] = PERSON | j as u32;
                    continue;
                }
                Surface::Box(j) => world.boxes[j].material,
                Surface::Room(surface) => world.room_materials[surface],
            };
            nearest = nearest.min(span.t[l]);
            self.what[i] = m as u32;
        }
        self.len = at + n;
        nearest as f64
    }

    /// The footprint of each pixel on its face from the cone's width `s` and the ray's components
    /// `d_n` (normal) and `d_c` (face axis c): the cone's ellipse on the face spans
    /// s·√(1 + d_c² / d_n²) = s·√(d_n² + d_c²) / |d_n| along axis c. In lanes: a division and two
    /// square roots a pixel.
    fn footprints(&mut self) {
        let n = self.len;
        let [_, _, s, dn, da, db] = &mut self.tex;
        footprints_lanes(&mut s[..n], &mut dn[..n], &da[..n], &db[..n]);
    }

    /// Fills `runs`, `k` (each material's texture over its points; 1 for the person) and `e`
    /// (the lights).
    fn shade(&mut self, world: &World, lit: &Lighting) {
        self.footprints();
        let n = self.len;
        // The runs' ends, looked for a chunk of points at a time: most chunks hold none.
        self.runs.clear();
        let what = &self.what[..n];
        let mut b = 0;
        for chunk in (1..n).step_by(TILE) {
            let ends = chunk..(chunk + TILE).min(n);
            let same = what[ends.clone()].iter().zip(&what[chunk - 1..]);
            if same.fold(true, |q, (a, b)| q & (a == b)) {
                continue;
            }
            for i in ends {
                if what[i] != what[i - 1] {
                    self.runs.push((what[b], b as u32, i as u32, NOT_GATHERED));
                    b = i;
                }
            }
        }
        if n > 0 {
            self.runs.push((what[b], b as u32, n as u32, NOT_GATHERED));
        }
        self.shade_runs(world);
        let [px, py, pz] = &self.p;
        let [nx, ny, nz] = &self.n;
        lit.irradiance_into(
            [&px[..n], &py[..n], &pz[..n]],
            [&nx[..n], &ny[..n], &nz[..n]],
            &mut self.e[..n],
        );
    }

    /// `k` over the row's runs: a material of one run is shaded where its points lie, the runs of
    /// a material of several gathered, shaded together and put back; the person's points take 1.
    fn shade_runs(&mut self, world: &World) {
        // Each material's count of points and of runs.
        self.materials.clear();
        for &(what, b, e, _) in &self.runs {
            let len = (e - b) as usize;
            if what & PERSON != 0 {
                self.k[b as usize..e as usize].fill(1.0);
                continue;
            }
            match self.materials.iter_mut().find(|x| x.0 == what) {
                Some(x) => (x.1, x.2) = (x.1 + len, x.2 + 1),
                None => self.materials.push((what, len, 1, 0)),
            }
        }
        // Where the gathered materials' points begin (the count becomes the begin, and the next
        // run goes to the last field).
        let mut begin = 0;
        for x in self.materials.iter_mut().filter(|x| x.2 > 1) {
            (x.1, x.3, begin) = (begin, begin, begin + x.1);
        }
        let tex = &self.tex;
        for run in &mut self.runs {
            let (b, e) = (run.1 as usize, run.2 as usize);
            let Some(x) = self.materials.iter_mut().find(|x| x.0 == run.0) else {
                continue;
            };
            if x.2 == 1 {
                let (u, v, wu, wv) = (&tex[0][b..e], &tex[1][b..e], &tex[2][b..e], &tex[3][b..e]);
                world.materials[x.0 as usize].shade_into(u, v, wu, wv, &mut self.k[b..e]);
                continue;
            }
            run.3 = x.3 as u32;
            for (g, t) in self.gathered.iter_mut().zip(&tex[..4]) {
                g[x.3..x.3 + e - b].copy_from_slice(&t[b..e]);
            }
            x.3 += e - b;
        }
        let [gu, gv, gwu, gwv, gk] = &mut self.gathered;
        for &(m, b, _, end) in self.materials.iter().filter(|x| x.2 > 1) {
            let r = b..end;
            let (u, v, wu, wv) = (
                &gu[r.clone()],
                &gv[r.clone()],
                &gwu[r.clone()],
                &gwv[r.clone()],
            );
            world.materials[m as usize].shade_into(u, v, wu, wv, &mut gk[r]);
        }
        for &(_, b, e, g) in self.runs.iter().filter(|r| r.3 != NOT_GATHERED) {
            let (b, e, g) = (b as usize, e as usize, g as usize);
            self.k[b..e].copy_from_slice(&gk[g..g + e - b]);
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
    fn the_lanes_slab_test_is_the_boxes_own() {
        // Spans of rays from points around and inside a box, against it: each lane's hit (face,
        // and distance to f32's precision) is the one `Aabb::hit` gives that ray alone in f64,
        // with the lane's earlier hit as the far limit.
        let b = crate::world::Aabb::new([-0.5, 2.0, 0.2], [0.7, 3.1, 1.9]);
        let mut hits = 0;
        for (k, o) in [
            [0.0, 0.0, 1.0],
            [2.0, 5.0, 3.0],
            [0.1, 2.5, 1.0],
            [-3.0, 2.4, 0.1],
        ]
        .into_iter()
        .enumerate()
        {
            let mut s = Span::default();
            for l in 0..TILE {
                // Aimed over a grid around the box's centre, some rays past its edges.
                let (i, j) = ((l % 4) as f64 - 1.5, (l / 4) as f64 - 1.5);
                let aim = [
                    0.1 + 0.5 * i,
                    2.55 + 0.1 * (i + j) + 0.01 * k as f64,
                    1.05 + 0.6 * j,
                ];
                let d = normalize(crate::geom::sub(aim, o));
                for (c, &dc) in d.iter().enumerate() {
                    s.d[c][l] = dc as f32;
                    s.inv[c][l] = 1.0 / dc as f32;
                }
                s.t[l] = 2.0 + l as f32 * 0.3;
                s.code[l] = Span::room(2, 0);
            }
            let before = (s.t, s.code);
            let mut out = ([0.0; TILE], [0; TILE]);
            s.hit_box(&b, o, Span::prim(7, false), &(s.t, s.code), &mut out);
            (s.t, s.code) = out;
            for l in 0..TILE {
                let inv = [s.inv[0][l], s.inv[1][l], s.inv[2][l]].map(f64::from);
                match b.hit(o, inv, 1e-4, before.0[l] as f64) {
                    Some((t, axis)) => {
                        assert_eq!(s.code[l], Span::prim(7, false) | axis as u32);
                        assert!((s.t[l] as f64 - t).abs() <= 1e-6 * t, "{} {t}", s.t[l]);
                        hits += 1;
                    }
                    None => assert_eq!((s.t[l], s.code[l]), (before.0[l], before.1[l])),
                }
            }
        }
        assert!(hits > 5, "{hits} hits");
    }

    /// Racks of boxes seen from a drone between them, at full resolution.
    fn aisles_view() -> (World, Renderer, DronePose) {
        let world = crate::scene::build(crate::scene::Background::Aisles, 4);
        let r = Renderer::new(Intrinsics::default(), Mount::default());
        let pose = DroneTrajectory::steady([0.1, 0.3, 1.7], 0.05, 0.0).pose(0.0);
        (world, r, pose)
    }

    #[test]
    fn each_tile_lists_the_primitives_over_it_nearest_first() {
        // Against binning each primitive on its own and sorting each tile's list: the same
        // primitives in the same order; with a filter, the flagged tiles' lists alone.
        let (world, r, pose) = aisles_view();
        let body = Walker::standing(Subject::get(3), 0.5, 4.0, 0.7).body(0.0);
        let key = |&(z, p, rows): &Binned| {
            let p = match p {
                Prim::Box(i) => i,
                Prim::Person(i) => 1 << 20 | i,
            };
            (z.to_bits(), p, rows.map(f64::to_bits))
        };
        let bounds = world.boxes.iter().map(|b| (b.aabb.min, b.aabb.max));
        let bounds: Vec<_> = bounds.chain(body.iter().map(|c| c.bounds())).collect();
        let mut want = vec![Vec::new(); r.tile_count()];
        for (i, &(lo, hi)) in bounds.iter().enumerate() {
            let p = match i.checked_sub(world.boxes.len()) {
                None => Prim::Box(i),
                Some(j) => Prim::Person(j),
            };
            if let Some((rect, z)) = r.screen_rect(&pose, lo, hi) {
                let (tx0, ty0, tx1, ty1) = r.tile_range(rect);
                for ty in ty0..=ty1 {
                    for tx in tx0..=tx1 {
                        want[ty * r.tiles_x + tx].push((z, p, [rect[1], rect[3]]));
                    }
                }
            }
        }
        for l in &mut want {
            l.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        assert!(want.iter().any(|l| l.len() > 5));
        let mut flags = vec![false; r.tile_count()];
        r.mark_person_tiles(&pose, &body, &mut flags);
        let all = r.tile_lists(&world, &pose, &body, None);
        let some = r.tile_lists(&world, &pose, &body, Some(&flags));
        for (t, want) in want.iter().enumerate() {
            let want: Vec<_> = want.iter().map(key).collect();
            let got: Vec<_> = all.tile(t).iter().map(key).collect();
            assert_eq!(got, want, "tile {t}");
            let got: Vec<_> = some.tile(t).iter().map(key).collect();
            assert_eq!(got, if flags[t] { want } else { Vec::new() }, "tile {t}");
        }
    }

    #[test]
    fn the_avx2_build_renders_the_same_rows() {
        // A whole render and one of the person's tiles only, row by row through the dispatched
        // build (AVX2 where the CPU has it) and the generic one: the same pixels to the bit.
        let (world, r, pose) = aisles_view();
        let body = Walker::standing(Subject::get(3), 0.5, 4.0, 0.7).body(0.0);
        let mut tiles = vec![false; r.tile_count()];
        r.mark_person_tiles(&pose, &body, &mut tiles);
        assert!(tiles.iter().any(|&t| t) && !tiles.iter().all(|&t| t));
        let lit = world.lighting_near(pose.pos, 6);
        let (w, h) = r.size();
        for filter in [None, Some(&tiles[..])] {
            let lists = r.tile_lists(&world, &pose, &body, filter);
            let mut images = [Image::new(w, h), Image::new(w, h)];
            let mut pts = RowPoints::default();
            for (k, img) in images.iter_mut().enumerate() {
                for (v, (rgb, mask)) in img
                    .rgb
                    .chunks_mut(w)
                    .zip(img.mask.chunks_mut(w))
                    .enumerate()
                {
                    let row = Row { v, rgb, mask };
                    let render = [render_row, render_row_generic][k];
                    render(
                        &r, &world, &pose, &body, &lists, &lit, filter, row, &mut pts,
                    );
                }
            }
            let bits = |img: &Image| -> Vec<u32> {
                img.rgb.iter().flatten().map(|c| c.to_bits()).collect()
            };
            assert_eq!(bits(&images[0]), bits(&images[1]));
            assert_eq!(images[0].mask, images[1].mask);
            assert!(images[0].mask.contains(&1));
        }
    }

    #[test]
    fn the_avx2_build_traces_the_same_hits() {
        // Every span of a view with racks and the person: the dispatched tracer (AVX2 where the
        // CPU has it) and the generic build agree to the bit, so recordings do not depend on the
        // CPU.
        let (world, r, pose) = aisles_view();
        let body = Walker::standing(Subject::get(3), 0.5, 4.0, 0.7).body(0.0);
        let lists = r.tile_lists(&world, &pose, &body, None);
        let (w, h) = r.size();
        let mut people = 0;
        for v in 0..h {
            for tx in 0..r.tiles_x {
                let (u0, u1) = (tx * TILE, ((tx + 1) * TILE).min(w));
                let list = lists.tile((v / TILE) * r.tiles_x + tx);
                let rays = &r.rays[v * r.tiles_x + tx];
                let row = v as f64 + 0.5;
                let (mut a, mut b) = (Span::default(), Span::default());
                trace_span(&world, &body, list, &pose, row, rays, &mut a);
                trace_span_generic(&world, &body, list, &pose, row, rays, &mut b);
                for l in 0..u1 - u0 {
                    assert_eq!((a.t[l].to_bits(), a.code[l]), (b.t[l].to_bits(), b.code[l]));
                    people += matches!(a.hit(l), Surface::Person(_)) as usize;
                }
            }
        }
        assert!(people > 100, "{people} person pixels");
    }

    #[test]
    fn person_mask_is_the_rendered_mask() {
        let (world, r, pose) = aisles_view();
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
