//! The paper's tracker (Kim 2017, eqs. 1–3), the baseline Choreo's tracker is measured against:
//! one particle filter per RGB-D station on colour and depth cues, the stations' skeletons then
//! fused by eq. 8 ([`crate::capture::fusion`]) in the harness, as the paper does.
//!
//! - **Stations.** A station is a depth sensor and the colour camera beside it (its own for a
//!   Kinect, else the nearest colour-only sensor within [`super::colour::STATION_RADIUS_M`]: the
//!   hex6 rig's RGB camera 15 cm above each ToF sensor). A station without one tracks on depth alone.
//! - **Registration.** The paper takes its initial skeleton from a Kinect facing the dancer in a
//!   T-pose. Here it is Choreo's own T-pose registration ([`ChoreoTracker`], every sensor, one
//!   moment), so both trackers start from the same skeleton and bone lengths and the comparison
//!   is about the tracking. The reference cues of every capsule are taken then, from the front
//!   station, which sees every joint in the T-pose.
//! - **Tracking.** Each station's filter ([`filter`]) steps once per colour frame, 120 a second
//!   on hex6, holding the last depth frame for the three colour frames between depth frames, as
//!   the paper sets `d_{t−3} = d_{t−2} = d_{t−1} = d_t`. A moment that brings no new colour frame
//!   for a station (a Kinect's colour at half rate in low light) steps once on its last one.
//!   The likelihood ([`cues`]) compares the cues under each particle's capsules with the
//!   references by Bhattacharyya distance (eq. 3). The paper compares with the cues at `t − 1`;
//!   references fixed at registration are used instead, since a template renewed from its own
//!   estimate every frame drifts with it.
//! - **Output.** Each station's estimate (every station shares the rig's world frame, which is
//!   the front sensor's frame moved by the known `world_from_sensor`), with a per-joint
//!   agreement of its capsule's cues as the confidence that eq. 8 weights by.

pub mod cues;
pub mod filter;

use glam::Vec3;
use rayon::prelude::*;

use self::cues::{ColourBackground, ColourImage, DancerMask, ReferenceCues, StationImages};
pub use self::filter::PaperSettings;
use self::filter::{Particle, StationFilter};
use super::body::{BodyModel, Pose};
use super::colour::{Camera, station_camera};
use super::sync::DepthMoment;
use super::tracker::{ChoreoTracker, TrackerSettings};
use super::view::{DepthView, Volume};
use crate::capture::fusion::Observation;
use crate::capture::rig::Rig;
use crate::skeleton::{JOINT_COUNT, Joint};

/// The paper's per-station particle-filter tracker.
pub struct PaperTracker {
    rig: Rig,
    settings: PaperSettings,
    registration: ChoreoTracker,
    registered: Option<Registered>,
    stations: Vec<Station>,
}

/// What registration fixes for the whole take.
struct Registered {
    model: BodyModel,
    /// Per capsule of the model: its cues at registration, in the front station's images.
    reference: Vec<ReferenceCues>,
    /// Per joint: the capsule whose agreement is the joint's confidence (the bone ending there;
    /// the root's first bone for the root).
    joint_capsule: [usize; JOINT_COUNT],
}

/// One RGB-D station: a depth sensor, its colour camera and its filter.
struct Station {
    depth_sensor: usize,
    colour: Option<StationColour>,
    filter: Option<StationFilter>,
}

struct StationColour {
    sensor: usize,
    camera: Camera,
    background: ColourBackground,
    /// The last colour frame seen, for moments that bring none.
    last_rgb: Option<Vec<u8>>,
}

/// A station's depth for one moment, segmented, and its colour frames.
struct Prepared<'m> {
    view: DepthView,
    depth_mm: &'m [u16],
    /// The depth foreground in the colour camera, when the station has one.
    mask: Option<DancerMask>,
    /// The moment's colour frames of this station, in arrival order.
    colour_frames: Vec<&'m [u8]>,
}

impl PaperTracker {
    /// The tracker for `rig`; `registration` configures the T-pose registration.
    pub fn new(rig: Rig, registration: &TrackerSettings, settings: PaperSettings) -> Self {
        let stations = stations(&rig);
        Self {
            registration: ChoreoTracker::new(
                rig.clone(),
                TrackerSettings {
                    sensors: None,
                    ..registration.clone()
                },
            ),
            rig,
            settings,
            registered: None,
            stations,
        }
    }

    /// The rig sensors of every station: (depth, colour).
    pub fn stations(&self) -> Vec<(usize, Option<usize>)> {
        self.stations
            .iter()
            .map(|s| (s.depth_sensor, s.colour.as_ref().map(|c| c.sensor)))
            .collect()
    }

    /// Tracks one moment: every station's skeleton, none until the dancer is registered.
    pub fn track(&mut self, moment: &DepthMoment) -> Vec<Observation> {
        if self.registered.is_none() {
            self.registered = self.register(moment);
        }
        let Some(registered) = &self.registered else {
            return Vec::new();
        };
        let (rig, settings) = (&self.rig, &self.settings);
        self.stations
            .par_iter_mut()
            .filter_map(|station| station.track(moment, rig, registered, settings))
            .collect()
    }

