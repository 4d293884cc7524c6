//! The people's clips, made from foot placements rather than joint curves: a walk whose stance
//! foot stays put on the ground while the body passes over it (heel strike, flat foot, heel
//! off, toe off), and an idle stance for waiting at a crosswalk. Legs reach their feet by
//! two-bone inverse kinematics; arms hang and swing opposite the legs.
//!
//! Everything is in the model's rest frame (metres, Y up, facing +Z). The walk is authored for
//! a body that travels `cycle_distance` per cycle; the renderer plays it at the rate the agent's
//! speed asks for (`agents::CYCLE_DISTANCE_PER_HEIGHT`), so the feet do not slide.

use std::f32::consts::{PI, TAU};

use glam::{Quat, Vec3};

/// A skeleton in its rest pose: joint head positions in model space, parents first.
#[derive(Clone, Debug)]
pub struct Skeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub rest: Vec<Vec3>,
}

impl Skeleton {
    pub fn index(&self, name: &str) -> usize {
        self.names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("the game_engine skeleton has a bone {name}"))
    }

    /// Global joint positions and rotations of a pose (forward kinematics).
    pub fn global(&self, pose: &Pose) -> (Vec<Vec3>, Vec<Quat>) {
        let n = self.names.len();
        let mut pos = vec![Vec3::ZERO; n];
        let mut rot = vec![Quat::IDENTITY; n];
        for i in 0..n {
            let (pp, pr, pr_rest) = match self.parents[i] {
                Some(p) => (pos[p], rot[p], self.rest[p]),
                None => (Vec3::ZERO, Quat::IDENTITY, Vec3::ZERO),
            };
            let offset = if i == pose.moved {
                pose.offset
            } else {
                Vec3::ZERO
            };
            pos[i] = pp + pr * (self.rest[i] - pr_rest + offset);
            rot[i] = pr * pose.rotations[i];
        }
        (pos, rot)
    }
}

/// A pose: every joint's local rotation (rest is identity) and one joint's translation offset
/// from its rest (the pelvis).
#[derive(Clone, Debug)]
pub struct Pose {
    pub rotations: Vec<Quat>,
    pub moved: usize,
    pub offset: Vec3,
}

/// A clip sampled at even times over one loop (the last sample equals the first).
#[derive(Clone, Debug)]
pub struct Clip {
    pub name: &'static str,
    pub duration: f32,
    /// Metres the body travels per cycle (walks only).
    pub cycle_distance: Option<f32>,
    pub poses: Vec<Pose>,
}

impl Clip {
    pub fn times(&self) -> Vec<f32> {
        let n = self.poses.len();
        (0..n)
            .map(|i| self.duration * i as f32 / (n - 1) as f32)
            .collect()
    }
}

/// Where the feet touch the ground, per side (left, right): the heel's ground point.
#[derive(Clone, Copy, Debug)]
pub struct Feet {
    pub heels: [Vec3; 2],
}

/// Fraction of the cycle a foot is on the ground.
pub const STANCE: f32 = 0.6;
/// Stance fractions: heel rocker until, heel off from.
const HEEL_ROCKER_END: f32 = 0.1;
const HEEL_OFF: f32 = 0.55;
const HEEL_STRIKE_PITCH: f32 = -16.0 * PI / 180.0;
const TOE_OFF_PITCH: f32 = 38.0 * PI / 180.0;

struct Bones {
    pelvis: usize,
    spine: [usize; 3],
    neck: usize,
    head: usize,
    thigh: [usize; 2],
    calf: [usize; 2],
    foot: [usize; 2],
    ball: [usize; 2],
    upperarm: [usize; 2],
    lowerarm: [usize; 2],
}

impl Bones {
    fn of(s: &Skeleton) -> Self {
        let lr = |b: &str| [s.index(&format!("{b}_l")), s.index(&format!("{b}_r"))];
        Self {
            pelvis: s.index("pelvis"),
            spine: [
                s.index("spine_01"),
                s.index("spine_02"),
                s.index("spine_03"),
            ],
            neck: s.index("neck_01"),
            head: s.index("head"),
            thigh: lr("thigh"),
            calf: lr("calf"),
            foot: lr("foot"),
            ball: lr("ball"),
            upperarm: lr("upperarm"),
            lowerarm: lr("lowerarm"),
        }
    }
}

fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Target global rotations of some joints; the others keep their parent's (local identity).
struct Targets {
    global: Vec<Option<Quat>>,
    offset: Vec3,
}

