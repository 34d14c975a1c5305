//! One station's particle filter over the skeleton's pose (paper eqs. 1–2).
//!
//! A particle is a pose: the root position and every joint's rotation relative to its parent,
//! with the registered bone lengths fixed. **Prediction** (eq. 1) diffuses every particle by a
//! Gaussian around where it stood, `p(S_t | S_{t−1})`; **filtering** (eq. 2) weights it by the
//! cue likelihood of eq. 3 ([`super::cues`]) and resamples.
//!
//! A plain filter over 21 joints needs more particles than any machine has, so the body is
//! sampled in partitions (MacCormick and Isard 2000), parents first: the torso with the root,
//! then each limb weighted by its own capsules only; each partition runs a few annealing layers
//! (Deutscher et al. 2000) whose noise halves and whose likelihood sharpens layer by layer.
//! Rotations are relative to the parent, so a torso particle that turns carries its limbs with it.

use glam::{Quat, Vec3};
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};
use rand_distr::StandardNormal;
use rayon::prelude::*;

use super::cues::{CueSigmas, ReferenceCues, StationImages};
use crate::capture::track::body::{BodyModel, Limb, Pose};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// How the paper's tracker samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperSettings {
    /// Particles per station.
    pub particles: usize,
    /// Annealing layers per partition and step.
    pub layers: usize,
    /// The prior's standard deviations per step (a 120 fps colour frame): root per axis, and
    /// per joint rotation of the torso and of the limbs.
    pub root_sigma_m: f32,
    pub torso_sigma_rad: f32,
    pub limb_sigma_rad: f32,
    pub sigmas: CueSigmas,
    pub seed: u64,
}

impl Default for PaperSettings {
    fn default() -> Self {
        Self {
            particles: 200,
            layers: 3,
            root_sigma_m: 0.02,
            torso_sigma_rad: 0.06,
            limb_sigma_rad: 0.15,
            sigmas: CueSigmas {
                colour: 0.3,
                depth: 0.2,
            },
            seed: 1,
        }
    }
}

/// A pose hypothesis: root position and rotations relative to the parent (the root's to world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub root_m: Vec3,
    pub local: [Quat; JOINT_COUNT],
}

impl Particle {
    /// The particle of a tracker pose (world rotations).
    pub fn from_pose(pose: &Pose) -> Self {
        let local = std::array::from_fn(|j| match Joint::ALL[j].parent() {
            Some(parent) => (pose.world[parent.index()].inverse() * pose.world[j]).normalize(),
            None => pose.world[j],
        });
        Self {
            root_m: pose.root_m,
            local,
        }
    }

    /// The pose with world rotations.
    pub fn pose(&self) -> Pose {
        let mut world = [Quat::IDENTITY; JOINT_COUNT];
        for joint in Joint::ALL {
            let j = joint.index();
            world[j] = match joint.parent() {
                Some(parent) => world[parent.index()] * self.local[j],
                None => self.local[j],
            };
        }
        Pose {
            root_m: self.root_m,
            world,
        }
    }

    pub fn positions(&self, skeleton: &Skeleton) -> JointPositions {
        self.pose().positions(skeleton)
    }
}

/// What one partition samples and scores.
struct Partition {
    /// Joints whose rotation it samples (those with a bone to a child).
    joints: Vec<usize>,
    /// Whether it samples the root position too.
    root: bool,
    /// Capsules (indices into the model's) that score it.
    capsules: Vec<usize>,
    sigma_rad: f32,
}

/// The partition a capsule belongs to: the limb of the joint whose rotation moves its far end.
fn capsule_limb(from: Joint, to: Joint) -> Limb {
    let mover = if from == to { to.parent() } else { Some(from) };
    Limb::of(mover.unwrap_or(to))
}

/// The particle filter of one station.
pub struct StationFilter {
    particles: Vec<Particle>,
    partitions: Vec<Partition>,
    rng: StdRng,
    estimate: Particle,
}

impl StationFilter {
    /// A filter whose every particle starts at `start`; `stream` seeds it apart from the others.
    pub fn new(model: &BodyModel, start: Particle, settings: &PaperSettings, stream: u64) -> Self {
        let order = [
            Limb::Torso,
            Limb::ArmLeft,
            Limb::ArmRight,
            Limb::LegLeft,
            Limb::LegRight,
        ];
        let partitions = order
            .into_iter()
            .map(|limb| Partition {
                joints: Joint::ALL
                    .iter()
                    .filter(|j| Limb::of(**j) == limb && j.primary_child().is_some())
                    .map(|j| j.index())
                    .collect(),
                root: limb == Limb::Torso,
                capsules: (0..model.capsules.len())
                    .filter(|&c| {
                        let capsule = &model.capsules[c];
                        capsule_limb(capsule.from, capsule.to) == limb
                    })
                    .collect(),
                sigma_rad: if limb == Limb::Torso {
                    settings.torso_sigma_rad
                } else {
                    settings.limb_sigma_rad
                },
            })
            .collect();
        let seed = settings.seed ^ stream.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        Self {
            particles: vec![start; settings.particles.max(1)],
            partitions,
            rng: StdRng::seed_from_u64(seed),
            estimate: start,
        }
    }

