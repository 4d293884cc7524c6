//! The scene editor's model (issue 15): a person's corrections to a reconstructed scene, each
//! checked before it is taken, undoable, recorded in the provenance, and saved atomically as a
//! format-v1 scene folder that `record` uses as it is.
//!
//! Edits: paint labels with a round brush; the camera's height and horizon (pitch, roll),
//! which move the ground plane and with it the ground's depth, lanes, crosswalks and origins;
//! the sun (direction or overcast); the street's kind (road, shared street, path or
//! pedestrian place); lanes, crosswalks and origins added, moved point by point, or removed.
//! A drag (a brush stroke, a slider, a point or the horizon dragged) is one undo step:
//! [`Editor::drag`] until [`Editor::end_gesture`]. [`horizon_through`] and
//! [`shadow_azimuth`] turn what a person drags on the photo into a pose and a sun. The live
//! app rebuilds the simulation's ground from [`Editor::scene`] after each edit
//! ([`crate::simulate::ground::ground_from_scene`]).

use glam::{Vec2, Vec3};

use crate::scene::io::{self, Overwrite};
use crate::scene::street::StreetKind;
use crate::scene::{Crosswalk, GroundPlane, Label, Lane, LightKind, Scene, SceneMeta};

/// One correction.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    /// Paint `label` with a round brush of `radius` pixels along the segment from `from` to
    /// `to` (photo pixels; a dab when they are equal).
    Paint {
        label: Label,
        from: Vec2,
        to: Vec2,
        radius: f32,
    },
    /// The camera's height above the ground, metres (the scene scales with it).
    CameraHeight(f32),
    /// The camera's pitch (down positive) and roll, degrees, at the same height.
    Horizon {
        pitch_deg: f32,
        roll_deg: f32,
    },
    /// The sun: azimuth (clockwise from the view direction) and elevation, degrees; or an
    /// overcast sky.
    Sun {
        azimuth_deg: f32,
        elevation_deg: f32,
        overcast: bool,
    },
    /// What the street is: a road, a shared street, a path or a pedestrian place (where the
    /// reconstruction's call was wrong). Its lanes stay (a path's and a pedestrian place's are
    /// not driven); a shared street's go at walking pace, and a road's at walking pace at a
    /// road's speed.
    Street(StreetKind),
    /// A lane through ground points under these photo pixels, driven first to last.
    AddLane {
        pixels: Vec<Vec2>,
        speed_limit: f32,
    },
    RemoveLane(usize),
    /// A lane driven the other way.
    ReverseLane(usize),
    /// A lane's speed limit, m/s.
    LaneSpeed {
        lane: usize,
        speed_limit: f32,
    },
    /// A crosswalk: the ground under these photo pixels (a polygon).
    AddCrosswalk(Vec<Vec2>),
    RemoveCrosswalk(usize),
    /// An origin/destination at the ground under a photo pixel.
    AddOrigin(Vec2),
    RemoveOrigin(usize),
    /// A lane's point, a crosswalk's corner or an origin moved to the ground under a pixel.
    MovePoint {
        point: Point,
        to: Vec2,
    },
}

/// A point of the scene's shapes that can be moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    Lane { lane: usize, point: usize },
    Crosswalk { crosswalk: usize, corner: usize },
    Origin(usize),
}

impl Edit {
    /// The scene part it changes (its provenance key).
    fn part(&self) -> &'static str {
        match self {
            Edit::Paint { .. } => "regions",
            Edit::CameraHeight(_) => "camera_height",
            Edit::Horizon { .. } => "horizon",
            Edit::Sun { .. } => "sun",
            Edit::Street(_) => "street",
            Edit::AddLane { .. }
            | Edit::RemoveLane(_)
            | Edit::ReverseLane(_)
            | Edit::LaneSpeed { .. }
            | Edit::MovePoint {
                point: Point::Lane { .. },
                ..
            } => "lanes",
            Edit::AddCrosswalk(_)
            | Edit::RemoveCrosswalk(_)
            | Edit::MovePoint {
                point: Point::Crosswalk { .. },
                ..
            } => "crosswalks",
            Edit::AddOrigin(_)
            | Edit::RemoveOrigin(_)
            | Edit::MovePoint {
                point: Point::Origin(_),
                ..
            } => "od_pool",
        }
    }
}

/// Why an edit was refused (the scene is unchanged).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// What undo restores: the metadata, and the labels or depth where the edit changed them.
#[derive(Clone)]
struct Snapshot {
    meta: SceneMeta,
    labels: Option<image::GrayImage>,
    depth: Option<crate::scene::DepthMap>,
}