impl Targets {
    fn new(n: usize) -> Self {
        Self {
            global: vec![None; n],
            offset: Vec3::ZERO,
        }
    }

    fn into_pose(self, s: &Skeleton, pelvis: usize) -> Pose {
        let n = s.names.len();
        let mut global = vec![Quat::IDENTITY; n];
        let mut local = vec![Quat::IDENTITY; n];
        for i in 0..n {
            let parent = s.parents[i].map_or(Quat::IDENTITY, |p| global[p]);
            global[i] = self.global[i].unwrap_or(parent);
            local[i] = (parent.inverse() * global[i]).normalize();
        }
        Pose {
            rotations: local,
            moved: pelvis,
            offset: self.offset,
        }
    }
}

/// Knee position for a hip and an ankle target, the knee bending toward `pole`.
fn knee(hip: Vec3, ankle: Vec3, l1: f32, l2: f32, pole: Vec3) -> Vec3 {
    let d = ankle - hip;
    let len = d.length().clamp((l1 - l2).abs() + 1e-4, (l1 + l2) * 0.9999);
    let dir = d.normalize();
    let a = (l1 * l1 - l2 * l2 + len * len) / (2.0 * len);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let bend = (pole - dir * pole.dot(dir)).normalize_or(Vec3::Z);
    hip + dir * a + bend * h
}

/// Thigh, calf and foot global rotations that put the ankle at `ankle` with the foot pitched.
fn leg(s: &Skeleton, b: &Bones, side: usize, hip: Vec3, ankle: Vec3, pitch: f32, t: &mut Targets) {
    let (th, ca, fo) = (b.thigh[side], b.calf[side], b.foot[side]);
    let rest_thigh = s.rest[ca] - s.rest[th];
    let rest_calf = s.rest[fo] - s.rest[ca];
    let k = knee(hip, ankle, rest_thigh.length(), rest_calf.length(), Vec3::Z);
    let q_thigh = Quat::from_rotation_arc(rest_thigh.normalize(), (k - hip).normalize());
    let q_calf = Quat::from_rotation_arc(
        (q_thigh * rest_calf).normalize(),
        (ankle - k).normalize_or(Vec3::NEG_Y),
    ) * q_thigh;
    t.global[th] = Some(q_thigh);
    t.global[ca] = Some(q_calf);
    t.global[fo] = Some(Quat::from_rotation_x(pitch));
}

/// Upper and lower arm global rotations: hanging beside the body, swung by `swing` (forward
/// positive) and bent at the elbow by `elbow`.
fn arm(s: &Skeleton, b: &Bones, side: usize, out: f32, swing: f32, elbow: f32, t: &mut Targets) {
    let (ua, la) = (b.upperarm[side], b.lowerarm[side]);
    let hand = s
        .parents
        .iter()
        .position(|p| *p == Some(la))
        .expect("the lower arm has a hand");
    let sign = if side == 0 { 1.0 } else { -1.0 };
    let dir = |forward: f32, out: f32| {
        Vec3::new(
            sign * out.sin(),
            -forward.cos() * out.cos(),
            forward.sin() * out.cos(),
        )
    };
    let rest_upper = (s.rest[la] - s.rest[ua]).normalize();
    let rest_lower = (s.rest[hand] - s.rest[la]).normalize();
    let q_upper = Quat::from_rotation_arc(rest_upper, dir(swing, out));
    let q_lower = Quat::from_rotation_arc(
        (q_upper * rest_lower).normalize(),
        dir(swing + elbow, out * 0.6),
    ) * q_upper;
    t.global[ua] = Some(q_upper);
    t.global[la] = Some(q_lower);
}

/// How far the arms hang out from the body (heavier bodies need more room), radians.
pub fn arm_out(weight: f32) -> f32 {
    (8.0 + 10.0 * (weight - 0.5).max(0.0)).to_radians()
}

