//! Model fitting over all views at once: Levenberg–Marquardt on the body's pose.
//!
//! Terms, all in metres:
//! - **data**: every foreground point's signed distance to the nearest capsule surface, with
//!   a Huber loss (flying pixels and the model's shape error are not Gaussian). A point goes to
//!   the capsule nearest it, one whose clothes its colour does not match counting a few
//!   centimetres farther, when the views carry colour ([`super::colour`]);
//! - **silhouette** (free space): points along every capsule's axis must project inside each
//!   view's silhouette; outside, the residual is the distance to it (see [`super::view`]);
//! - **prior**: each joint's rotation and the root stay near the prediction (zero velocity: the
//!   last frame), weakly — a strong temporal prior locks errors in;
//! - **hinges**: elbows and knees do not bend backwards past straight.
//!
//! Correspondences (nearest capsule, axis point) and silhouette lookups are frozen at each
//! linearisation point, as in articulated ICP; a step is kept only when the energy falls.

use glam::Vec3;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::body::{
    BodyModel, Capsule, LENGTH_GROUPS, LENGTH_PARAMS_START, PARAMS, Pose, capsule_distance,
    closest_on_segment, length_group, rotation_param, with_length_steps,
};
use super::colour::CapsuleMask;
use super::view::DepthView;
use crate::skeleton::Skeleton;
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions};

/// Weights and limits of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSettings {
    pub iterations: usize,
    /// Data residuals beyond this are down-weighted (Huber), metres.
    pub huber_m: f32,
    /// Points farther than this from every capsule are ignored (another person, a prop).
    pub outlier_m: f32,
    /// Weight of a silhouette residual relative to one data point.
    pub silhouette_weight: f32,
    /// Weight of a joint's rotation (per radian) toward the prediction.
    pub rotation_prior: f32,
    /// Weight of the root position (per metre) toward the prediction.
    pub root_prior: f32,
    pub hinge_weight: f32,
    /// How much farther a capsule counts for a point whose colour its clothes do not have
    /// ([`super::colour`]): a skin-coloured point goes to a forearm up to this much farther than
    /// the chest, yet a lost forearm does not drag the other one across the body.
    pub colour_mismatch_m: f32,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            iterations: 10,
            huber_m: 0.02,
            outlier_m: 0.3,
            silhouette_weight: 50.0,
            rotation_prior: 0.3,
            root_prior: 0.3,
            hinge_weight: 20.0,
            colour_mismatch_m: 0.05,
        }
    }
}

/// Weight (per metre) of each bone length toward the registration's while lengths are estimated.
const LENGTH_PRIOR: f32 = 2.0;

/// Where along each capsule the silhouette term samples.
const AXIS_SAMPLES: [f32; 3] = [0.0, 0.5, 1.0];

/// The outcome of a fit.
#[derive(Clone, Debug)]
pub struct Fit {
    pub pose: Pose,
    /// The skeleton fitted with (changed only when lengths were estimated).
    pub skeleton: Skeleton,
    pub energy: f64,
    /// Per joint: the share of its capsules' silhouette samples that lie inside every view, a
    /// confidence in [0, 1].
    pub confidence: [f32; JOINT_COUNT],
}

/// Unknowns: the pose increment, then the bone-length groups.
const UNKNOWNS: usize = PARAMS + LENGTH_GROUPS;

/// Normal equations being accumulated.
struct Normal {
    jtj: Vec<f64>,
    jtr: Vec<f64>,
    energy: f64,
}

impl Normal {
    fn zero() -> Self {
        Self {
            jtj: vec![0.0; UNKNOWNS * UNKNOWNS],
            jtr: vec![0.0; UNKNOWNS],
            energy: 0.0,
        }
    }

    /// Adds one weighted residual with a sparse Jacobian row.
    #[inline]
    fn add(&mut self, row: &[(usize, f32)], residual: f32, weight: f32) {
        let (r, w) = (f64::from(residual), f64::from(weight));
        self.energy += w * r * r;
        for &(a, va) in row {
            let va = f64::from(va) * w;
            self.jtr[a] += va * r;
            for &(b, vb) in row {
                self.jtj[a * UNKNOWNS + b] += va * f64::from(vb);
            }
        }
    }

