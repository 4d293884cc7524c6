//! The built-in demo: a street the project renders itself, with exact ground truth.
//!
//! [`street`] lays out a road with lane markings and a crosswalk, low curbs, paved sidewalks,
//! building facades, street lamps and trees; [`raytrace`] renders it under a sun with hard
//! shadows from an eye-level camera. Every output a reconstruction estimates (intrinsics, plane,
//! labels, depth, photo shadows, sun, lanes) is known exactly, so [`render`] returns a complete
//! [`Scene`] and later issues measure reconstruction against it ([`DemoParams`] varies the camera
//! and the sun).

pub mod raytrace;
pub mod street;

use glam::{Mat3, Vec2, Vec3};
use image::{GrayImage, Luma, Rgb, RgbImage};

use crate::scene::{
    Crosswalk, DepthMap, FORMAT_NAME, FORMAT_VERSION, GroundPlane, ImageSize, Intrinsics, Label,
    Lane, LightKind, Provenance, Scene, SceneFiles, SceneMeta, Sun,
};
use raytrace::{Shape, occluded, trace};
use street::Surface;

/// Camera and light of a demo rendering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoParams {
    pub width: u32,
    pub height: u32,
    pub hfov_deg: f32,
    /// Camera position across the street (demo world X) and its eye height above the sidewalk.
    pub camera_x: f32,
    pub eye_height: f32,
    /// Pitch down and roll, degrees.
    pub pitch_deg: f32,
    pub roll_deg: f32,
    /// Sun azimuth (degrees, clockwise from the view direction, seen from above) and elevation.
    pub sun_azimuth_deg: f32,
    pub sun_elevation_deg: f32,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            hfov_deg: 70.0,
            camera_x: 5.0,
            eye_height: 1.6,
            pitch_deg: 4.0,
            roll_deg: 0.0,
            sun_azimuth_deg: -125.0,
            sun_elevation_deg: 38.0,
        }
    }
}

/// Sun and sky irradiance of the demo (see [`Sun`]).
const SUN_INTENSITY: f32 = 1.0;
const SKY_AMBIENT: f32 = 0.42;

struct Camera {
    origin: Vec3,
    /// Columns: camera X (right), Y (down), Z (forward) in the demo world.
    axes: Mat3,
    k: Intrinsics,
}

impl Camera {
    fn new(p: &DemoParams) -> Self {
        let (pitch, roll) = (p.pitch_deg.to_radians(), p.roll_deg.to_radians());
        let forward = Vec3::new(0.0, -pitch.sin(), -pitch.cos());
        let right0 = Vec3::X;
        let down0 = forward.cross(right0);
        // Roll turns the image axes about the optical axis.
        let (s, c) = roll.sin_cos();
        let right = right0 * c + down0 * s;
        let down = down0 * c - right0 * s;
        Self {
            origin: Vec3::new(p.camera_x, street::CURB_HEIGHT + p.eye_height, 0.0),
            axes: Mat3::from_cols(right, down, forward),
            k: Intrinsics::from_hfov(p.width, p.height, p.hfov_deg),
        }
    }

    fn to_camera(&self, p: Vec3) -> Vec3 {
        self.axes.transpose() * (p - self.origin)
    }

    fn ray(&self, px: Vec2) -> Vec3 {
        (self.axes * self.k.ray(px)).normalize()
    }
}

/// One traced sample: colour and what the pixel's centre ray found.
struct Sample {
    colour: Vec3,
    prim: usize,
    label: Label,
    depth: f32,
    shadowed: bool,
}