/// The walk, one cycle of `cycle_distance` metres, `samples` poses.
pub fn walk(s: &Skeleton, feet: Feet, cycle_distance: f32, arm_out: f32, samples: usize) -> Clip {
    let b = Bones::of(s);
    let height_scale = (s.rest[b.head].y / 1.6).max(0.5);
    let lift = 0.07 * height_scale;
    // Left heel strikes at phase 0, the right at 0.5.
    let foot_state = |side: usize, phase: f32| -> (Vec3, f32, f32) {
        let ankle_rest = s.rest[b.foot[side]];
        let ball_rest = s.rest[b.ball[side]];
        let heel = feet.heels[side];
        let stance_pose = |st: f32| -> (Vec3, f32, f32) {
            let u = Vec3::new(0.0, 0.0, STANCE * cycle_distance * (0.5 - st));
            let (pivot, pitch) = if st < HEEL_ROCKER_END {
                (
                    heel,
                    HEEL_STRIKE_PITCH * (1.0 - smoothstep(st / HEEL_ROCKER_END)),
                )
            } else if st > HEEL_OFF {
                (
                    ball_rest,
                    TOE_OFF_PITCH * smoothstep((st - HEEL_OFF) / (1.0 - HEEL_OFF)),
                )
            } else {
                (heel, 0.0)
            };
            let ankle = pivot + u + Quat::from_rotation_x(pitch) * (ankle_rest - pivot);
            // Toes stay flat on the ground once the heel is off.
            let toes = pitch.min(0.0);
            (ankle, pitch, toes)
        };
        let f = phase.rem_euclid(1.0);
        if f < STANCE {
            stance_pose(f / STANCE)
        } else {
            let sw = (f - STANCE) / (1.0 - STANCE);
            let (a0, p0, _) = stance_pose(1.0);
            let (a1, p1, _) = stance_pose(0.0);
            let e = smoothstep(sw);
            let mut ankle = a0.lerp(a1, e);
            ankle.y = a0.y + (a1.y - a0.y) * sw + lift * (PI * sw).sin();
            let pitch = p0 + (p1 - p0) * smoothstep(sw * 1.6);
            let toes = pitch * smoothstep(sw / 0.3);
            (ankle, pitch, toes)
        }
    };
    let yaw = |phase: f32| -(5f32.to_radians()) * (TAU * phase).cos();
    let hip_rest = |side: usize| s.rest[b.thigh[side]] - s.rest[b.pelvis];
    let leg_len = |side: usize| {
        (s.rest[b.calf[side]] - s.rest[b.thigh[side]]).length()
            + (s.rest[b.foot[side]] - s.rest[b.calf[side]]).length()
    };

    // Pelvis height: as high as both legs allow (a little under full reach), then smoothed
    // from below so that it never asks more reach than there is.
    const N: usize = 64;
    let reach: Vec<f32> = (0..N)
        .map(|i| {
            let phase = i as f32 / N as f32;
            let mut best = s.rest[b.pelvis].y - 0.006 * height_scale;
            for side in 0..2 {
                let (ankle, _, _) = foot_state(side, phase + 0.5 * side as f32);
                let hip = Quat::from_rotation_y(yaw(phase)) * hip_rest(side);
                let flat = Vec3::new(
                    s.rest[b.pelvis].x + hip.x - ankle.x,
                    0.0,
                    s.rest[b.pelvis].z + hip.z - ankle.z,
                );
                let l = 0.985 * leg_len(side);
                let up = (l * l - flat.length_squared()).max(0.0).sqrt();
                best = best.min(ankle.y + up - hip.y);
            }
            best
        })
        .collect();
    let window = |v: &[f32], r: usize, f: &dyn Fn(&[f32]) -> f32| -> Vec<f32> {
        (0..N)
            .map(|i| {
                let w: Vec<f32> = (0..=2 * r).map(|k| v[(i + N + k - r) % N]).collect();
                f(&w)
            })
            .collect()
    };
    let low = window(&reach, 4, &|w| {
        w.iter().cloned().fold(f32::INFINITY, f32::min)
    });
    let pelvis_y = window(&low, 4, &|w| w.iter().sum::<f32>() / w.len() as f32);
    let pelvis_at = |phase: f32| {
        let x = phase.rem_euclid(1.0) * N as f32;
        let i = x.floor() as usize % N;
        let t = x - x.floor();
        pelvis_y[i] * (1.0 - t) + pelvis_y[(i + 1) % N] * t
    };

    let poses = (0..samples)
        .map(|k| {
            let phase = k as f32 / (samples - 1) as f32;
            let mut t = Targets::new(s.names.len());
            let q_pelvis = Quat::from_rotation_y(yaw(phase));
            t.offset = Vec3::new(0.0, pelvis_at(phase) - s.rest[b.pelvis].y, 0.0);
            t.global[b.pelvis] = Some(q_pelvis);
            // Shoulders turn against the hips; the head looks ahead.
            t.global[b.spine[0]] = Some(Quat::from_rotation_y(0.5 * yaw(phase)));
            t.global[b.spine[2]] =
                Some(Quat::from_rotation_y(-0.8 * yaw(phase)) * Quat::from_rotation_x(0.04));
            t.global[b.neck] = Some(Quat::IDENTITY);
            t.global[b.head] = Some(Quat::IDENTITY);
            let pelvis_pos = s.rest[b.pelvis] + t.offset;
            for side in 0..2 {
                let (ankle, pitch, toes) = foot_state(side, phase + 0.5 * side as f32);
                let hip = pelvis_pos + q_pelvis * hip_rest(side);
                leg(s, &b, side, hip, ankle, pitch, &mut t);
                t.global[b.ball[side]] = Some(Quat::from_rotation_x(toes));
                // The arm swings with the opposite leg: back while its own leg is forward.
                let sign = if side == 0 { -1.0 } else { 1.0 };
                let swing = sign * 16f32.to_radians() * (TAU * phase).cos();
                let elbow = (14.0 + 14.0 * (swing / 16f32.to_radians()).max(0.0)).to_radians();
                arm(s, &b, side, arm_out, swing, elbow, &mut t);
            }
            t.into_pose(s, b.pelvis)
        })
        .collect();
    Clip {
        name: "Walk",
        duration: 1.0,
        cycle_distance: Some(cycle_distance),
        poses,
    }
}