/// How far from the camera a point moved by a horizon edit may land, metres: beyond it a
/// pixel near the new horizon is a guess, not ground anyone walks to.
pub const MAX_GROUND_DISTANCE: f32 = 300.0;

/// The most edits undo remembers.
pub const UNDO_DEPTH: usize = 64;

/// The provenance a person's edit leaves.
pub const EDITED: &str = "edited by a person in the scene editor";

pub struct Editor {
    pub scene: Scene,
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    /// A drag in progress and the part it changes: its edits join the undo step of its first.
    gesture: Option<&'static str>,
}

impl Editor {
    pub fn new(scene: Scene) -> Self {
        Self {
            scene,
            undo: Vec::new(),
            redo: Vec::new(),
            gesture: None,
        }
    }

    /// Paint a segment of a brush stroke: one undo step from the first segment to
    /// [`Editor::end_gesture`].
    pub fn stroke(
        &mut self,
        label: Label,
        from: Vec2,
        to: Vec2,
        radius: f32,
    ) -> Result<(), Refused> {
        self.drag(Edit::Paint {
            label,
            from,
            to,
            radius,
        })
    }

    /// An edit made while dragging (a slider, a point, the horizon): the edits of one drag
    /// that change the same part are one undo step, until [`Editor::end_gesture`].
    pub fn drag(&mut self, edit: Edit) -> Result<(), Refused> {
        let part = edit.part();
        let r = self.apply_inner(edit, self.gesture != Some(part));
        if r.is_ok() {
            self.gesture = Some(part);
        }
        r
    }

