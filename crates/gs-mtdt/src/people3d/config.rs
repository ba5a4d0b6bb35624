//! Configuration of the 3D people detector and tracker, with the thesis defaults (Ch. 5).

use crate::kalman::KalmanParams;
use serde::{Deserialize, Serialize};

/// Depth to point cloud.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CloudConfig {
    /// Use every `stride`-th pixel in x and y (speed; the 6 cm voxels need no more).
    pub stride: u32,
    /// Nearest depth kept, metres.
    pub min_depth: f32,
    /// Farthest depth kept, metres: Kinect-class noise grows with z² and passes two voxels
    /// (sigma ~ 0.12 m) at 6.5 m, where a head can no longer be told from a shelf.
    pub max_depth: f32,
}

impl Default for CloudConfig {
    fn default() -> Self {
        Self {
            stride: 2,
            min_depth: 0.4,
            max_depth: 6.5,
        }
    }
}

/// Ground plane estimation by RANSAC, tracked frame to frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GroundConfig {
    /// RANSAC hypotheses per frame.
    pub iterations: usize,
    /// Point-to-plane distance of an inlier, metres.
    pub inlier_distance: f64,
    /// Largest angle between the floor normal and the camera's up (-y) axis, degrees.
    pub max_tilt_deg: f64,
    /// Largest normal change from the previous frame's plane when tracking, degrees.
    pub track_max_angle_deg: f64,
    /// Largest camera-height change from the previous frame's plane when tracking, metres.
    pub track_max_offset: f64,
    /// Fewest inliers (voxels) for a floor.
    pub min_inliers: usize,
    /// Points scored per hypothesis (a fixed subsample keeps RANSAC cheap).
    pub score_sample: usize,
    /// Seed of the deterministic sampler.
    pub seed: u64,
}

impl Default for GroundConfig {
    fn default() -> Self {
        Self {
            iterations: 60,
            inlier_distance: 0.06,
            max_tilt_deg: 50.0,
            track_max_angle_deg: 10.0,
            track_max_offset: 0.25,
            min_inliers: 40,
            score_sample: 800,
            seed: 0x5eed,
        }
    }
}

/// Euclidean clustering of the voxels above the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ClusterConfig {
    /// Voxels closer to the floor than this are floor, metres.
    pub min_height: f64,
    /// Voxels higher than this above the floor are ignored (ceilings, lamps), metres.
    pub max_height: f64,
    /// Neighbourhood radius in voxels (1 = 26-connected, a 2-voxel = 0.12 m tolerance).
    pub neighbour_radius: i32,
    /// Fewest voxels in a cluster.
    pub min_voxels: usize,
}

impl Default for ClusterConfig {
    fn default() -> Self {
        Self {
            min_height: 0.12,
            max_height: 2.6,
            neighbour_radius: 1,
            min_voxels: 12,
        }
    }
}

/// Head-based subclustering of people standing shoulder to shoulder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SubclusterConfig {
    /// Grid cell on the ground plane for the height map, metres.
    pub cell: f64,
    /// A head is the highest cell within this radius, metres: less than the distance of
    /// two heads side by side (0.25-0.3 m), more than a head's own half width.
    pub head_radius: f64,
    /// Two heads closer than this are one person, metres (a head is 0.15-0.2 m wide).
    pub min_head_distance: f64,
    /// Two heads are two people only if the height map between them falls at least this
    /// far below the lower one (neck and shoulders are 0.2-0.3 m below the top), metres.
    pub min_saddle_drop: f64,
    /// The prominence ring spans `head_radius` to `ring_factor * head_radius`.
    pub ring_factor: i32,
    /// A head's centre is the mean of its points this close to its top, metres.
    pub head_top: f64,
    /// A head is this much higher than most of the ring around it, metres.
    pub min_prominence: f64,
    /// Fraction of the ring cells that must be that much lower.
    pub min_lower_fraction: f64,
}