    /// The current estimate: the mean of the particles.
    pub fn estimate(&self) -> &Particle {
        &self.estimate
    }

    /// One prediction and filtering step against `images`.
    pub fn step(
        &mut self,
        model: &BodyModel,
        images: &StationImages<'_>,
        reference: &[ReferenceCues],
        settings: &PaperSettings,
    ) {
        let layers = settings.layers.max(1);
        for partition in &self.partitions {
            for layer in 0..layers {
                let scale = 0.5f32.powi(layer as i32);
                for particle in &mut self.particles {
                    diffuse(particle, partition, settings, scale, &mut self.rng);
                }
                let energies: Vec<f32> = self
                    .particles
                    .par_iter()
                    .map(|particle| {
                        let positions_m = particle.positions(&model.skeleton);
                        partition
                            .capsules
                            .iter()
                            .map(|&c| {
                                images
                                    .cues(&positions_m, &model.capsules[c])
                                    .energy(&reference[c], settings.sigmas)
                            })
                            .sum()
                    })
                    .collect();
                let beta = (layer + 1) as f32 / layers as f32;
                self.particles = resample(&self.particles, &energies, beta, &mut self.rng);
            }
        }
        self.estimate = mean(&self.particles);
    }
}

/// Eq. 1's Gaussian prior on one partition's unknowns, scaled by `scale`.
fn diffuse(
    particle: &mut Particle,
    partition: &Partition,
    settings: &PaperSettings,
    scale: f32,
    rng: &mut StdRng,
) {
    let mut normal3 = |sigma: f32| {
        Vec3::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        ) * sigma
    };
    if partition.root {
        particle.root_m += normal3(settings.root_sigma_m * scale);
    }
    for &j in &partition.joints {
        let omega = normal3(partition.sigma_rad * scale);
        particle.local[j] = (Quat::from_scaled_axis(omega) * particle.local[j]).normalize();
    }
}

/// Systematic resampling with weights `exp(−β (E − E_min))`.
fn resample(
    particles: &[Particle],
    energies: &[f32],
    beta: f32,
    rng: &mut StdRng,
) -> Vec<Particle> {
    let lowest = energies.iter().copied().fold(f32::INFINITY, f32::min);
    let weights: Vec<f32> = energies
        .iter()
        .map(|e| (-beta * (e - lowest)).exp())
        .collect();
    let total: f32 = weights.iter().sum();
    let n = particles.len();
    let step = total / n as f32;
    let mut target = rng.random::<f32>() * step;
    let mut cumulative = 0.0;
    let mut chosen = 0;
    let mut out = Vec::with_capacity(n);
    for (i, w) in weights.iter().enumerate() {
        cumulative += w;
        while target < cumulative && chosen < n {
            out.push(particles[i]);
            target += step;
            chosen += 1;
        }
    }
    // Rounding can leave the last few slots: they go to the last particle.
    while out.len() < n {
        out.push(particles[n - 1]);
    }
    out
}

/// The mean pose of equally weighted particles (rotations averaged in one hemisphere).
fn mean(particles: &[Particle]) -> Particle {
    let n = particles.len().max(1) as f32;
    let root_m = particles.iter().map(|p| p.root_m).sum::<Vec3>() / n;
    let first = particles[0];
    let local = std::array::from_fn(|j| {
        let sum = particles.iter().fold(glam::Vec4::ZERO, |sum, p| {
            let q = glam::Vec4::from(p.local[j]);
            let aligned = if q.dot(glam::Vec4::from(first.local[j])) < 0.0 {
                -q
            } else {
                q
            };
            sum + aligned
        });
        Quat::from_vec4(sum).normalize()
    });
    Particle { root_m, local }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particles_round_trip_tracker_poses_and_resampling_keeps_the_likely_ones() {
        let skeleton = Skeleton::default();
        let mut pose = Pose::rest(Vec3::new(0.2, 0.95, -0.1));
        pose.world = [Quat::from_rotation_y(0.8); JOINT_COUNT];
        pose.world[Joint::ElbowLeft.index()] = Quat::from_rotation_z(1.1);
        let particle = Particle::from_pose(&pose);
        let (a, b) = (pose.positions(&skeleton), particle.positions(&skeleton));
        for j in 0..JOINT_COUNT {
            assert!(a[j].distance(b[j]) < 1e-4, "joint {j}");
        }
        let mut rng = StdRng::seed_from_u64(3);
        let mut far = particle;
        far.root_m.x += 1.0;
        let particles = [particle, far, particle, far];
        // The far ones are 50 (energy units) worse: none survives.
        let kept = resample(&particles, &[0.0, 50.0, 0.0, 50.0], 1.0, &mut rng);
        assert_eq!(kept.len(), 4);
        assert!(kept.iter().all(|p| p.root_m == particle.root_m));
        // Equal energies keep each once (systematic resampling).
        let kept = resample(&particles, &[1.0; 4], 1.0, &mut rng);
        assert_eq!(kept.iter().filter(|p| p.root_m == far.root_m).count(), 2);
    }
}