    /// The drag is over: the next edit is a new undo step.
    pub fn end_gesture(&mut self) {
        self.gesture = None;
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    fn snapshot(&self, edit: &Edit) -> Snapshot {
        let (labels, depth) = match edit {
            Edit::Paint { .. } => (Some(self.scene.labels.clone()), None),
            Edit::CameraHeight(_) | Edit::Horizon { .. } => (None, Some(self.scene.depth.clone())),
            _ => (None, None),
        };
        Snapshot {
            meta: self.scene.meta.clone(),
            labels,
            depth,
        }
    }

    /// The current state, for redo after an undo (everything a snapshot may hold).
    fn full_snapshot(&self, like: &Snapshot) -> Snapshot {
        Snapshot {
            meta: self.scene.meta.clone(),
            labels: like.labels.as_ref().map(|_| self.scene.labels.clone()),
            depth: like.depth.as_ref().map(|_| self.scene.depth.clone()),
        }
    }

    fn restore(&mut self, s: Snapshot) {
        self.scene.meta = s.meta;
        if let Some(l) = s.labels {
            self.scene.labels = l;
        }
        if let Some(d) = s.depth {
            self.scene.depth = d;
        }
    }

    /// Apply an edit, or refuse it (saying why) and leave the scene as it was.
    pub fn apply(&mut self, edit: Edit) -> Result<(), Refused> {
        self.gesture = None;
        self.apply_inner(edit, true)
    }

    fn apply_inner(&mut self, edit: Edit, new_undo_step: bool) -> Result<(), Refused> {
        let before = self.snapshot(&edit);
        if let Err(e) = self.change(&edit) {
            self.restore(before);
            return Err(e);
        }
        if let Err(e) = self.usable() {
            self.restore(before);
            return Err(e);
        }
        self.scene
            .meta
            .provenance
            .estimators
            .insert(edit.part().to_string(), EDITED.to_string());
        if new_undo_step {
            self.undo.push(before);
            if self.undo.len() > UNDO_DEPTH {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
        Ok(())
    }

    pub fn undo(&mut self) -> bool {
        self.gesture = None;
        let Some(s) = self.undo.pop() else {
            return false;
        };
        self.redo.push(self.full_snapshot(&s));
        self.restore(s);
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(s) = self.redo.pop() else {
            return false;
        };
        self.undo.push(self.full_snapshot(&s));
        self.restore(s);
        true
    }

    /// Save as a scene folder, atomically (replacing one that is there).
    pub fn save(&self, dir: &std::path::Path) -> anyhow::Result<()> {
        io::save(&self.scene, dir, Overwrite::Replace)
    }

    /// Ground points under photo pixels (all of them must be on the ground).
    fn ground_points(&self, pixels: &[Vec2], what: &str) -> Result<Vec<Vec3>, Refused> {
        let k = &self.scene.meta.intrinsics;
        pixels
            .iter()
            .map(|&px| {
                self.scene.meta.ground_plane.intersect(k, px).ok_or_else(|| {
                    Refused(format!(
                        "{what}: the pixel ({:.0}, {:.0}) is above the horizon, not on the ground",
                        px.x, px.y
                    ))
                })
            })
            .collect()
    }

    fn label_at(&self, px: Vec2) -> Option<Label> {
        let (w, h) = self.scene.labels.dimensions();
        let (x, y) = (px.x.round(), px.y.round());
        if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
            return None;
        }
        Label::from_id(self.scene.labels.get_pixel(x as u32, y as u32)[0])
    }

    fn change(&mut self, edit: &Edit) -> Result<(), Refused> {
        let meta = &mut self.scene.meta;
        match edit {
            Edit::Paint {
                label,
                from,
                to,
                radius,
            } => {
                if !(radius.is_finite() && *radius > 0.0 && from.is_finite() && to.is_finite()) {
                    return Err(Refused(format!(
                        "a brush of radius {radius} paints nothing"
                    )));
                }
                // Every pixel within `radius` of the segment.
                let (w, h) = self.scene.labels.dimensions();
                let (lo, hi) = (from.min(*to) - *radius, from.max(*to) + *radius);
                let (x0, x1) = (lo.x.floor().max(0.0), hi.x.ceil().min(w as f32 - 1.0));
                let (y0, y1) = (lo.y.floor().max(0.0), hi.y.ceil().min(h as f32 - 1.0));
                let seg = *to - *from;
                let len2 = seg.length_squared().max(1e-9);
                if x0 <= x1 && y0 <= y1 {
                    for y in y0 as u32..=y1 as u32 {
                        for x in x0 as u32..=x1 as u32 {
                            let p = Vec2::new(x as f32, y as f32);
                            let t = ((p - *from).dot(seg) / len2).clamp(0.0, 1.0);
                            if p.distance(*from + seg * t) <= *radius {
                                self.scene.labels.put_pixel(x, y, image::Luma([label.id()]));
                            }
                        }
                    }
                }
            }
            Edit::CameraHeight(h) => {
                if !(0.3..=50.0).contains(h) {
                    return Err(Refused(format!(
                        "a camera {h} m above the ground: give a height between 0.3 and 50 m"
                    )));
                }
                let s = h / meta.ground_plane.camera_height();
                // The whole scene scales about the camera: the plane, depth and every point.
                let n = meta.ground_plane.normal() / s;
                meta.ground_plane = GroundPlane {
                    a: n.x,
                    b: n.y,
                    c: n.z,
                };
                for d in self.scene.depth.pixels_mut() {
                    d[0] *= s;
                }
                for lane in &mut meta.lanes {
                    lane.points.iter_mut().for_each(|p| *p *= s);
                }
                for c in &mut meta.crosswalks {
                    c.polygon.iter_mut().for_each(|p| *p *= s);
                }
                meta.od_pool.iter_mut().for_each(|p| *p *= s);
                for r in &mut meta.removed {
                    r.foot *= s;
                    r.height *= s;
                }
            }
            Edit::Horizon {
                pitch_deg,
                roll_deg,
            } => {
                if !(pitch_deg.abs() < 89.0 && roll_deg.abs() < 45.0) {
                    return Err(Refused(format!(
                        "pitch {pitch_deg} and roll {roll_deg} degrees: keep the pitch within 89 and the roll within 45"
                    )));
                }
                let old = meta.ground_plane;
                let new = GroundPlane::from_pose(
                    old.camera_height(),
                    pitch_deg.to_radians(),
                    roll_deg.to_radians(),
                );
                if !new.camera_is_above() {
                    return Err(Refused("the camera would be under the ground".into()));
                }
                let k = meta.intrinsics;
                let (w, h) = (meta.image.width, meta.image.height);
                let bottom = new.horizon_row(&k, 0.5 * w as f32);
                if bottom.is_some_and(|row| row >= h as f32 - 1.0) {
                    return Err(Refused(
                        "the horizon would be below the photo: no ground would be left in view"
                            .into(),
                    ));
                }
                // Pixels that lay on the old ground move to the new one; walls stay.
                for y in 0..h {
                    for x in 0..w {
                        let px = Vec2::new(x as f32, y as f32);
                        let d = self.scene.depth.get_pixel(x, y)[0];
                        if let Some(z) = old.depth_at(&k, px)
                            && d > 0.0
                            && (d - z).abs() <= 0.02 * z
                        {
                            let nz = new.depth_at(&k, px).unwrap_or(0.0);
                            self.scene.depth.put_pixel(x, y, image::Luma([nz]));
                        }
                    }
                }
                // Points on the ground follow their pixels onto the new plane. Those that would
                // be above the new horizon or past the ground's reach are dropped: a lane keeps
                // the part still on the ground (none left: it goes), a crosswalk goes whole.
                let moved = |p: Vec3| -> Option<Vec3> {
                    new.intersect(&k, k.project(p)?)
                        .filter(|q| q.length() <= MAX_GROUND_DISTANCE)
                };
                for lane in &mut meta.lanes {
                    lane.points = lane.points.iter().filter_map(|&p| moved(p)).collect();
                }
                meta.lanes.retain(|l| l.points.len() >= 2);
                meta.crosswalks = std::mem::take(&mut meta.crosswalks)
                    .into_iter()
                    .filter_map(|mut c| {
                        for p in &mut c.polygon {
                            *p = moved(*p)?;
                        }
                        Some(c)
                    })
                    .collect();
                meta.od_pool = meta.od_pool.iter().filter_map(|&p| moved(p)).collect();
                meta.ground_plane = new;
            }
            Edit::Sun {
                azimuth_deg,
                elevation_deg,
                overcast,
            } => {
                let plane = meta.ground_plane;
                let mut sun = if *overcast {
                    crate::reconstruct::sun::diffuse(&plane)
                } else {
                    if !(elevation_deg.is_finite()
                        && *elevation_deg > 0.0
                        && *elevation_deg <= 90.0
                        && azimuth_deg.is_finite())
                    {
                        return Err(Refused(format!(
                            "a sun at elevation {elevation_deg} degrees: give 0 to 90 (or overcast)"
                        )));
                    }
                    crate::reconstruct::sun::from_angles(&plane, *azimuth_deg, *elevation_deg)
                };
                sun.colour = meta.sun.colour;
                sun.confidence = 1.0;
                if !*overcast && meta.sun.kind == LightKind::Directional {
                    // Keep the photo's measured shadow ratio and ambient where it had one.
                    sun.shadow_ratio = meta.sun.shadow_ratio;
                    sun.ambient = meta.sun.ambient;
                }
                meta.sun = sun;
            }
            Edit::AddLane {
                pixels,
                speed_limit,
            } => {
                if pixels.len() < 2 {
                    return Err(Refused("a lane needs two points or more".into()));
                }
                for &px in pixels {
                    if !matches!(self.label_at(px), Some(Label::Drivable | Label::Crosswalk)) {
                        return Err(Refused(format!(
                            "a lane off the road: the point at ({:.0}, {:.0}) is not drivable ground (paint it drivable first)",
                            px.x, px.y
                        )));
                    }
                }
                let points = self.ground_points(pixels, "a lane")?;
                self.scene.meta.lanes.push(Lane {
                    points,
                    speed_limit: speed_limit.clamp(1.0, 40.0),
                });
            }
            Edit::RemoveLane(i) => {
                if *i >= meta.lanes.len() {
                    return Err(Refused(format!("there is no lane {i}")));
                }
                meta.lanes.remove(*i);
            }
            Edit::ReverseLane(i) => {
                let lane = meta
                    .lanes
                    .get_mut(*i)
                    .ok_or_else(|| Refused(format!("there is no lane {i}")))?;
                lane.points.reverse();
            }
            Edit::Street(kind) => {
                // A shared street's lanes are driven at walking pace; a road's lanes at
                // walking pace (a shared street's, once) at a road's. A path's and a
                // pedestrian place's are not driven: they keep theirs for a change back.
                let walking = StreetKind::Shared.speed_limit();
                for lane in &mut meta.lanes {
                    match kind {
                        StreetKind::Shared => lane.speed_limit = walking,
                        StreetKind::Road if lane.speed_limit <= walking + 1e-3 => {
                            lane.speed_limit = StreetKind::Road.speed_limit()
                        }
                        _ => {}
                    }
                }
                meta.street = *kind;
            }
            Edit::LaneSpeed { lane, speed_limit } => {
                if !(1.0..=40.0).contains(speed_limit) {
                    return Err(Refused(format!(
                        "a speed limit of {speed_limit} m/s: give 1 to 40 m/s"
                    )));
                }
                meta.lanes
                    .get_mut(*lane)
                    .ok_or_else(|| Refused(format!("there is no lane {lane}")))?
                    .speed_limit = *speed_limit;
            }
            Edit::AddCrosswalk(pixels) => {
                if pixels.len() < 3 {
                    return Err(Refused("a crosswalk needs three corners or more".into()));
                }
                let polygon = self.ground_points(pixels, "a crosswalk")?;
                self.scene.meta.crosswalks.push(Crosswalk { polygon });
            }
            Edit::RemoveCrosswalk(i) => {
                if *i >= meta.crosswalks.len() {
                    return Err(Refused(format!("there is no crosswalk {i}")));
                }
                meta.crosswalks.remove(*i);
            }
            Edit::AddOrigin(px) => {
                if !matches!(self.label_at(*px), Some(Label::Walkable | Label::Crosswalk)) {
                    return Err(Refused(
                        "an origin off the walkable ground: people could not start there".into(),
                    ));
                }
                let p = self.ground_points(&[*px], "an origin")?[0];
                self.scene.meta.od_pool.push(p);
            }
            Edit::RemoveOrigin(i) => {
                if *i >= meta.od_pool.len() {
                    return Err(Refused(format!("there is no origin {i}")));
                }
                meta.od_pool.remove(*i);
            }
            Edit::MovePoint { point, to } => {
                // The ground each kind of point needs, and what to say when it is not there.
                let (allowed, refusal): (&[Label], &str) = match point {
                    Point::Lane { .. } => (
                        &[Label::Drivable, Label::Crosswalk],
                        "a lane off the road: drop its point on drivable ground",
                    ),
                    Point::Origin(_) => (
                        &[Label::Walkable, Label::Crosswalk],
                        "an origin off the walkable ground: people could not start there",
                    ),
                    Point::Crosswalk { .. } => (&[], ""),
                };
                if !allowed.is_empty() && !self.label_at(*to).is_some_and(|l| allowed.contains(&l))
                {
                    return Err(Refused(refusal.into()));
                }
                let p = self.ground_points(&[*to], "a moved point")?[0];
                let meta = &mut self.scene.meta;
                let slot = match *point {
                    Point::Lane { lane, point } => meta
                        .lanes
                        .get_mut(lane)
                        .and_then(|l| l.points.get_mut(point)),
                    Point::Crosswalk { crosswalk, corner } => meta
                        .crosswalks
                        .get_mut(crosswalk)
                        .and_then(|c| c.polygon.get_mut(corner)),
                    Point::Origin(i) => meta.od_pool.get_mut(i),
                };
                *slot.ok_or_else(|| Refused(format!("there is no {point:?} to move")))? = p;
            }
        }
        Ok(())
    }

    /// A scene the simulation can use: walkable ground left, and valid as a scene file.
    fn usable(&self) -> Result<(), Refused> {
        let walkable = self
            .scene
            .labels
            .pixels()
            .filter(|p| p[0] == Label::Walkable.id() || p[0] == Label::Crosswalk.id())
            .count();
        if walkable == 0 {
            return Err(Refused(
                "no walkable ground would be left: people would have nowhere to walk".into(),
            ));
        }
        io::validate(&self.scene, std::path::Path::new("scene.json"))
            .map_err(|e| Refused(format!("the scene would not be valid: {e}")))
    }
}

/// The camera's pitch (down positive) and roll, degrees, that put the horizon through photo
/// pixels `a` and `b` (apart): the ground's normal is perpendicular to both their rays.
pub fn horizon_through(k: &crate::scene::Intrinsics, a: Vec2, b: Vec2) -> Option<(f32, f32)> {
    if a.distance(b) < 1.0 || !(a.is_finite() && b.is_finite()) {
        return None;
    }
    let ray = |p: Vec2| Vec3::new((p.x - k.cx) / k.fx, (p.y - k.cy) / k.fy, 1.0);
    let mut n = ray(a).cross(ray(b)).try_normalize()?;
    // The normal points down from the camera to the ground (+y in camera axes).
    if n.y < 0.0 {
        n = -n;
    }
    let up = -n;
    Some(((-up.z).asin().to_degrees(), up.x.atan2(-up.y).to_degrees()))
}

/// The sun's azimuth (as [`Edit::Sun`] takes it) for a shadow that runs on the ground from
/// under photo pixel `from` to under `to`: the sun is behind the shadow.
pub fn shadow_azimuth(scene: &Scene, from: Vec2, to: Vec2) -> Option<f32> {
    let plane = &scene.meta.ground_plane;
    let k = &scene.meta.intrinsics;
    let frame = crate::scene::GroundFrame::new(plane);
    let a = frame.to_world(plane.intersect(k, from)?);
    let b = frame.to_world(plane.intersect(k, to)?);
    let d = b - a;
    (Vec2::new(d.x, d.z).length() > 0.05).then(|| (-d.x).atan2(d.z).to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{DemoParams, render};

    fn demo() -> Scene {
        render(&DemoParams {
            width: 160,
            height: 90,
            ..Default::default()
        })
    }

    fn count(s: &Scene, l: Label) -> usize {
        s.labels.pixels().filter(|p| p[0] == l.id()).count()
    }

    /// Road pixels of the demo, nearest the camera first.
    fn road(s: &Scene) -> Vec<Vec2> {
        let mut r: Vec<(u32, u32)> = s
            .labels
            .enumerate_pixels()
            .filter(|(_, _, p)| p[0] == Label::Drivable.id())
            .map(|(x, y, _)| (x, y))
            .collect();
        r.sort_by_key(|&(x, y)| (u32::MAX - y, x));
        r.into_iter()
            .map(|(x, y)| Vec2::new(x as f32, y as f32))
            .collect()
    }

    #[test]
    fn painting_changes_labels_and_undo_redo_restore_them() {
        let mut e = Editor::new(demo());
        let before = e.scene.labels.clone();
        let walk = count(&e.scene, Label::Walkable);
        let at = road(&e.scene)[0];
        e.apply(Edit::Paint {
            label: Label::Walkable,
            from: at,
            to: at,
            radius: 6.0,
        })
        .unwrap();
        assert!(count(&e.scene, Label::Walkable) > walk);
        assert_eq!(e.scene.meta.provenance.estimators["regions"], EDITED);
        let after = e.scene.labels.clone();
        assert!(e.undo());
        assert_eq!(e.scene.labels, before);
        assert!(e.redo());
        assert_eq!(e.scene.labels, after);
        assert!(!e.redo());
        // A stroke of several segments is one undo step.
        let r = road(&e.scene);
        let n = r.len();
        e.stroke(Label::Obstacle, r[n / 2], r[n / 3], 2.0).unwrap();
        e.stroke(Label::Obstacle, r[n / 3], r[n / 4], 2.0).unwrap();
        e.end_gesture();
        assert!(count(&e.scene, Label::Obstacle) > 0);
        assert!(e.undo());
        assert_eq!(e.scene.labels, after);
    }

    #[test]
    fn edits_that_break_the_scene_are_refused_and_change_nothing() {
        let mut e = Editor::new(demo());
        let (labels, meta) = (e.scene.labels.clone(), e.scene.meta.clone());
        let no_ground = e.apply(Edit::Paint {
            label: Label::Building,
            from: Vec2::new(80.0, 45.0),
            to: Vec2::new(80.0, 45.0),
            radius: 500.0,
        });
        assert!(no_ground.unwrap_err().0.contains("no walkable ground"));
        let under = e.apply(Edit::Horizon {
            pitch_deg: -80.0,
            roll_deg: 0.0,
        });
        assert!(under.is_err(), "{under:?}");
        let sky_lane = e.apply(Edit::AddLane {
            pixels: vec![Vec2::new(10.0, 2.0), Vec2::new(150.0, 2.0)],
            speed_limit: 10.0,
        });
        assert!(sky_lane.unwrap_err().0.contains("off the road"));
        assert!(e.apply(Edit::CameraHeight(-1.0)).is_err());
        assert_eq!(e.scene.labels, labels);
        assert_eq!(e.scene.meta, meta);
        assert!(!e.can_undo());
    }

    #[test]
    fn camera_height_scales_the_scene_and_saves_and_loads() {
        let mut e = Editor::new(demo());
        let h = e.scene.meta.ground_plane.camera_height();
        let lane0 = e.scene.meta.lanes[0].points[0];
        e.apply(Edit::CameraHeight(2.0 * h)).unwrap();
        assert!((e.scene.meta.ground_plane.camera_height() - 2.0 * h).abs() < 1e-4);
        assert!((e.scene.meta.lanes[0].points[0] - 2.0 * lane0).length() < 1e-4);
        e.apply(Edit::Sun {
            azimuth_deg: 30.0,
            elevation_deg: 40.0,
            overcast: false,
        })
        .unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("edited");
        e.save(&dir).unwrap();
        let back = io::load(&dir).unwrap();
        assert_eq!(back.meta.provenance.estimators["camera_height"], EDITED);
        assert_eq!(back.meta.provenance.estimators["sun"], EDITED);
        assert!((back.meta.ground_plane.camera_height() - 2.0 * h).abs() < 1e-4);
        assert!(e.undo() && e.undo());
        assert!((e.scene.meta.ground_plane.camera_height() - h).abs() < 1e-5);
    }

    #[test]
    fn an_edit_moves_the_simulations_ground() {
        use crate::scene::bev::WALKABLE;
        use crate::simulate::{SimSettings, ground::ground_from_scene};
        let mut e = Editor::new(demo());
        let settings = SimSettings::default();
        let ground = ground_from_scene(&e.scene, &settings);
        let before = ground.bev.area(WALKABLE);
        // Paint the nearest part of the road walkable.
        for at in road(&e.scene).into_iter().step_by(40).take(12) {
            e.apply(Edit::Paint {
                label: Label::Walkable,
                from: at,
                to: at,
                radius: 5.0,
            })
            .unwrap();
        }
        let edited = ground_from_scene(&e.scene, &settings);
        let after = edited.bev.area(WALKABLE);
        assert!(after > before + 1.0, "walkable {before} -> {after} m2");
        // The goals' fields are solved anew on the new ground: the painted road is reached
        // (finite time) where it was a wall before.
        let reached = |g: &crate::simulate::Ground| {
            g.static_potentials
                .iter()
                .map(|f| f.iter().filter(|t| t.is_finite()).count())
                .sum::<usize>()
        };
        assert!(
            reached(&edited) > reached(&ground),
            "fields reach {} -> {} cells",
            reached(&ground),
            reached(&edited)
        );
        // A lane drawn on what is left of the road, then removed.
        let road = road(&e.scene);
        let n = e.scene.meta.lanes.len();
        e.apply(Edit::AddLane {
            pixels: vec![road[0], road[road.len() - 1]],
            speed_limit: 8.0,
        })
        .unwrap();
        assert_eq!(e.scene.meta.lanes.len(), n + 1);
        e.apply(Edit::RemoveLane(n)).unwrap();
        assert_eq!(e.scene.meta.lanes.len(), n);
        // The street called a pedestrian place: nobody drives, its road is walked.
        assert!(!ground_from_scene(&e.scene, &settings).lanes.is_empty());
        e.apply(Edit::Street(StreetKind::Pedestrian)).unwrap();
        let car_free = ground_from_scene(&e.scene, &settings);
        assert!(car_free.lanes.is_empty(), "{} lanes", car_free.lanes.len());
        assert!(car_free.bev.area(WALKABLE) > after + 50.0);
    }

    #[test]
    fn the_horizon_through_two_pixels_gives_the_pose_back() {
        let s = demo();
        let k = s.meta.intrinsics;
        for (pitch, roll) in [(5.0f32, 3.0f32), (-4.0, -8.0), (20.0, 0.0)] {
            let plane = GroundPlane::from_pose(1.6, pitch.to_radians(), roll.to_radians());
            let at = |x: f32| Vec2::new(x, plane.horizon_row(&k, x).unwrap());
            let (p, r) = horizon_through(&k, at(0.0), at(159.0)).unwrap();
            assert!(
                (p - pitch).abs() < 1e-3 && (r - roll).abs() < 1e-3,
                "{p} {r}"
            );
            // Either order of the two points.
            let (p2, r2) = horizon_through(&k, at(140.0), at(10.0)).unwrap();
            assert!((p2 - p).abs() < 1e-3 && (r2 - r).abs() < 1e-3);
        }
        assert!(horizon_through(&k, Vec2::ONE, Vec2::ONE).is_none());
    }

    #[test]
    fn a_shadow_dragged_on_the_ground_points_away_from_the_sun() {
        let s = demo();
        let (plane, k) = (s.meta.ground_plane, s.meta.intrinsics);
        let frame = crate::scene::GroundFrame::new(&plane);
        for az in [40.0f32, -120.0, 170.0] {
            let sun = crate::reconstruct::sun::from_angles(&plane, az, 30.0);
            let to_sun = frame.dir_to_world(sun.direction);
            let away = -Vec3::new(to_sun.x, 0.0, to_sun.z).normalize();
            let foot = Vec3::new(0.5, 0.0, -12.0);
            let pixel = |w: Vec3| k.project(frame.to_camera(w)).unwrap();
            let got = shadow_azimuth(&s, pixel(foot), pixel(foot + 2.0 * away)).unwrap();
            let err = (got - az + 540.0).rem_euclid(360.0) - 180.0;
            assert!(err.abs() < 0.5, "azimuth {az}: {got}");
        }
    }

    #[test]
    fn points_move_on_their_ground_and_a_drag_is_one_undo_step() {
        let mut e = Editor::new(demo());
        let before = e.scene.meta.clone();
        let road = road(&e.scene);
        let (a, b) = (road[road.len() / 2], road[road.len() / 3]);
        let point = Point::Lane { lane: 0, point: 0 };
        e.drag(Edit::MovePoint { point, to: a }).unwrap();
        e.drag(Edit::MovePoint { point, to: b }).unwrap();
        e.end_gesture();
        let k = e.scene.meta.intrinsics;
        let at = e.scene.meta.lanes[0].points[0];
        assert!(k.project(at).unwrap().distance(b) < 0.01, "{at}");
        assert_eq!(e.scene.meta.provenance.estimators["lanes"], EDITED);
        // A lane point dropped off the road is refused; the lane stays where it was.
        let walk = e
            .scene
            .labels
            .enumerate_pixels()
            .find(|(_, y, p)| p[0] == Label::Walkable.id() && *y > 60)
            .map(|(x, y, _)| Vec2::new(x as f32, y as f32))
            .unwrap();
        let off = e.drag(Edit::MovePoint { point, to: walk });
        assert!(off.unwrap_err().0.contains("off the road"));
        assert_eq!(e.scene.meta.lanes[0].points[0], at);
        // Origins move onto walkable ground; a missing point is refused.
        e.apply(Edit::MovePoint {
            point: Point::Origin(0),
            to: walk,
        })
        .unwrap();
        assert!(
            e.apply(Edit::MovePoint {
                point: Point::Origin(999),
                to: walk
            })
            .is_err()
        );
        // A lane reversed and slowed, then both undone.
        let lane = e.scene.meta.lanes[0].clone();
        e.apply(Edit::ReverseLane(0)).unwrap();
        assert_eq!(
            e.scene.meta.lanes[0].points[0],
            *lane.points.last().unwrap()
        );
        e.apply(Edit::LaneSpeed {
            lane: 0,
            speed_limit: 5.0,
        })
        .unwrap();
        assert_eq!(e.scene.meta.lanes[0].speed_limit, 5.0);
        assert!(
            e.apply(Edit::LaneSpeed {
                lane: 0,
                speed_limit: 0.0
            })
            .is_err()
        );
        assert!(e.undo() && e.undo());
        assert_eq!(e.scene.meta.lanes[0], lane);
        // The street called a shared street, then a pedestrian place, then a road again: its
        // lanes slow to walking pace and take a road's speed back, a pedestrian place leaves
        // them as they are.
        let road_speed = StreetKind::Road.speed_limit();
        assert_eq!(e.scene.meta.street, StreetKind::Road);
        e.apply(Edit::Street(StreetKind::Shared)).unwrap();
        assert_eq!(e.scene.meta.street, StreetKind::Shared);
        assert_eq!(
            e.scene.meta.lanes[0].speed_limit,
            StreetKind::Shared.speed_limit()
        );
        assert_eq!(e.scene.meta.provenance.estimators["street"], EDITED);
        e.apply(Edit::Street(StreetKind::Pedestrian)).unwrap();
        assert_eq!(e.scene.meta.street, StreetKind::Pedestrian);
        assert_eq!(
            e.scene.meta.lanes[0].speed_limit,
            StreetKind::Shared.speed_limit()
        );
        e.apply(Edit::Street(StreetKind::Road)).unwrap();
        assert_eq!(e.scene.meta.lanes[0].speed_limit, road_speed);
        assert!(e.undo() && e.undo() && e.undo());
        assert_eq!(e.scene.meta.street, StreetKind::Road);
        assert_eq!(e.scene.meta.lanes[0], lane);
        // Slider drags: many heights, one step.
        for h in [1.7, 1.8, 1.9, 2.0] {
            e.drag(Edit::CameraHeight(h)).unwrap();
        }
        e.end_gesture();
        assert!(e.undo() && e.undo() && e.undo());
        assert_eq!(e.scene.meta, before);
        assert!(!e.can_undo());
    }
}