    /// Registers the dancer from a T-pose moment: the skeleton, every station's filter, and the
    /// reference cues from the front station.
    fn register(&mut self, moment: &DepthMoment) -> Option<Registered> {
        let tracked = self.registration.track(moment)?;
        let model = self.registration.model()?.clone();
        let start = Particle::from_pose(&Pose {
            root_m: tracked.joints_m[Joint::ROOT.index()],
            world: tracked.world_rotations,
        });
        let front = self
            .stations
            .iter_mut()
            .find(|s| s.depth_sensor == self.rig.front)?;
        let prepared = front.prepare(moment, &self.rig, start.root_m)?;
        let images = front.images(&prepared, prepared.colour_frames.last().copied());
        let positions_m = start.positions(&model.skeleton);
        let reference = model
            .capsules
            .iter()
            .map(|c| ReferenceCues::new(&images.cues(&positions_m, c)))
            .collect();
        let joint_capsule = std::array::from_fn(|j| {
            let joint = Joint::ALL[j];
            let ending = model
                .capsules
                .iter()
                .position(|c| c.to == joint && c.from != joint);
            let starting = || model.capsules.iter().position(|c| c.from == joint);
            ending.or_else(starting).unwrap_or(0)
        });
        for (i, station) in self.stations.iter_mut().enumerate() {
            station.filter = Some(StationFilter::new(&model, start, &self.settings, i as u64));
        }
        Some(Registered {
            model,
            reference,
            joint_capsule,
        })
    }
}

impl Station {
    /// Segments the station's depth around `centre_m` (the volume of Choreo's views) and learns
    /// its colour background from the moment's last colour frame; `None` when the moment has no
    /// depth from this station.
    fn prepare<'m>(
        &mut self,
        moment: &'m DepthMoment,
        rig: &Rig,
        centre_m: Vec3,
    ) -> Option<Prepared<'m>> {
        let frame = moment
            .frames
            .iter()
            .find(|f| f.sensor == self.depth_sensor)?;
        let sensor = rig.sensors.get(self.depth_sensor)?;
        let view = DepthView::new(
            self.depth_sensor,
            sensor.depth?,
            &sensor.world_from_sensor,
            &frame.depth_mm,
            &Volume::around(centre_m.with_y(0.0)),
            usize::MAX,
        );
        let (mask, colour_frames) = match &mut self.colour {
            Some(colour) => {
                let frames: Vec<&[u8]> = moment
                    .colour
                    .iter()
                    .filter(|f| f.sensor == colour.sensor)
                    .map(|f| f.rgb.as_slice())
                    .collect();
                if let Some(last) = frames.last() {
                    colour.last_rgb = Some(last.to_vec());
                }
                let mask = DancerMask::new(&view, &colour.camera);
                if let Some(rgb) = &colour.last_rgb {
                    colour.background.learn(rgb, &mask);
                }
                (Some(mask), frames)
            }
            None => (None, Vec::new()),
        };
        Some(Prepared {
            view,
            depth_mm: &frame.depth_mm,
            mask,
            colour_frames,
        })
    }

    /// The images of one filter step: the held depth, and `rgb` (else the last colour frame).
    fn images<'a>(
        &'a self,
        prepared: &'a Prepared<'_>,
        rgb: Option<&'a [u8]>,
    ) -> StationImages<'a> {
        let colour = self.colour.as_ref().zip(prepared.mask.as_ref());
        StationImages {
            depth: &prepared.view,
            depth_mm: prepared.depth_mm,
            colour: colour.and_then(|(colour, mask)| {
                Some(ColourImage {
                    camera: colour.camera,
                    rgb: rgb.or(colour.last_rgb.as_deref())?,
                    background: &colour.background,
                    mask,
                })
            }),
        }
    }

    /// Steps the filter through the moment's colour frames (once when there are none) and gives
    /// the station's skeleton.
    fn track(
        &mut self,
        moment: &DepthMoment,
        rig: &Rig,
        registered: &Registered,
        settings: &PaperSettings,
    ) -> Option<Observation> {
        let centre_m = self.filter.as_ref()?.estimate().root_m;
        let prepared = self.prepare(moment, rig, centre_m)?;
        let mut filter = self.filter.take()?;
        let frames: Vec<Option<&[u8]>> = if prepared.colour_frames.is_empty() {
            vec![None]
        } else {
            prepared.colour_frames.iter().map(|&f| Some(f)).collect()
        };
        let model = &registered.model;
        for rgb in frames {
            let images = self.images(&prepared, rgb);
            filter.step(model, &images, &registered.reference, settings);
        }
        let estimate = *filter.estimate();
        let positions_m = estimate.positions(&model.skeleton);
        let images = self.images(&prepared, None);
        let agreement: Vec<f32> = model
            .capsules
            .iter()
            .zip(&registered.reference)
            .map(|(capsule, reference)| images.cues(&positions_m, capsule).agreement(reference))
            .collect();
        self.filter = Some(filter);
        Some(Observation {
            joints_m: positions_m,
            confidence: std::array::from_fn(|j| agreement[registered.joint_capsule[j]]),
        })
    }
}

/// Every depth sensor of `rig` with its station's colour camera.
fn stations(rig: &Rig) -> Vec<Station> {
    rig.sensors
        .iter()
        .enumerate()
        .filter(|(_, s)| s.depth.is_some())
        .map(|(depth_sensor, _)| Station {
            depth_sensor,
            colour: station_camera(rig, depth_sensor).map(|(sensor, camera)| StationColour {
                sensor,
                camera,
                background: ColourBackground::new(&camera.intrinsics),
                last_rgb: None,
            }),
            filter: None,
        })
        .collect()
}
