//! The backdrop: the clean plate drawn as the scene's far layer, with the photo's depth in the
//! depth buffer and the agents' shadows caught on the photo's own geometry
//! (`shaders/backdrop.wgsl` says how).

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::light::NotShadowCaster;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::render_resource::{
    AsBindGroup, Extent3d, ShaderType, TextureDimension, TextureFormat,
};

use super::projection::{NEAR, ViewMapping};
use crate::scene::Scene;

pub const SHADER_PATH: &str = "embedded://streetlife/backdrop.wgsl";

/// Depth tolerance: the photo's surface is pushed back by max(abs, rel * depth) metres before
/// agents are tested against it, so feet on the ground and depth noise do not clip agents.
pub const TOLERANCE_ABS: f32 = 0.3;
pub const TOLERANCE_REL: f32 = 0.03;

/// How far the photo's shadow mask is widened for the backdrop, pixels: the occluder's shadow
/// comes back onto the photo's shadows through a filtered shadow map, so it reaches a little
/// past the mask's edges and into its holes (a lane line in a shadow).
pub const MASK_WIDENING: u32 = 3;

/// `mask` with each pixel the largest within `r` pixels (a square max filter, separable).
pub fn widen(mask: &image::GrayImage, r: u32) -> image::GrayImage {
    square_filter(mask, r, u8::max)
}

/// `mask` with each pixel the smallest within `r` pixels (a square min filter).
pub fn narrow(mask: &image::GrayImage, r: u32) -> image::GrayImage {
    square_filter(mask, r, u8::min)
}

/// The photo's shadow mask as the backdrop takes it: specks under 3 px across dropped (an
/// opening by a 3x3 square), then widened by [`MASK_WIDENING`]. The mask marks where agents
/// cast no shadow of their own (the photo's ground already in shade); widened, a dappled
/// pavement's one- and two-pixel specks cut an agent's shadow into 7 px squares (a Madrid
/// sidewalk in leaf shade), whereas a leaf's shadow large enough to see stays.
pub fn backdrop_mask(mask: &image::GrayImage) -> image::GrayImage {
    // The opening's own widening and MASK_WIDENING in one pass: square max filters add.
    widen(&narrow(mask, 1), 1 + MASK_WIDENING)
}

fn square_filter(mask: &image::GrayImage, r: u32, pick: fn(u8, u8) -> u8) -> image::GrayImage {
    let (w, h) = mask.dimensions();
    let along = |get: &dyn Fn(u32) -> u8, n: u32, i: u32| {
        (i.saturating_sub(r)..(i + r + 1).min(n))
            .map(get)
            .reduce(pick)
            .unwrap_or(0)
    };
    let rows = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([along(&|i| mask.get_pixel(i, y)[0], w, x)])
    });
    image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([along(&|j| rows.get_pixel(x, j)[0], h, y)])
    })
}

/// How far under the occluder's sheet the backdrop's second shadow lookup starts, metres (the
/// shadow map's depth bias and filtering reach about this far).
pub const AGENT_TOP_MARGIN: f32 = 0.3;

#[derive(Clone, Copy, Debug, ShaderType)]
pub struct BackdropParams {
    pub mapping: Vec4,
    pub photo_size: Vec4,
    pub intrinsics: Vec4,
    pub up: Vec4,
    /// The shadow factor per channel (rgb), the photo's shadowed over lit ground.
    pub shadow_rgb: Vec4,
    pub shadow_ratio: f32,
    pub flags: u32,
    pub tolerance_abs: f32,
    pub tolerance_rel: f32,
    pub near: f32,
    /// Height above the ground below which shadow casters are agents: just under the shadow
    /// occluder's sheet, whose shadows must not fall on the photo (see `backdrop.wgsl`).
    pub agent_top: f32,
    pub _pad1: f32,
    pub _pad2: f32,
}

pub const FLAG_SHADOWS: u32 = 1;
pub const FLAG_OCCLUSION: u32 = 2;
pub const FLAG_CONTACT: u32 = 4;
/// The full part writes alpha 0, so that the agents' edge pass tells them (alpha 1) from the
/// photo ([`super::edge_aa`]).
pub const FLAG_AGENT_MASK: u32 = 8;