impl Default for SubclusterConfig {
    fn default() -> Self {
        Self {
            cell: 0.06,
            head_radius: 0.12,
            min_head_distance: 0.2,
            min_saddle_drop: 0.12,
            ring_factor: 2,
            head_top: 0.15,
            min_prominence: 0.1,
            min_lower_fraction: 0.6,
        }
    }
}

/// Person proposals: head = highest point, plausible size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProposalConfig {
    /// Shortest person, metres.
    pub min_height: f64,
    /// Tallest person, metres.
    pub max_height: f64,
    /// Narrowest footprint on the floor, metres.
    pub min_width: f64,
    /// Widest footprint on the floor, metres.
    pub max_width: f64,
    /// The head is the top this many metres of a person.
    pub head_size: f64,
    /// Fewest voxels in a person.
    pub min_voxels: usize,
    /// The lower-body band (shins to thighs, below where coats or a lamp shade hang), as
    /// fractions of the proposal's height.
    pub leg_band: [f64; 2],
    /// Voxels in the band from which it counts as seen (fewer: occluded or out of view).
    pub min_leg_voxels: usize,
    /// Narrowest seen lower body across the view, metres between voxel centres (a thigh
    /// side on is 0.15 m, i.e. at least 0.09 m between the centres of its outer voxels; a
    /// pole 0.05 m or less).
    pub min_leg_width: f64,
    /// A head point this close to the image's top edge means the top is cut off, pixels
    /// (voxel centres sit up to half a voxel inside what they sample: 4 px at 4 m).
    pub top_border_px: f64,
    /// A proposal whose lowest point is higher than this above the floor floats; then the
    /// place below it is probed (see `proposal::floats_over_free_space`), metres.
    pub max_float: f64,
    /// Lowest probe above the floor, metres.
    pub probe_from: f64,
    /// Vertical step between probes, metres.
    pub probe_step: f64,
    /// Probes stand at the bottom's centre and this far to either side (a leg's width), metres.
    pub probe_half_width: f64,
    /// A probe sees past the legs' place when the sensor's depth there is this much
    /// farther (Kinect noise at 5 m is about 0.04 m), metres.
    pub see_through_margin: f64,
    /// Probes with a depth reading needed to decide.
    pub min_probes: usize,
    /// Share of those that must see past for "nothing stands there".
    pub min_free_share: f64,
}

impl Default for ProposalConfig {
    fn default() -> Self {
        Self {
            min_height: 1.3,
            max_height: 2.3,
            min_width: 0.1,
            max_width: 1.2,
            head_size: 0.25,
            min_voxels: 12,
            leg_band: [0.1, 0.4],
            min_leg_voxels: 6,
            min_leg_width: 0.09,
            top_border_px: 6.0,
            max_float: 0.45,
            probe_from: 0.2,
            probe_step: 0.1,
            probe_half_width: 0.06,
            see_through_margin: 0.25,
            min_probes: 6,
            min_free_share: 0.5,
        }
    }
}

/// Fusion weights learnt by logistic regression on the simulator's `demo` and
/// `loop_flight` sequences (348 proposals labelled by the true heads, 0.3 m; never the
/// `people_crossing` evaluation sequence): `cargo run -p gs-mtdt --example fit_fusion -- 2
/// --bias` printed bias -5.06, HOG 2.45, shape 4.97, skin 5.13 (motion and face held out:
/// every simulated person walks; the simulator draws no faces). Opt in with
/// [`People3dConfig::with_learnt_fusion`]: on the held-out crossing sequence they lost
/// recall (3D MOTA 0.884 against 0.91 with the hand-set defaults, docs/BENCHMARKS.md), so the
/// defaults stay hand-set until the training scenes are richer.
pub mod learnt {
    /// Log-odds of a proposal without evidence.
    pub const BIAS: f64 = -5.06;
    /// HOG full body.
    pub const HOG: f64 = 2.45;
    /// Head-and-shoulder shape.
    pub const SHAPE: f64 = 4.97;
    /// Skin colour.
    pub const SKIN: f64 = 5.13;
}

