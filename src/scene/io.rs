//! Loading and saving scene folders.
//!
//! Loading validates everything and reports the first problem by file and field; saving writes
//! the whole folder under a temporary name beside the target and renames it into place, so a
//! reader never sees a half-written scene and a failed save leaves the old one untouched.

use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

use glam::Vec3;
use image::{GrayImage, ImageBuffer, Luma, RgbImage};

use super::format::{FORMAT_NAME, FORMAT_VERSION, SceneMeta, Sun};
use super::{DepthMap, Label, Scene};

/// Largest image side the tools accept.
pub const MAX_SIDE: u32 = 12_000;
/// Depth PNG scale: stored value = metres * 256 (the KITTI convention).
pub const DEPTH_SCALE: f32 = 256.0;

/// A problem with a scene folder: which file, which field, what is wrong, what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    pub field: Option<String>,
    pub problem: String,
    pub fix: String,
}

impl SceneError {
    fn new(
        file: &Path,
        field: Option<&str>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_path_buf(),
            field: field.map(str::to_owned),
            problem: problem.into(),
            fix: fix.into(),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}. {}", self.problem, self.fix)
    }
}

impl std::error::Error for SceneError {}

const REGENERATE: &str = "Re-create the scene with `streetlife reconstruct PHOTO -o DIR`";

/// Load and validate a scene folder.
pub fn load(dir: &Path) -> Result<Scene, SceneError> {
    let json_path = dir.join("scene.json");
    if !dir.is_dir() {
        return Err(SceneError::new(
            dir,
            None,
            "is not a folder",
            "Give a scene folder (made by `streetlife reconstruct`) or a photo",
        ));
    }
    let text = fs::read_to_string(&json_path).map_err(|e| {
        SceneError::new(
            &json_path,
            None,
            format!("cannot be read ({e})"),
            REGENERATE,
        )
    })?;
    // Check the format and version before the full parse, so an old or foreign file gets a
    // message about its version rather than about some field that changed.
    let raw: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        SceneError::new(
            &json_path,
            None,
            format!("is not valid JSON ({e})"),
            REGENERATE,
        )
    })?;
    match raw.get("format").and_then(|v| v.as_str()) {
        Some(FORMAT_NAME) => {}
        other => {
            return Err(SceneError::new(
                &json_path,
                Some("format"),
                format!("is {other:?}, expected \"{FORMAT_NAME}\""),
                "This is not a streetlife scene file",
            ));
        }
    }
    match raw.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == FORMAT_VERSION as u64 => {}
        Some(v) if v > FORMAT_VERSION as u64 => {
            return Err(SceneError::new(
                &json_path,
                Some("version"),
                format!("is {v}, newer than this streetlife reads ({FORMAT_VERSION})"),
                "Upgrade streetlife",
            ));
        }
        other => {
            return Err(SceneError::new(
                &json_path,
                Some("version"),
                format!("is {other:?}, this streetlife reads version {FORMAT_VERSION}"),
                REGENERATE,
            ));
        }
    }
    // A sun that is missing or not a light is replaced by a soft light from above (the scene
    // is still usable: only its cast shadows are lost), and the log says so.
    let mut raw = raw;
    let sun_problem = match raw.get("sun") {
        None => Some("has no sun".to_string()),
        Some(v) => match serde_json::from_value::<Sun>(v.clone()) {
            Err(e) => Some(format!("has a sun that is not one ({e})")),
            Ok(sun) => sun_is_invalid(&sun),
        },
    };
    if let Some(problem) = &sun_problem
        && let Some(obj) = raw.as_object_mut()
    {
        obj.insert(
            "sun".into(),
            serde_json::to_value(placeholder_sun()).expect("a sun serialises"),
        );
        tracing::warn!(
            "{}: {problem}: lit with a soft light from above instead (reconstruct again, or set the sun in the editor, for cast shadows)",
            json_path.display()
        );
    }
    let mut meta: SceneMeta = serde_json::from_value(raw).map_err(|e| {
        SceneError::new(
            &json_path,
            None,
            format!("does not match the scene format ({e})"),
            REGENERATE,
        )
    })?;
    if sun_problem.is_some() && meta.ground_plane.normal().is_finite() {
        meta.sun.direction = meta.ground_plane.up();
    }
    validate_meta(&meta, &json_path)?;

    let (w, h) = (meta.image.width, meta.image.height);
    let clean_plate =
        read_image(dir, &meta.files.clean_plate, "files.clean_plate", (w, h))?.to_rgb8();
    let labels_path = dir.join(&meta.files.labels);
    let labels = read_image(dir, &meta.files.labels, "files.labels", (w, h))?.to_luma8();
    if let Some(bad) = labels.pixels().find(|p| Label::from_id(p[0]).is_none()) {
        return Err(SceneError::new(
            &labels_path,
            None,
            format!(
                "holds label id {}, which is not a streetlife label (0..=6)",
                bad[0]
            ),
            REGENERATE,
        ));
    }
    let depth_img = read_image(dir, &meta.files.depth, "files.depth", (w, h))?;
    let depth16 = depth_img.to_luma16();
    let depth = ImageBuffer::from_fn(w, h, |x, y| {
        Luma([depth16.get_pixel(x, y)[0] as f32 / DEPTH_SCALE])
    });
    let shadow = read_image(dir, &meta.files.shadow, "files.shadow", (w, h))?.to_luma8();
    Ok(Scene {
        meta,
        clean_plate,
        labels,
        depth,
        shadow,
    })
}