/// The most agents whose contact shadows the backdrop draws (the nearest first).
pub const MAX_CONTACTS: usize = 64;

/// The agents near the camera, for the backdrop: soft contact shadows (each footprint on the
/// ground darkens the ambient light there: ambient occlusion of a box standing on the plane, in
/// closed form, no extra pass), and the boxes whose shadows alone may darken the photo.
#[derive(Clone, Copy, Debug, ShaderType)]
pub struct ContactShadows {
    pub count: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
    /// Centre on the ground (world x, z) and heading (sin, cos).
    pub at: [Vec4; MAX_CONTACTS],
    /// Half length and half width of the footprint, its falloff distance and strength.
    pub size: [Vec4; MAX_CONTACTS],
    /// The agent's box (half width, height, half length: [`super::tiles::CasterBox`]): only
    /// what the sun's rays through it reach can be in its shadow.
    pub caster: [Vec4; MAX_CONTACTS],
}

impl Default for ContactShadows {
    fn default() -> Self {
        Self {
            count: 0,
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
            at: [Vec4::ZERO; MAX_CONTACTS],
            size: [Vec4::ZERO; MAX_CONTACTS],
            caster: [Vec4::ZERO; MAX_CONTACTS],
        }
    }
}

#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
#[bind_group_data(BackdropKey)]
pub struct BackdropMaterial {
    #[uniform(0)]
    pub params: BackdropParams,
    #[texture(1)]
    #[sampler(2)]
    pub clean_plate: Handle<Image>,
    #[texture(3, sample_type = "float", filterable = false)]
    pub depth: Handle<Image>,
    #[texture(4)]
    pub photo_shadow: Handle<Image>,
    #[uniform(5)]
    pub contacts: ContactShadows,
    /// The part of the screen no agent can reach: the clean plate and its depth alone (the
    /// shader's `PLATE_ONLY`).
    pub plate_only: bool,
}

/// The backdrop's pipeline variant: the whole shader or the plate alone.
#[repr(C)]
#[derive(Eq, PartialEq, Hash, Copy, Clone)]
pub struct BackdropKey {
    plate_only: bool,
}

impl From<&BackdropMaterial> for BackdropKey {
    fn from(m: &BackdropMaterial) -> Self {
        Self {
            plate_only: m.plate_only,
        }
    }
}

impl BackdropMaterial {
    pub fn set_mapping(&mut self, m: ViewMapping) {
        self.params.mapping = Vec4::new(m.scale, m.offset.x, m.offset.y, 0.0);
    }

    pub fn set_flag(&mut self, flag: u32, on: bool) {
        if on {
            self.params.flags |= flag;
        } else {
            self.params.flags &= !flag;
        }
    }
}

super::full_screen_material!(BackdropMaterial, SHADER_PATH, |descriptor, key| {
    if key.bind_group_data.plate_only
        && let Some(fragment) = descriptor.fragment.as_mut()
    {
        fragment.shader_defs.push("PLATE_ONLY".into());
    }
});

/// GPU images of the scene: clean plate (sRGB), depth (R32Float metres), photo shadows (R8).
pub fn scene_images(
    scene: &Scene,
    images: &mut Assets<Image>,
) -> (Handle<Image>, Handle<Image>, Handle<Image>) {
    let size = Extent3d {
        width: scene.width(),
        height: scene.height(),
        depth_or_array_layers: 1,
    };
    let rgba: Vec<u8> = scene
        .clean_plate
        .pixels()
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let plate = Image::new(
        size,
        TextureDimension::D2,
        rgba,
        TextureFormat::Rgba8UnormSrgb,
        RenderAssetUsages::RENDER_WORLD,
    );
    let depth = Image::new(
        size,
        TextureDimension::D2,
        depth_bytes(&scene.depth),
        TextureFormat::R32Float,
        RenderAssetUsages::RENDER_WORLD,
    );
    let shadow = Image::new(
        size,
        TextureDimension::D2,
        backdrop_mask(&scene.shadow).into_raw(),
        TextureFormat::R8Unorm,
        RenderAssetUsages::RENDER_WORLD,
    );
    (images.add(plate), images.add(depth), images.add(shadow))
}