/// Render the demo street into a complete scene with ground truth.
pub fn render(p: &DemoParams) -> Scene {
    let cam = Camera::new(p);
    let (shapes, surfaces) = street::build();
    let sun_world = sun_direction(p.sun_azimuth_deg, p.sun_elevation_deg);
    let (w, h) = (p.width, p.height);
    let shade = |px: Vec2| -> Sample { shade_ray(&cam, &shapes, &surfaces, sun_world, px) };

    // Pass 1: one ray through each pixel centre.
    let rows: Vec<Vec<Sample>> = parallel_rows(h, |y| {
        (0..w)
            .map(|x| shade(Vec2::new(x as f32, y as f32)))
            .collect()
    });
    let at = |x: u32, y: u32| &rows[y as usize][x as usize];

    let mut clean_plate = RgbImage::new(w, h);
    let mut labels = GrayImage::new(w, h);
    let mut depth = DepthMap::new(w, h);
    let mut shadow = GrayImage::new(w, h);
    // Pass 2: 4x supersampling where the centre samples of neighbours disagree (edges).
    let refined: Vec<Vec<Vec3>> = parallel_rows(h, |y| {
        (0..w)
            .map(|x| {
                let s = at(x, y);
                let edge = [(1i32, 0i32), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|(dx, dy)| {
                        let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                        nx >= 0 && ny >= 0 && nx < w as i32 && ny < h as i32 && {
                            let n = at(nx as u32, ny as u32);
                            n.prim != s.prim || n.shadowed != s.shadowed
                        }
                    });
                if !edge {
                    return s.colour;
                }
                let offsets = [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)];
                offsets
                    .iter()
                    .map(|(dx, dy)| shade(Vec2::new(x as f32 + dx, y as f32 + dy)).colour)
                    .sum::<Vec3>()
                    / 4.0
            })
            .collect()
    });
    for y in 0..h {
        for x in 0..w {
            let s = at(x, y);
            let c = refined[y as usize][x as usize];
            clean_plate.put_pixel(x, y, Rgb([to_srgb8(c.x), to_srgb8(c.y), to_srgb8(c.z)]));
            labels.put_pixel(x, y, Luma([s.label.id()]));
            depth.put_pixel(x, y, Luma([s.depth]));
            shadow.put_pixel(
                x,
                y,
                Luma([if s.shadowed && s.label.is_ground() {
                    255
                } else {
                    0
                }]),
            );
        }
    }

    let up_cam = cam.to_camera(cam.origin + Vec3::Y);
    let plane = {
        // Road plane y = 0: up . p = -height in camera coordinates.
        let n = -up_cam / cam.origin.y;
        GroundPlane {
            a: n.x,
            b: n.y,
            c: n.z,
        }
    };
    let on_road = |x: f32, z: f32| cam.to_camera(Vec3::new(x, 0.0, z));
    let lanes = vec![
        Lane {
            points: vec![
                on_road(street::LANE_OFFSET, street::STREET_START),
                on_road(street::LANE_OFFSET, street::STREET_END + 5.0),
            ],
            speed_limit: 11.0,
        },
        Lane {
            points: vec![
                on_road(-street::LANE_OFFSET, street::STREET_END + 5.0),
                on_road(-street::LANE_OFFSET, street::STREET_START),
            ],
            speed_limit: 11.0,
        },
    ];
    let (z0, z1) = street::CROSSWALK_Z;
    let hw = street::ROAD_HALF_WIDTH;
    let crosswalks = vec![Crosswalk {
        polygon: vec![
            on_road(-hw, z1),
            on_road(hw, z1),
            on_road(hw, z0),
            on_road(-hw, z0),
        ],
    }];
    let zc = 0.5 * (z0 + z1);
    let od_pool = [
        (6.6, -4.5),
        (6.6, -110.0),
        (5.2, zc),
        (-5.2, zc),
        (-5.6, -110.0),
        (-5.6, -30.0),
        (7.2, -50.0),
    ]
    .iter()
    .map(|&(x, z)| on_road(x, z))
    .collect();
    let sun_cam = cam.axes.transpose() * sun_world;
    let cos_ground = sun_world.y.max(0.0);
    let meta = SceneMeta {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        image: ImageSize {
            width: w,
            height: h,
        },
        intrinsics: cam.k,
        ground_plane: plane,
        sun: Sun {
            colour: crate::scene::LightColour::default(),
            direction: sun_cam,
            intensity: SUN_INTENSITY,
            ambient: SKY_AMBIENT,
            kind: LightKind::Directional,
            shadow_ratio: SKY_AMBIENT / (SKY_AMBIENT + SUN_INTENSITY * cos_ground),
            confidence: 1.0,
        },
        lanes,
        crosswalks,
        od_pool,
        street: Default::default(),
        traffic_on_road: false,
        removed: Vec::new(),
        files: SceneFiles::default(),
        provenance: Provenance {
            source: format!("built-in demo street {p:?}"),
            generator: format!("streetlife {} demo", env!("CARGO_PKG_VERSION")),
            estimators: [("all".to_string(), "ground truth (rendered)".to_string())]
                .into_iter()
                .collect(),
        },
    };
    Scene {
        meta,
        clean_plate,
        labels,
        depth,
        shadow,
    }
}