fn read_image(
    dir: &Path,
    name: &str,
    field: &str,
    size: (u32, u32),
) -> Result<image::DynamicImage, SceneError> {
    let path = dir.join(name);
    if !path.is_file() {
        return Err(SceneError::new(
            &path,
            None,
            "is missing",
            format!("{REGENERATE} (scene.json `{field}` names it)"),
        ));
    }
    let img = image::open(&path).map_err(|e| {
        SceneError::new(&path, None, format!("cannot be decoded ({e})"), REGENERATE)
    })?;
    if (img.width(), img.height()) != size {
        return Err(SceneError::new(
            &path,
            None,
            format!(
                "is {}x{} but scene.json `image` says {}x{}",
                img.width(),
                img.height(),
                size.0,
                size.1
            ),
            "All scene images must have the photo's size; re-create the scene",
        ));
    }
    Ok(img)
}

fn finite(v: Vec3) -> bool {
    v.is_finite()
}

/// Check every field of scene.json; `file` names it in the error.
pub fn validate_meta(meta: &SceneMeta, file: &Path) -> Result<(), SceneError> {
    let err =
        |field: &str, problem: String| Err(SceneError::new(file, Some(field), problem, REGENERATE));
    let (w, h) = (meta.image.width, meta.image.height);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return err(
            "image",
            format!("{w}x{h} is not a usable size (1..={MAX_SIDE} a side)"),
        );
    }
    let k = &meta.intrinsics;
    for (name, v) in [
        ("intrinsics.fx", k.fx),
        ("intrinsics.fy", k.fy),
        ("intrinsics.cx", k.cx),
        ("intrinsics.cy", k.cy),
    ] {
        if !v.is_finite() {
            return err(name, format!("is {v}, not a number"));
        }
    }
    if k.fx <= 0.0 || k.fy <= 0.0 {
        return err(
            "intrinsics.fx",
            format!("focal lengths must be positive (fx {}, fy {})", k.fx, k.fy),
        );
    }
    let hfov = k.hfov_deg(w);
    if !(5.0..=170.0).contains(&hfov) {
        return err(
            "intrinsics.fx",
            format!("gives a horizontal field of view of {hfov:.1} degrees (5..170 expected)"),
        );
    }
    let (wf, hf) = (w as f32, h as f32);
    if !(-0.5..=wf).contains(&k.cx) || !(-0.5..=hf).contains(&k.cy) {
        return err(
            "intrinsics.cx",
            format!(
                "principal point ({}, {}) is outside the {w}x{h} image",
                k.cx, k.cy
            ),
        );
    }
    let plane = &meta.ground_plane;
    let n = plane.normal();
    if !finite(n) {
        return err(
            "ground_plane",
            format!("({}, {}, {}) is not finite", plane.a, plane.b, plane.c),
        );
    }
    if n.length() < 1e-4 {
        return err("ground_plane", "is (0, 0, 0), which is no plane".into());
    }
    if !plane.camera_is_above() {
        return err(
            "ground_plane",
            format!(
                "puts the camera under the ground (up is {:?} in camera coordinates)",
                plane.up()
            ),
        );
    }
    let height = plane.camera_height();
    if !(0.1..=500.0).contains(&height) {
        return err(
            "ground_plane",
            format!("puts the camera {height:.2} m above the ground (0.1..500 expected)"),
        );
    }
    let sun = &meta.sun;
    if !finite(sun.direction) || sun.direction.length() < 1e-4 {
        return err(
            "sun.direction",
            format!("{:?} is not a direction", sun.direction),
        );
    }
    for (name, v) in [
        ("sun.intensity", sun.intensity),
        ("sun.ambient", sun.ambient),
        ("sun.confidence", sun.confidence),
    ] {
        if !v.is_finite() || v < 0.0 {
            return err(name, format!("is {v}, must be a number >= 0"));
        }
    }
    if !(sun.shadow_ratio > 0.0 && sun.shadow_ratio <= 1.0) {
        return err(
            "sun.shadow_ratio",
            format!("is {}, must be in (0, 1]", sun.shadow_ratio),
        );
    }
    let on_plane = |p: Vec3| finite(p) && plane.height_of(p).abs() <= 0.05 + 0.01 * p.length();
    for (i, lane) in meta.lanes.iter().enumerate() {
        if lane.points.len() < 2 {
            return err(
                &format!("lanes[{i}].points"),
                format!("has {} point(s), a lane needs 2 or more", lane.points.len()),
            );
        }
        if let Some(j) = lane.points.iter().position(|&p| !on_plane(p)) {
            return err(
                &format!("lanes[{i}].points[{j}]"),
                format!("{:?} is not on the ground plane", lane.points[j]),
            );
        }
        if !(lane.speed_limit.is_finite() && lane.speed_limit > 0.0) {
            return err(
                &format!("lanes[{i}].speed_limit"),
                format!("is {}, must be > 0 m/s", lane.speed_limit),
            );
        }
    }
    for (i, c) in meta.crosswalks.iter().enumerate() {
        if c.polygon.len() < 3 {
            return err(
                &format!("crosswalks[{i}].polygon"),
                "needs 3 or more points".into(),
            );
        }
        if let Some(j) = c.polygon.iter().position(|&p| !on_plane(p)) {
            return err(
                &format!("crosswalks[{i}].polygon[{j}]"),
                "is not on the ground plane".into(),
            );
        }
    }
    if let Some(i) = meta.od_pool.iter().position(|&p| !on_plane(p)) {
        return err(
            &format!("od_pool[{i}]"),
            format!("{:?} is not on the ground plane", meta.od_pool[i]),
        );
    }
    for (field, name) in [
        ("files.clean_plate", &meta.files.clean_plate),
        ("files.labels", &meta.files.labels),
        ("files.depth", &meta.files.depth),
        ("files.shadow", &meta.files.shadow),
    ] {
        let p = Path::new(name);
        if name.is_empty()
            || p.is_absolute()
            || p.components()
                .any(|c| matches!(c, std::path::Component::ParentDir))
        {
            return err(
                field,
                format!("{name:?} must be a file name inside the scene folder"),
            );
        }
    }
    Ok(())
}