/// The depth map as the bytes of its R32Float texture.
pub fn depth_bytes(depth: &crate::scene::DepthMap) -> Vec<u8> {
    depth
        .as_raw()
        .iter()
        .flat_map(|d| d.to_le_bytes())
        .collect()
}

/// The full-screen triangle (clip-space positions; the vertex shader passes them through).
pub fn fullscreen_triangle() -> Mesh {
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::RENDER_WORLD,
    )
    .with_inserted_attribute(
        Mesh::ATTRIBUTE_POSITION,
        vec![[-1.0f32, -1.0, 0.0], [3.0, -1.0, 0.0], [-1.0, 3.0, 0.0]],
    )
    .with_inserted_indices(Indices::U32(vec![0, 1, 2]))
}

/// Build the material for a scene.
pub fn backdrop_material(
    scene: &Scene,
    images: (Handle<Image>, Handle<Image>, Handle<Image>),
    mapping: ViewMapping,
) -> BackdropMaterial {
    let k = scene.meta.intrinsics;
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    let mut m = BackdropMaterial {
        params: BackdropParams {
            mapping: Vec4::ZERO,
            photo_size: Vec4::new(w, h, 1.0 / w, 1.0 / h),
            intrinsics: Vec4::new(k.fx, k.fy, k.cx, k.cy),
            up: Vec4::new(0.0, 1.0, 0.0, 0.0),
            shadow_rgb: scene.meta.sun.shadow_rgb().extend(1.0),
            shadow_ratio: scene.meta.sun.shadow_ratio,
            flags: FLAG_SHADOWS | FLAG_OCCLUSION | FLAG_CONTACT,
            tolerance_abs: TOLERANCE_ABS,
            tolerance_rel: TOLERANCE_REL,
            near: NEAR,
            agent_top: crate::scene::occluder::OccluderParams::default().height - AGENT_TOP_MARGIN,
            _pad1: 0.0,
            _pad2: 0.0,
        },
        clean_plate: images.0,
        depth: images.1,
        photo_shadow: images.2,
        contacts: ContactShadows::default(),
        plate_only: false,
    };
    m.set_mapping(mapping);
    m
}

/// Marker of a backdrop part's entity, with whether it is the plate-only part.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Backdrop {
    pub plate_only: bool,
}

/// A backdrop part's entity components (`material.plate_only` says which part).
pub fn backdrop_bundle(
    mesh: Handle<Mesh>,
    material: &BackdropMaterial,
    materials: &mut Assets<BackdropMaterial>,
) -> impl Bundle {
    (
        Backdrop {
            plate_only: material.plate_only,
        },
        Mesh3d(mesh),
        MeshMaterial3d(materials.add(material.clone())),
        Transform::default(),
        NoFrustumCulling,
        NotShadowCaster,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_backdrops_mask_drops_specks_and_keeps_a_shadow_widened() {
        // A 2x2 speck and a 6x6 shadow: the speck goes, the shadow is kept and widened by
        // MASK_WIDENING.
        let mut m = image::GrayImage::new(30, 20);
        for (x, y) in [(3, 3), (4, 3), (3, 4), (4, 4)] {
            m.put_pixel(x, y, image::Luma([255]));
        }
        for y in 8..14 {
            for x in 15..21 {
                m.put_pixel(x, y, image::Luma([255]));
            }
        }
        let b = backdrop_mask(&m);
        let r = MASK_WIDENING;
        for (x, y, p) in b.enumerate_pixels() {
            let shadow = (15 - r..21 + r).contains(&x) && (8 - r..14 + r).contains(&y);
            assert_eq!(p[0], if shadow { 255 } else { 0 }, "({x}, {y})");
        }
    }

    #[test]
    fn widening_reaches_r_pixels_and_no_further() {
        let mut m = image::GrayImage::new(11, 9);
        m.put_pixel(5, 4, image::Luma([200]));
        let w = widen(&m, 2);
        for (x, y, p) in w.enumerate_pixels() {
            let inside = x.abs_diff(5) <= 2 && y.abs_diff(4) <= 2;
            assert_eq!(p[0], if inside { 200 } else { 0 }, "({x}, {y})");
        }
    }
}