/// HOG full-body cue (OpenCV's Dalal-Triggs people SVM on the proposal's window).
///
/// Measured choice (`groundstation bench people3d --hog-compare --frames 450`, 1695 proposals
/// of three simulated sequences, docs/BENCHMARKS.md): PCL's HOG + linear SVM ranks about as
/// well (ROC AUC 0.947 vs OpenCV's 0.934, best F1 0.941 vs 0.940) at the same 0.45 ms per
/// window, but at `min_confidence` -1.5 it keeps 69 % of the people against OpenCV's 84 %, and
/// using it at run time would need a Rust port of PCL's HOG layout; so OpenCV's SVM stays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HogConfig {
    /// Run this cue.
    pub enabled: bool,
    /// Fusion weight (hand-set; a learnt one in [`learnt`]).
    pub weight: f64,
    /// SVM score at which the cue is neutral (PCL's min confidence).
    pub min_confidence: f64,
    /// Largest |likelihood| the cue contributes.
    pub clamp: f64,
}

impl Default for HogConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 0.8,
            min_confidence: -1.5,
            clamp: 2.0,
        }
    }
}

/// Frontal face cue (Viola-Jones on the head region).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FaceConfig {
    /// Run this cue.
    pub enabled: bool,
    /// Fusion weight.
    pub weight: f64,
    /// The cascade file.
    pub cascade: String,
    /// Side of the square head patch the cascade scans, pixels.
    pub patch: i32,
    /// Smallest face in the patch, pixels.
    pub min_face: i32,
    /// Cascade minNeighbors.
    pub min_neighbors: i32,
    /// Heads smaller than this in the image (box side, pixels) are not searched: their
    /// face is below the cascade's 20 px training window, so only upsampled blur is left.
    pub min_head_px: f64,
}

impl Default for FaceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 1.0,
            cascade: "/usr/share/opencv4/haarcascades/haarcascade_frontalface_alt.xml".into(),
            patch: 48,
            min_face: 20,
            min_neighbors: 3,
            min_head_px: 30.0,
        }
    }
}

/// Skin cue (HSV range + median filter on the face, else head, region).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SkinConfig {
    /// Run this cue.
    pub enabled: bool,
    /// Fusion weight (hand-set; a learnt one in [`learnt`]).
    pub weight: f64,
    /// Lower HSV bound (OpenCV scale: H 0-180).
    pub hsv_low: [f64; 3],
    /// Upper HSV bound.
    pub hsv_high: [f64; 3],
    /// Median filter aperture, pixels (odd).
    pub median: i32,
    /// Skin fraction that counts as full evidence.
    pub full_fraction: f64,
}

impl Default for SkinConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 0.5,
            hsv_low: [2.0, 60.0, 40.0],
            hsv_high: [15.0, 200.0, 200.0],
            median: 5,
            full_fraction: 0.3,
        }
    }
}

/// 3D motion cue (voxel change detection between frames).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotionConfig {
    /// Run this cue.
    pub enabled: bool,
    /// Fusion weight.
    pub weight: f64,
    /// Change-detection voxel, metres.
    pub voxel: f64,
    /// Changed fraction that counts as full evidence.
    pub full_fraction: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 0.5,
            voxel: 0.03,
            full_fraction: 0.3,
        }
    }
}

/// Depth head-and-shoulder template cue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShapeConfig {
    /// Run this cue.
    pub enabled: bool,
    /// Fusion weight (hand-set; a learnt one in [`learnt`]).
    pub weight: f64,
    /// Template cell, metres.
    pub cell: f64,
    /// Head height in the template, metres.
    pub head_height: f64,
    /// Head width, metres.
    pub head_width: f64,
    /// Shoulder band height below the head, metres.
    pub shoulder_height: f64,
    /// Shoulder width, metres.
    pub shoulder_width: f64,
}

impl Default for ShapeConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 2.0,
            cell: 0.06,
            head_height: 0.27,
            head_width: 0.24,
            shoulder_height: 0.3,
            shoulder_width: 0.48,
        }
    }
}