/// Standing: feet planted, a slow weight shift, breathing, the head looking around.
pub fn idle(s: &Skeleton, arm_out: f32, samples: usize) -> Clip {
    let b = Bones::of(s);
    const DURATION: f32 = 4.0;
    let height_scale = (s.rest[b.head].y / 1.6).max(0.5);
    let poses = (0..samples)
        .map(|k| {
            let phase = k as f32 / (samples - 1) as f32;
            let mut t = Targets::new(s.names.len());
            t.offset = Vec3::new(
                0.012 * height_scale * (TAU * phase).sin(),
                -0.012 * height_scale,
                0.0,
            );
            t.global[b.pelvis] = Some(Quat::from_rotation_z(0.02 * (TAU * phase).sin()));
            t.global[b.spine[2]] = Some(Quat::from_rotation_x(0.015 * (2.0 * TAU * phase).sin()));
            t.global[b.neck] = Some(Quat::IDENTITY);
            t.global[b.head] = Some(Quat::from_rotation_y(0.25 * (TAU * phase).sin()));
            let pelvis_pos = s.rest[b.pelvis] + t.offset;
            let q_pelvis = t.global[b.pelvis].unwrap_or_default();
            for side in 0..2 {
                let hip = pelvis_pos + q_pelvis * (s.rest[b.thigh[side]] - s.rest[b.pelvis]);
                leg(s, &b, side, hip, s.rest[b.foot[side]], 0.0, &mut t);
                t.global[b.ball[side]] = Some(Quat::IDENTITY);
                let sway = 0.03 * (TAU * phase + side as f32).sin();
                arm(s, &b, side, arm_out, sway, 12f32.to_radians(), &mut t);
            }
            t.into_pose(s, b.pelvis)
        })
        .collect();
    Clip {
        name: "Idle",
        duration: DURATION,
        cycle_distance: None,
        poses,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal game_engine-like skeleton: pelvis, spine, head, legs with feet and toes, arms.
    pub(crate) fn skeleton() -> (Skeleton, Feet) {
        let mut names = vec![];
        let mut parents = vec![];
        let mut rest = vec![];
        let mut add = |n: &str, p: Option<usize>, at: [f32; 3]| {
            names.push(n.to_string());
            parents.push(p);
            rest.push(Vec3::from(at));
            names.len() - 1
        };
        let root = add("Root", None, [0.0, 0.0, 0.0]);
        let pelvis = add("pelvis", Some(root), [0.0, 1.0, 0.0]);
        let s1 = add("spine_01", Some(pelvis), [0.0, 1.1, 0.0]);
        let s2 = add("spine_02", Some(s1), [0.0, 1.2, 0.0]);
        let s3 = add("spine_03", Some(s2), [0.0, 1.3, 0.0]);
        let neck = add("neck_01", Some(s3), [0.0, 1.5, 0.0]);
        add("head", Some(neck), [0.0, 1.6, 0.0]);
        for (sfx, x) in [("l", 0.1f32), ("r", -0.1)] {
            let th = add(&format!("thigh_{sfx}"), Some(pelvis), [x, 0.95, 0.0]);
            let ca = add(&format!("calf_{sfx}"), Some(th), [x, 0.5, 0.01]);
            let fo = add(&format!("foot_{sfx}"), Some(ca), [x, 0.08, 0.0]);
            add(&format!("ball_{sfx}"), Some(fo), [x, 0.02, 0.15]);
            let cl = add(&format!("clavicle_{sfx}"), Some(s3), [x * 0.2, 1.45, 0.0]);
            let ua = add(&format!("upperarm_{sfx}"), Some(cl), [x * 1.8, 1.45, 0.0]);
            let la = add(&format!("lowerarm_{sfx}"), Some(ua), [x * 3.6, 1.25, 0.0]);
            add(&format!("hand_{sfx}"), Some(la), [x * 5.0, 1.05, 0.0]);
        }
        let feet = Feet {
            heels: [Vec3::new(0.1, 0.0, -0.05), Vec3::new(-0.1, 0.0, -0.05)],
        };
        (
            Skeleton {
                names,
                parents,
                rest,
            },
            feet,
        )
    }

    #[test]
    fn the_stance_foot_stays_put_while_the_body_passes() {
        let (s, feet) = skeleton();
        let d = 1.4;
        let clip = walk(&s, feet, d, arm_out(0.5), 121);
        let ball = s.index("ball_l");
        let foot = s.index("foot_l");
        let times = clip.times();
        // World position: the body moves forward d per cycle.
        let world = |k: usize, j: usize| {
            let (p, _) = s.global(&clip.poses[k]);
            p[j] + Vec3::Z * d * times[k] / clip.duration
        };
        // Flat-foot part of the left stance: the ankle is still; heel-off: the ball is.
        let k_of = |st: f32| (st * STANCE * 120.0).round() as usize;
        let a0 = world(k_of(HEEL_ROCKER_END + 0.02), foot);
        for k in k_of(HEEL_ROCKER_END + 0.02)..=k_of(HEEL_OFF) {
            let a = world(k, foot);
            assert!((a - a0).length() < 0.01, "ankle slides at {k}: {a} vs {a0}");
        }
        let b0 = world(k_of(HEEL_OFF), ball);
        for k in k_of(HEEL_OFF)..=k_of(1.0) {
            let b = world(k, ball);
            assert!((b - b0).length() < 0.01, "ball slides at {k}: {b} vs {b0}");
            assert!((b.y - s.rest[ball].y).abs() < 0.01, "ball lifts at {k}");
        }
        // In the swing the foot clears the ground and travels forward.
        let mid = world(k_of(1.0) + 24, foot);
        assert!(mid.y > s.rest[foot].y + 0.03, "swing lift {}", mid.y);
        assert!(world(120, foot).z > b0.z, "the foot moves on");
    }

    #[test]
    fn knees_bend_forward_and_the_clips_loop() {
        let (s, feet) = skeleton();
        let clip = walk(&s, feet, 1.4, arm_out(0.5), 31);
        let (th, ca, fo) = (s.index("thigh_r"), s.index("calf_r"), s.index("foot_r"));
        for pose in &clip.poses {
            let (p, _) = s.global(pose);
            // The knee is in front of the hip-ankle line.
            let line = (p[fo] - p[th]).normalize();
            let off = p[ca] - p[th] - line * (p[ca] - p[th]).dot(line);
            assert!(off.z >= -1e-3, "knee bends backward: {off}");
        }
        for c in [&clip, &idle(&s, arm_out(0.5), 17)] {
            let (first, last) = (&c.poses[0], &c.poses[c.poses.len() - 1]);
            for (a, b) in first.rotations.iter().zip(&last.rotations) {
                assert!(a.dot(*b).abs() > 0.9999, "{} does not loop", c.name);
            }
        }
    }

    #[test]
    fn standing_feet_do_not_move_and_arms_hang() {
        let (s, _) = skeleton();
        let clip = idle(&s, arm_out(0.5), 17);
        let (fo, hand) = (s.index("foot_l"), s.index("hand_l"));
        for pose in &clip.poses {
            let (p, _) = s.global(pose);
            assert!((p[fo] - s.rest[fo]).length() < 0.005);
            // Hands below the elbows, near the body's side.
            assert!(p[hand].y < s.rest[s.index("lowerarm_l")].y);
            assert!(p[hand].x < 0.5);
        }
    }
}