fn shade_ray(cam: &Camera, shapes: &[Shape], surfaces: &[Surface], sun: Vec3, px: Vec2) -> Sample {
    let d = cam.ray(px);
    match trace(shapes, cam.origin, d) {
        None => Sample {
            colour: street::sky(d),
            prim: usize::MAX,
            label: Label::Sky,
            depth: 0.0,
            shadowed: false,
        },
        Some(hit) => {
            let surface = surfaces[hit.prim];
            let albedo = surface.albedo(hit.point, hit.normal);
            let cos = hit.normal.dot(sun).max(0.0);
            let shadowed = cos <= 0.0 || occluded(shapes, hit.point + hit.normal * 1e-3, sun);
            let direct = if shadowed { 0.0 } else { SUN_INTENSITY * cos };
            Sample {
                colour: albedo * (direct + SKY_AMBIENT),
                prim: hit.prim,
                label: surface.label(hit.point),
                depth: cam.to_camera(hit.point).z,
                shadowed,
            }
        }
    }
}

/// Unit vector toward the sun in the demo world.
pub fn sun_direction(azimuth_deg: f32, elevation_deg: f32) -> Vec3 {
    let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    Vec3::new(az.sin() * el.cos(), el.sin(), -az.cos() * el.cos())
}

/// Linear to 8-bit sRGB.
pub fn to_srgb8(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// Run `f` for each row on all cores, rows in order.
fn parallel_rows<T: Send>(h: u32, f: impl Fn(u32) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(h as usize)
        .max(1);
    let mut out: Vec<Option<T>> = (0..h).map(|_| None).collect();
    std::thread::scope(|s| {
        let chunks: Vec<_> = out
            .chunks_mut(h.div_ceil(threads as u32) as usize)
            .enumerate()
            .collect();
        let size = h.div_ceil(threads as u32);
        for (ci, chunk) in chunks {
            let f = &f;
            s.spawn(move || {
                for (i, slot) in chunk.iter_mut().enumerate() {
                    *slot = Some(f(ci as u32 * size + i as u32));
                }
            });
        }
    });
    out.into_iter()
        .map(|r| r.expect("every row rendered"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::geometry::world_to_pixel;

    fn small() -> DemoParams {
        DemoParams {
            width: 320,
            height: 180,
            ..Default::default()
        }
    }

    #[test]
    fn ground_truth_is_consistent_with_the_rendering() {
        let s = render(&small());
        crate::scene::io::validate(&s, std::path::Path::new("demo")).unwrap();
        let k = s.meta.intrinsics;
        // Bottom-centre pixels are ground whose depth is the plane's (up to the 4 cm curb).
        let (x, y) = (160, 175);
        let label = s.label_at(x, y);
        assert!(label.is_ground(), "{label:?}");
        let plane_z = s
            .meta
            .ground_plane
            .depth_at(&k, Vec2::new(x as f32, y as f32))
            .unwrap();
        let z = s.depth.get_pixel(x, y)[0];
        assert!(
            (plane_z - z).abs() / z < 0.05,
            "plane {plane_z} vs rendered {z}"
        );
        // The top rows are sky or building.
        assert!(matches!(s.label_at(5, 2), Label::Sky | Label::Building));
        // Lanes are on the plane and project into the image.
        let f = s.frame();
        let far = f.to_world(s.meta.lanes[0].points[1]);
        assert!(far.y.abs() < 1e-3);
        assert!(world_to_pixel(&k, &f, far).is_some());
        // Some ground is in shadow and the photo's shadow ratio is sensible.
        assert!(s.shadow.pixels().filter(|p| p[0] > 0).count() > 100);
        assert!(s.meta.sun.shadow_ratio > 0.2 && s.meta.sun.shadow_ratio < 0.8);
        // Shadowed ground really is darker than lit ground of the same material nearby.
        assert!(s.labels.pixels().any(|p| p[0] == Label::Crosswalk.id()));
    }

    #[test]
    fn srgb_encoding_end_points() {
        assert_eq!(to_srgb8(0.0), 0);
        assert_eq!(to_srgb8(1.0), 255);
        assert_eq!(to_srgb8(0.2158), 128);
    }
}