/// Check an in-memory scene: its metadata and that its images match it.
pub fn validate(scene: &Scene, file: &Path) -> Result<(), SceneError> {
    validate_meta(&scene.meta, file)?;
    let size = (scene.meta.image.width, scene.meta.image.height);
    let sizes = [
        ("clean plate", scene.clean_plate.dimensions()),
        ("labels", scene.labels.dimensions()),
        ("depth", scene.depth.dimensions()),
        ("shadow", scene.shadow.dimensions()),
    ];
    for (what, s) in sizes {
        if s != size {
            return Err(SceneError::new(
                file,
                Some("image"),
                format!(
                    "the {what} is {}x{}, the scene {}x{}",
                    s.0, s.1, size.0, size.1
                ),
                "Internal error: please report it",
            ));
        }
    }
    if let Some(d) = scene
        .depth
        .pixels()
        .find(|p| !p[0].is_finite() || p[0] < 0.0)
    {
        return Err(SceneError::new(
            file,
            Some("depth"),
            format!("holds {}, depth must be finite and >= 0", d[0]),
            "Internal error: please report it",
        ));
    }
    Ok(())
}

/// What [`save`] does when the folder exists already.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overwrite {
    Refuse,
    Replace,
}

impl Overwrite {
    /// `--force` replaces, its absence refuses.
    pub fn from_force(force: bool) -> Self {
        if force { Self::Replace } else { Self::Refuse }
    }
}

/// What is wrong with a sun that parsed, if anything.
fn sun_is_invalid(sun: &Sun) -> Option<String> {
    let finite = |v: Vec3| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
    if !finite(sun.direction) || sun.direction.length() < 1e-4 {
        return Some(format!(
            "has a sun direction {:?} that is no direction",
            sun.direction
        ));
    }
    for (name, v) in [
        ("intensity", sun.intensity),
        ("ambient", sun.ambient),
        ("confidence", sun.confidence),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Some(format!("has a sun {name} of {v}"));
        }
    }
    if !(sun.shadow_ratio > 0.0 && sun.shadow_ratio <= 1.0) {
        return Some(format!("has a sun shadow ratio of {}", sun.shadow_ratio));
    }
    None
}