/// All cues.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct CuesConfig {
    /// HOG full body.
    pub hog: HogConfig,
    /// Frontal face.
    pub face: FaceConfig,
    /// Skin colour.
    pub skin: SkinConfig,
    /// 3D motion.
    pub motion: MotionConfig,
    /// Head-and-shoulder shape.
    pub shape: ShapeConfig,
}

/// Fusion of the cues: P = sigmoid(bias + sum w_j l_j).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FusionConfig {
    /// Log-odds before any cue (the geometric proposal alone; a learnt one in [`learnt`]).
    pub bias: f64,
    /// Fused probability a detection needs.
    pub min_confidence: f64,
    /// Evaluate the colour cues (HOG, then face and skin) only while their values could
    /// still move the fused probability across `min_confidence`, as a cascade does; the
    /// confidence then comes from the cues evaluated. `false` evaluates every cue (for
    /// complete cue values, e.g. when fitting the weights).
    pub lazy: bool,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            bias: 0.0,
            min_confidence: 0.5,
            lazy: true,
        }
    }
}

/// 3D tracking and track management (Ch. 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Tracker3dConfig {
    /// Constant-velocity model per frame, variances in m² (and (m/frame)²).
    pub kalman: KalmanParams,
    /// Squared-Mahalanobis gate (chi² 3 dof, 99.9 %).
    pub gate_chi2: f64,
    /// Largest head displacement accepted per association, metres.
    pub max_distance: f64,
    /// Weight of the appearance (Bhattacharyya) distance in the association cost.
    pub appearance_weight: f64,
    /// Cost of leaving a track and a detection unassigned.
    pub cost_of_non_assignment: f64,
    /// Assign detections to the tracks seen most recently first (DeepSORT's matching
    /// cascade, `assign::assign_cascade`); off: one joint assignment as in the thesis.
    pub matching_cascade: bool,
    /// A detection the assignment left over within this distance across the floor of a
    /// track's head is that person (`same_person`): it updates an unmatched track's place,
    /// and starts no track next to a matched one. Two standing people's heads are never
    /// this close (bodies are >= 0.25 m deep); a head estimate dropped to the shoulders of a
    /// half-hidden person is. Metres; 0 turns it off.
    pub same_person_radius: f64,
    /// Largest height difference of such a same-person pair, metres: a head hidden behind
    /// someone drops to the shoulders (~0.3 m); someone kneeling by a person lying is more.
    pub same_person_max_drop: f64,
    /// Frames in a row two validated tracks must share one spot before they are merged as
    /// one person: people crossing pass each other's spot within a few frames, a person's
    /// two tracks stay (0.33 s at 30 fps).
    pub same_person_frames: u32,
    /// Of two detections on one spot (`same_person_radius` across the floor, the lower at
    /// most `same_person_max_drop` under the other), the lower is a second piece of that
    /// person (a shoulder beside a half-hidden head) and is left out of tracking.
    pub one_head_per_spot: bool,
    /// Confident detections a new track needs to be validated.
    pub validate_hits: u32,
    /// Existence probability a new track needs to be validated.
    pub validate_existence: f64,
    /// Frames a place shown not to be a person keeps new tracks there unvalidated.
    pub non_person_memory: u32,
    /// Distance of a track from such a place that counts as "there", metres (a camera
    /// moving 1 m/s shifts a remembered place by 0.03 m per frame).
    pub non_person_radius: f64,
    /// A new track missed this many times before validation is dropped.
    pub tentative_max_misses: u32,
    /// A missed track whose head is within this angle behind a nearer person is occluded, degrees.
    pub occlusion_angle_deg: f64,
    /// Frames of the stream (skipped ones included) a validated track survives unseen before
    /// it is removed.
    pub remove_after: u32,
    /// Largest Bhattacharyya distance for recovering a lost track's id.
    pub recovery_max_appearance: f64,
    /// Largest distance between a lost track's prediction and a new track for recovery, metres.
    pub recovery_max_distance: f64,
    /// Existence prior of a known track (thesis 0.9).
    pub existence_prior: f64,
    /// Prior of a person entering (thesis 0.1).
    pub enter_prior: f64,
    /// Probability that a present person is detected (for the existence update).
    pub detection_probability: f64,
    /// Weight of a new observation in the running appearance.
    pub appearance_blend: f32,
    /// Frames per second, to report velocities in m/s (the filter steps once per frame).
    pub frame_rate: f64,
    /// Measurements associated per frame; beyond it the most confident are kept (the
    /// assignment costs memory in the square of measurements plus tracks).
    pub max_measurements: usize,
    /// Live tracks at most; measurements left unmatched beyond it start none.
    pub max_tracks: usize,
}