    fn merge(mut self, other: Self) -> Self {
        for (a, b) in self.jtj.iter_mut().zip(&other.jtj) {
            *a += b;
        }
        for (a, b) in self.jtr.iter_mut().zip(&other.jtr) {
            *a += b;
        }
        self.energy += other.energy;
        self
    }
}

/// A sparse Jacobian row of a body point's motion projected on `direction`: root translation,
/// `lever × direction` for every joint that moves the point, and, when `lengths` is on, the
/// bone lengths that carry it (`t` is the point's place along its capsule).
fn point_row(
    positions_m: &JointPositions,
    capsule: &Capsule,
    point_m: Vec3,
    direction: Vec3,
    lengths: bool,
    row: &mut Vec<(usize, f32)>,
) {
    row.clear();
    for k in 0..3 {
        row.push((k, direction[k]));
    }
    Pose::levers(positions_m, capsule.from, point_m, |j, lever| {
        let c = lever.cross(direction);
        let i = rotation_param(j);
        row.push((i, c.x));
        row.push((i + 1, c.y));
        row.push((i + 2, c.z));
    });
    if !lengths {
        return;
    }
    let bone = |joint: Joint| {
        let parent = joint.parent().map_or(joint, |p| p);
        (positions_m[joint.index()] - positions_m[parent.index()]).normalize_or_zero()
    };
    // Every bone above the capsule moves it whole; the capsule's own bone moves it by t.
    let mut child = capsule.from;
    while let Some(g) = length_group(child) {
        row.push((LENGTH_PARAMS_START + g, bone(child).dot(direction)));
        let Some(parent) = child.parent() else { break };
        child = parent;
    }
    if capsule.to != capsule.from
        && let Some(g) = length_group(capsule.to)
    {
        let (a, b) = (
            positions_m[capsule.from.index()],
            positions_m[capsule.to.index()],
        );
        let (_, t) = closest_on_segment(a, b, point_m);
        row.push((LENGTH_PARAMS_START + g, t * bone(capsule.to).dot(direction)));
    }
}

/// The capsule that best explains a point: the nearest, a capsule whose clothes the point's
/// colour does not match (outside `allowed`) counting `mismatch_m` farther. (index, signed
/// distance, axis point, outward normal, that cost in metres.)
#[inline]
pub(crate) fn nearest_capsule(
    model: &BodyModel,
    positions_m: &JointPositions,
    x: Vec3,
    allowed: CapsuleMask,
    mismatch_m: f32,
) -> (usize, f32, Vec3, Vec3, f32) {
    let mut best = (0, f32::INFINITY, Vec3::ZERO, Vec3::Y, f32::INFINITY);
    for (i, capsule) in model.capsules.iter().enumerate() {
        let (d, q, n) = capsule_distance(positions_m, capsule, x);
        // Signed: a point inside two capsules goes to the one it is deeper in.
        let cost_m = if allowed & (1 << i) == 0 {
            d + mismatch_m
        } else {
            d
        };
        if cost_m < best.4 {
            best = (i, d, q, n, cost_m);
        }
    }
    best
}