/// The soft light a scene without a usable sun gets (its direction is set to the ground's up
/// once the plane is read).
fn placeholder_sun() -> Sun {
    Sun {
        colour: crate::scene::LightColour::default(),
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: 0.35,
        ambient: 0.65,
        kind: crate::scene::LightKind::Diffuse,
        shadow_ratio: 0.65,
        confidence: 0.0,
    }
}

/// Write `bytes` to a temporary file beside `path`, then rename it over: a reader never sees
/// half a file, and a failure leaves whatever was there. The file gets the permissions any
/// new file gets (0666 less the umask), not a temporary file's owner-only 0600.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context;
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder
        .tempfile_in(&dir)
        .with_context(|| format!("cannot write in {}", dir.display()))?;
    tmp.write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    tmp.persist(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Save a scene folder atomically: written under a temporary name beside `dir`, then renamed.
pub fn save(scene: &Scene, dir: &Path, overwrite: Overwrite) -> anyhow::Result<()> {
    validate(scene, &dir.join("scene.json"))?;
    write_folder_atomically(dir, overwrite, |staged| write_contents(scene, staged))
}

/// Write a folder through `write` into a temporary folder beside `dir`, then rename it into
/// place (moving an old one aside first and back if the rename fails): a reader never sees a
/// half-written folder and a failed write leaves the old one untouched.
pub fn write_folder_atomically(
    dir: &Path,
    overwrite: Overwrite,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use anyhow::Context;
    if dir.exists() && overwrite == Overwrite::Refuse {
        anyhow::bail!(
            "{} exists already: choose another output folder or pass --force to replace it",
            dir.display()
        );
    }
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let staging = tempfile::Builder::new()
        .prefix(".streetlife-scene-")
        .tempdir_in(parent)
        .with_context(|| {
            format!(
                "cannot write in {}: check it exists and is writable",
                parent.display()
            )
        })?;
    write(staging.path())?;
    let staged = staging.keep();
    let backup = parent.join(format!(".streetlife-old-{}", std::process::id()));
    let had_old = dir.exists();
    if had_old {
        fs::rename(dir, &backup)
            .with_context(|| format!("cannot move the old {} aside", dir.display()))?;
    }
    if let Err(e) = fs::rename(&staged, dir) {
        if had_old {
            let _ = fs::rename(&backup, dir);
        }
        let _ = fs::remove_dir_all(&staged);
        return Err(e)
            .with_context(|| format!("cannot rename the new folder to {}", dir.display()));
    }
    if had_old {
        let _ = fs::remove_dir_all(&backup);
    }
    Ok(())
}

fn write_contents(scene: &Scene, dir: &Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let m = &scene.meta;
    let json = serde_json::to_string_pretty(m)?;
    fs::write(dir.join("scene.json"), json).context("cannot write scene.json")?;
    scene
        .clean_plate
        .save(dir.join(&m.files.clean_plate))
        .context("cannot write the clean plate")?;
    scene
        .labels
        .save(dir.join(&m.files.labels))
        .context("cannot write the label map")?;
    depth_to_png(&scene.depth)
        .save(dir.join(&m.files.depth))
        .context("cannot write the depth map")?;
    scene
        .shadow
        .save(dir.join(&m.files.shadow))
        .context("cannot write the shadow mask")?;
    Ok(())
}

/// Metres to the 16-bit depth PNG (value = metres * 256, saturating; 0 stays "none").
pub fn depth_to_png(depth: &DepthMap) -> ImageBuffer<Luma<u16>, Vec<u16>> {
    ImageBuffer::from_fn(depth.width(), depth.height(), |x, y| {
        let d = depth.get_pixel(x, y)[0];
        Luma([(d * DEPTH_SCALE).round().clamp(0.0, u16::MAX as f32) as u16])
    })
}

/// A blank scene-sized image set, for builders.
pub fn blank_images(w: u32, h: u32) -> (RgbImage, GrayImage, DepthMap, GrayImage) {
    (
        RgbImage::new(w, h),
        GrayImage::new(w, h),
        DepthMap::new(w, h),
        GrayImage::new(w, h),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(unix)]
    fn a_file_written_atomically_gets_a_new_files_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (atomic, plain) = (dir.path().join("a.json"), dir.path().join("b.json"));
        write_file_atomically(&atomic, b"{}").unwrap();
        fs::write(&plain, b"{}").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
        assert_eq!(fs::read(&atomic).unwrap(), b"{}");
    }
}
