//! Joint fusion (paper eq. 8): one skeleton from several sensors' skeletons in a common frame.
//!
//! The paper averages each joint over the sensors, discarding an observation that jumps more
//! than a threshold from the previous fused frame. Beyond the paper, each observation is weighted
//! by how well its sensor sees the joint (the tracker's per-joint confidence). Naive averaging,
//! the baseline the harness reports, is the same with neither rejection nor weights.

use glam::Vec3;

use crate::skeleton::{JOINT_COUNT, JointPositions};

/// One sensor's skeleton in the fused frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub joints_m: JointPositions,
    /// Per joint in [0, 1].
    pub confidence: [f32; JOINT_COUNT],
}

/// How observations are combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FusionRule {
    /// The plain mean of every observation.
    Average,
    /// Eq. 8: drop observations farther than `jump_m` from the previous fused joint (all kept
    /// when every one jumps), and weight the rest by confidence.
    RejectJumps { jump_m: f32 },
}

impl FusionRule {
    /// Eq. 8 as the harness and the Capture tab run it: a joint more than 25 cm from the last
    /// fused one has jumped.
    pub const EQ8: Self = Self::RejectJumps { jump_m: 0.25 };
}

/// Fusion over a sequence of frames: each fused against the last frame that fused.
#[derive(Clone, Debug, PartialEq)]
pub struct Fusion {
    rule: FusionRule,
    previous: Option<JointPositions>,
}

impl Fusion {
    pub fn new(rule: FusionRule) -> Self {
        Self {
            rule,
            previous: None,
        }
    }

    /// Fuses the next frame's observations; `None` when there are none.
    pub fn next_frame(&mut self, observations: &[Observation]) -> Option<JointPositions> {
        let fused = fuse(observations, self.previous.as_ref(), self.rule);
        if fused.is_some() {
            self.previous = fused;
        }
        fused
    }
}

/// Fuses one frame; `previous` is the last fused frame, if any.
pub fn fuse(
    observations: &[Observation],
    previous: Option<&JointPositions>,
    rule: FusionRule,
) -> Option<JointPositions> {
    if observations.is_empty() {
        return None;
    }
    Some(std::array::from_fn(|j| {
        let mean = |keep: &dyn Fn(&Observation) -> bool, weighted: bool| {
            let mut sum = Vec3::ZERO;
            let mut total = 0.0;
            for o in observations.iter().filter(|o| keep(o)) {
                let w = if weighted {
                    o.confidence[j].max(1e-3)
                } else {
                    1.0
                };
                sum += o.joints_m[j] * w;
                total += w;
            }
            (total > 0.0).then(|| sum / total)
        };
        match (rule, previous) {
            (FusionRule::Average, _) => mean(&|_| true, false),
            (FusionRule::RejectJumps { .. }, None) => mean(&|_| true, true),
            (FusionRule::RejectJumps { jump_m }, Some(previous)) => {
                let near = |o: &Observation| o.joints_m[j].distance(previous[j]) <= jump_m;
                mean(&near, true).or_else(|| mean(&|_| true, true))
            }
        }
        .unwrap_or(Vec3::ZERO)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jumping_observation_is_rejected_and_confidence_weights_the_rest() {
        let at = |x: f32| [Vec3::new(x, 1.0, 0.0); JOINT_COUNT];
        let previous = at(0.0);
        let observations = [
            Observation {
                joints_m: at(0.02),
                confidence: [1.0; JOINT_COUNT],
            },
            Observation {
                joints_m: at(0.06),
                confidence: [0.5; JOINT_COUNT],
            },
            // A sensor that lost the dancer's limb: 60 cm off.
            Observation {
                joints_m: at(0.6),
                confidence: [1.0; JOINT_COUNT],
            },
        ];
        let average = fuse(&observations, Some(&previous), FusionRule::Average).unwrap();
        assert!((average[0].x - 0.68 / 3.0).abs() < 1e-5);
        let fused = fuse(
            &observations,
            Some(&previous),
            FusionRule::RejectJumps { jump_m: 0.2 },
        )
        .unwrap();
        // (0.02·1 + 0.06·0.5) / 1.5
        assert!((fused[0].x - 0.05 / 1.5).abs() < 1e-5, "{}", fused[0].x);
        // Every observation jumps: keep them all rather than lose the joint.
        let far = [Vec3::new(5.0, 1.0, 0.0); JOINT_COUNT];
        let all = fuse(
            &observations,
            Some(&far),
            FusionRule::RejectJumps { jump_m: 0.2 },
        )
        .unwrap();
        assert!(all[0].x > 0.1);
    }
}