/// Accumulates every term at `pose`.
fn linearise(
    model: &BodyModel,
    pose: &Pose,
    prior: &Pose,
    lengths: Option<&Skeleton>,
    views: &[DepthView],
    settings: &FitSettings,
) -> Normal {
    let positions_m = pose.positions(&model.skeleton);
    // Data: every view's points in parallel chunks.
    let points: Vec<(Vec3, CapsuleMask)> = views.iter().flat_map(allowed_points).collect();
    let mut normal = points
        .par_chunks(512)
        .map(|chunk| {
            let mut normal = Normal::zero();
            let mut row = Vec::with_capacity(3 + 3 * 8 + 8);
            for &(x, allowed) in chunk {
                let (i, d, q, n, _) =
                    nearest_capsule(model, &positions_m, x, allowed, settings.colour_mismatch_m);
                if d.abs() > settings.outlier_m {
                    // Unexplained: no pull (it may be a prop or another person), but a cost, so
                    // a pose that leaves the dancer's points unexplained is not cheaper.
                    let h = settings.huber_m;
                    normal.energy += f64::from(h * settings.outlier_m);
                    continue;
                }
                let capsule = &model.capsules[i];
                // d = n·(x − q) − r; the model point moves with the capsule: ∂d = −n·∂q.
                point_row(&positions_m, capsule, q, -n, lengths.is_some(), &mut row);
                let weight = if d.abs() <= settings.huber_m {
                    1.0
                } else {
                    settings.huber_m / d.abs()
                };
                normal.add(&row, d, weight);
            }
            normal
        })
        .reduce(Normal::zero, Normal::merge);

    // Silhouettes: axis samples of every capsule in every view.
    let mut row = Vec::new();
    for capsule in &model.capsules {
        let (a, b) = (
            positions_m[capsule.from.index()],
            positions_m[capsule.to.index()],
        );
        for t in AXIS_SAMPLES {
            let s = a.lerp(b, t);
            for view in views {
                if let Some((residual, gradient)) = view.silhouette_residual(s)
                    && residual > 0.0
                {
                    point_row(
                        &positions_m,
                        capsule,
                        s,
                        gradient,
                        lengths.is_some(),
                        &mut row,
                    );
                    // Far outside is a lost limb: Huber beyond 10 cm, so the data decides.
                    let weight = settings.silhouette_weight * (0.1 / residual).min(1.0);
                    normal.add(&row, residual, weight);
                }
            }
        }
    }

    // Priors toward the prediction.
    for j in 0..JOINT_COUNT {
        let error = (pose.world[j] * prior.world[j].inverse()).to_scaled_axis();
        let i = rotation_param(j);
        for k in 0..3 {
            normal.add(&[(i + k, 1.0)], error[k], settings.rotation_prior);
        }
    }
    // Bone lengths: near the registration's, weakly; fixed when not estimated.
    for joint in Joint::ALL {
        let Some(g) = length_group(joint) else {
            continue;
        };
        match lengths {
            Some(registered) => {
                let error = model.skeleton.bone_lengths_m[joint.index()]
                    - registered.bone_lengths_m[joint.index()];
                normal.add(&[(LENGTH_PARAMS_START + g, 1.0)], error, LENGTH_PRIOR);
            }
            None => normal.add(&[(LENGTH_PARAMS_START + g, 1.0)], 0.0, 1e6),
        }
    }
    let root_error = pose.root_m - prior.root_m;
    for k in 0..3 {
        normal.add(&[(k, 1.0)], root_error[k], settings.root_prior);
    }

    // Hinges: the child bone of an elbow or knee may not bend backwards. The elbow bends so the
    // forearm turns toward the body's front when the upper arm hangs; expressed on the joint's
    // own rotation, the hinge bend is about its local X for knees and about its local Y for
    // elbows (rest pose: arms along ±X, legs along −Y, facing +Z).
    for (joint, axis, sign) in [
        (Joint::KneeLeft, Vec3::X, 1.0f32),
        (Joint::KneeRight, Vec3::X, 1.0),
        (Joint::ElbowLeft, Vec3::Y, -1.0),
        (Joint::ElbowRight, Vec3::Y, 1.0),
    ] {
        let Some(parent) = joint.parent() else {
            continue;
        };
        let local = pose.world[parent.index()].inverse() * pose.world[joint.index()];
        let bend = local.to_scaled_axis().dot(axis) * sign;
        // Negative bend is hyperextension; allow 10°.
        let excess = -(bend + 0.17);
        if excess > 0.0 {
            let world_axis = pose.world[parent.index()] * axis * sign;
            let i = rotation_param(joint.index());
            let ip = rotation_param(parent.index());
            let row = [
                (i, -world_axis.x),
                (i + 1, -world_axis.y),
                (i + 2, -world_axis.z),
                (ip, world_axis.x),
                (ip + 1, world_axis.y),
                (ip + 2, world_axis.z),
            ];
            normal.add(&row, excess, settings.hinge_weight);
        }
    }
    normal
}