/// Default [`Tracker3dConfig::max_measurements`].
pub const DEFAULT_MAX_MEASUREMENTS: usize = 1000;
/// Default [`Tracker3dConfig::max_tracks`].
pub const DEFAULT_MAX_TRACKS_3D: usize = 1000;

impl Default for Tracker3dConfig {
    fn default() -> Self {
        Self {
            kalman: KalmanParams {
                initial_error: [0.01, 0.0025],
                motion_noise: [0.0004, 0.0001],
                measurement_noise: 0.0025,
            },
            gate_chi2: 16.27,
            max_distance: 0.8,
            appearance_weight: 2.0,
            cost_of_non_assignment: 8.0,
            matching_cascade: true,
            same_person_radius: 0.2,
            same_person_max_drop: 0.45,
            same_person_frames: 10,
            one_head_per_spot: true,
            validate_hits: 3,
            validate_existence: 0.5,
            non_person_memory: 30,
            non_person_radius: 0.35,
            tentative_max_misses: 2,
            occlusion_angle_deg: 8.0,
            remove_after: 90,
            recovery_max_appearance: 0.35,
            recovery_max_distance: 2.5,
            existence_prior: 0.9,
            enter_prior: 0.1,
            detection_probability: 0.8,
            appearance_blend: 0.1,
            frame_rate: 30.0,
            max_measurements: DEFAULT_MAX_MEASUREMENTS,
            max_tracks: DEFAULT_MAX_TRACKS_3D,
        }
    }
}

/// The whole 3D people stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct People3dConfig {
    /// Depth to points.
    pub cloud: CloudConfig,
    /// Voxel side, metres (thesis 0.06).
    pub voxel_size: f64,
    /// Ground plane.
    pub ground: GroundConfig,
    /// Clustering.
    pub cluster: ClusterConfig,
    /// Subclustering.
    pub subcluster: SubclusterConfig,
    /// Proposals.
    pub proposal: ProposalConfig,
    /// Cues.
    pub cues: CuesConfig,
    /// Fusion.
    pub fusion: FusionConfig,
    /// Tracking.
    pub tracker: Tracker3dConfig,
    /// Sitting and lying people (with a pose network).
    pub low: super::low::LowPeopleConfig,
}

/// The thesis voxel side, metres.
pub const THESIS_VOXEL_SIZE: f64 = 0.06;

impl People3dConfig {
    /// This configuration with the fusion weights and bias of [`learnt`].
    pub fn with_learnt_fusion(mut self) -> Self {
        self.fusion.bias = learnt::BIAS;
        self.cues.hog.weight = learnt::HOG;
        self.cues.shape.weight = learnt::SHAPE;
        self.cues.skin.weight = learnt::SKIN;
        self
    }
}

impl Default for People3dConfig {
    fn default() -> Self {
        Self {
            cloud: CloudConfig::default(),
            voxel_size: THESIS_VOXEL_SIZE,
            ground: GroundConfig::default(),
            cluster: ClusterConfig::default(),
            subcluster: SubclusterConfig::default(),
            proposal: ProposalConfig::default(),
            cues: CuesConfig::default(),
            fusion: FusionConfig::default(),
            tracker: Tracker3dConfig::default(),
            low: super::low::LowPeopleConfig::default(),
        }
    }
}