/// Fits the body to the views from `start`, pulled weakly toward `prior`. With `lengths` (the
/// registered skeleton), the bone lengths are estimated too, pulled weakly toward it; the fitted
/// skeleton is returned in [`Fit::skeleton`].
pub fn fit(
    model: &BodyModel,
    start: &Pose,
    prior: &Pose,
    lengths: Option<&Skeleton>,
    views: &[DepthView],
    settings: &FitSettings,
) -> Fit {
    let mut pose = *start;
    let mut model = model.clone();
    let mut normal = linearise(&model, &pose, prior, lengths, views, settings);
    let mut lambda = 1e-3;
    for _ in 0..settings.iterations {
        let jtj = DMatrix::from_row_slice(UNKNOWNS, UNKNOWNS, &normal.jtj);
        let mut damped = jtj.clone();
        for i in 0..UNKNOWNS {
            damped[(i, i)] += lambda * (jtj[(i, i)] + 1e-6) + 1e-9;
        }
        let rhs = -DVector::from_column_slice(&normal.jtr);
        let Some(cholesky) = damped.cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let step = cholesky.solve(&rhs);
        let mut candidate = pose;
        candidate.apply(&step.as_slice()[..PARAMS]);
        let mut candidate_model = model.clone();
        if lengths.is_some() {
            candidate_model.skeleton =
                with_length_steps(&model.skeleton, &step.as_slice()[LENGTH_PARAMS_START..]);
        }
        let candidate_normal = linearise(
            &candidate_model,
            &candidate,
            prior,
            lengths,
            views,
            settings,
        );
        if candidate_normal.energy < normal.energy {
            pose = candidate;
            model = candidate_model;
            normal = candidate_normal;
            lambda = (lambda * 0.3).max(1e-6);
            if step.norm() < 1e-4 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e4 {
                break;
            }
        }
    }
    let confidence = confidence(&model, &pose, views);
    Fit {
        energy: normal.energy,
        pose,
        skeleton: model.skeleton,
        confidence,
    }
}

/// Per joint, the share of silhouette samples of the capsules it ends that lie inside every
/// view that sees them.
fn confidence(model: &BodyModel, pose: &Pose, views: &[DepthView]) -> [f32; JOINT_COUNT] {
    let positions_m = pose.positions(&model.skeleton);
    let mut inside = [0u32; JOINT_COUNT];
    let mut seen = [0u32; JOINT_COUNT];
    for capsule in &model.capsules {
        let s = positions_m[capsule.to.index()];
        for view in views {
            if let Some((residual, _)) = view.silhouette_residual(s) {
                let j = capsule.to.index();
                seen[j] += 1;
                inside[j] += u32::from(residual < 0.03);
            }
        }
    }
    let mut confidence = [1.0; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        if seen[j] > 0 {
            confidence[j] = inside[j] as f32 / seen[j] as f32;
        }
    }
    confidence
}

/// The views' points farther than `beyond_m` from every capsule of the body at `pose` (a
/// capsule of other clothes counting [`FitSettings::colour_mismatch_m`] farther): what the fit
/// leaves unexplained (a limb the body lost, or clutter).
pub fn unexplained_points(
    model: &BodyModel,
    pose: &Pose,
    views: &[DepthView],
    beyond_m: f32,
    settings: &FitSettings,
) -> Vec<Vec3> {
    let positions_m = pose.positions(&model.skeleton);
    let cost_m =
        |x, allowed| nearest_capsule(model, &positions_m, x, allowed, settings.colour_mismatch_m).4;
    views
        .iter()
        .flat_map(allowed_points)
        .filter(|&(x, allowed)| cost_m(x, allowed) > beyond_m)
        .map(|(x, _)| x)
        .collect()
}

/// A view's points with the capsules that may explain each.
fn allowed_points(view: &DepthView) -> impl Iterator<Item = (Vec3, CapsuleMask)> + '_ {
    view.points_m
        .iter()
        .enumerate()
        .map(|(i, &x)| (x, view.allowed(i)))
}
