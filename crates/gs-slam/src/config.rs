//! Configuration of every SLAM component; `Default` carries the thesis/sensible values.

use serde::{Deserialize, Serialize};

/// Which feature detector/descriptor to use (the thesis used SURF, absent from Debian's OpenCV).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FeatureKind {
    /// ORB: FAST corners + binary BRIEF descriptors (Hamming distance).
    Orb,
    /// SIFT: DoG blobs + float descriptors (L2 distance).
    Sift,
}

/// Feature extraction and matching.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FeatureConfig {
    /// Detector/descriptor.
    pub kind: FeatureKind,
    /// Maximum features per frame.
    pub max_features: i32,
    /// Lowe ratio test threshold (best / second best distance).
    pub ratio: f32,
    /// Keep only matches that are mutual best matches.
    pub mutual: bool,
    /// Features without depth in [min_depth, max_depth] metres are dropped.
    pub min_depth: f64,
    /// See `min_depth`.
    pub max_depth: f64,
    /// Features are detected on the image shrunk by this factor (1 = full resolution).
    pub downscale: u32,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            kind: FeatureKind::Sift,
            max_features: 1000,
            ratio: 0.8,
            mutual: true,
            min_depth: 0.3,
            max_depth: 4.0,
            // Half resolution skips OpenCV SIFT's doubled first octave (frontend 33.7 -> 23.8
            // ms/frame) but loses the fine features relocalisation needs: the loop flight
            // then stays lost for 79 of 150 frames instead of 7.
            downscale: 1,
        }
    }
}

/// 3-point RANSAC over 3D-3D matches.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RansacConfig {
    /// Hypotheses drawn.
    pub iterations: usize,
    /// Inlier distance, metres.
    pub inlier_threshold: f64,
    /// Fewer inliers than this and the fit is refused.
    pub min_inliers: usize,
    /// Seed of the deterministic random generator.
    pub seed: u64,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self {
            iterations: 500,
            inlier_threshold: 0.03,
            min_inliers: 12,
            seed: 7,
        }
    }
}

/// Depth image to point cloud.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CloudConfig {
    /// Use every `stride`-th pixel in x and y.
    pub stride: u32,
    /// Voxel edge for downsampling, metres.
    pub voxel: f64,
    /// Depth range kept, metres.
    pub min_depth: f64,
    /// See `min_depth`.
    pub max_depth: f64,
    /// Neighbours used for the local plane covariance of each point.
    pub covariance_neighbours: usize,
    /// GICP plane regulariser: variance along the normal relative to the plane (Segal et al.).
    pub plane_epsilon: f64,
}

impl Default for CloudConfig {
    fn default() -> Self {
        Self {
            stride: 4,
            voxel: 0.04,
            min_depth: 0.3,
            max_depth: 4.0,
            covariance_neighbours: 10,
            plane_epsilon: 1e-3,
        }
    }
}

/// Generalised ICP.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IcpConfig {
    /// Coarse-to-fine correspondence distances, metres; one Gauss-Newton stage each.
    pub max_distances: Vec<f64>,
    /// Gauss-Newton iterations per stage.
    pub iterations: usize,
    /// Stop a stage when the update is smaller than this (metres / radians).
    pub convergence: f64,
    /// Fewer correspondences than this and the alignment is refused.
    pub min_correspondences: usize,
    /// Points' correlation: the edge information is scaled to this many independent points.
    pub effective_points: f64,
    /// Weight of a RANSAC-inlier feature pair relative to a point's plane term (1 / sigma^2
    /// in the covariance units, where the in-plane variance is 1).
    pub feature_weight: f64,
}

impl Default for IcpConfig {
    fn default() -> Self {
        Self {
            max_distances: vec![0.2, 0.1, 0.05],
            iterations: 15,
            convergence: 1e-5,
            min_correspondences: 200,
            effective_points: 200.0,
            feature_weight: 2500.0,
        }
    }
}

/// Dense photometric + geometric alignment (frame-to-keyframe tracking and keyframe edges).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct DenseConfig {
    /// Pyramid levels (each halves the resolution).
    pub levels: usize,
    /// Finest level aligned (0 = full resolution; 1 = half, for speed).
    pub finest_level: usize,
    /// Use every n-th source pixel in x and y at the finest level (coarser levels use all).
    pub finest_stride: usize,
    /// Source pixel stride of the levels between the coarsest and the finest.
    pub intermediate_stride: usize,
    /// Gauss-Newton iterations per level.
    pub iterations: usize,
    /// Stop a level when the update is smaller than this (metres / radians).
    pub convergence: f64,
    /// Each level above the finest stops at `convergence` times this per level (1 = same).
    pub coarse_convergence_factor: f64,
    /// Depth range used, metres.
    pub min_depth: f64,
    /// See `min_depth`.
    pub max_depth: f64,
    /// Neighbouring depths differing by more than this are a discontinuity, metres ...
    pub max_depth_jump: f64,
    /// Added to the depth-jump bound per square metre of depth (sensor noise; 0 = none).
    #[serde(default)]
    pub depth_jump_noise: f64,
    /// ... unless a surface slanted up to this angle from facing the camera spans the
    /// difference (degrees; the jump then allowed grows with depth and pixel size).
    pub max_surface_slant_deg: f64,
    /// Correspondences whose depth residual exceeds this are occlusions/outliers (Open3D's
    /// `max_depth_diff`), metres.
    pub max_depth_residual: f64,
    /// Intensity noise (intensity in [0, 1]).
    pub intensity_sigma: f64,
    /// Depth noise at 1 m, growing with z^2 (metres).
    pub depth_sigma: f64,
    /// Relative weight of the photometric term.
    pub intensity_weight: f64,
    /// Huber threshold on whitened residuals (sigmas).
    pub huber: f64,
    /// Fewer correspondences than this and the alignment is refused.
    pub min_correspondences: usize,
    /// Pixels' correlation: the information is scaled to this many independent pixels.
    pub effective_points: f64,
    /// Every level needs at least this fraction of its source pixels to correspond.
    pub min_level_fraction: f64,
    /// Largest translation of one Gauss-Newton step, metres.
    pub max_step_translation: f64,
    /// Largest rotation of one Gauss-Newton step, radians.
    pub max_step_rotation: f64,
    /// Tracking/edges need at least this fraction of source pixels to correspond.
    pub min_inlier_ratio: f64,
    /// ... and an intensity RMSE at most this.
    pub max_intensity_rmse: f64,
    /// ... and a depth RMSE at most this, metres.
    pub max_depth_rmse: f64,
}

impl Default for DenseConfig {
    fn default() -> Self {
        Self {
            levels: 4,
            finest_level: 1,
            finest_stride: 2,
            intermediate_stride: 1,
            iterations: 20,
            // 0.1 mm / 1e-4 rad is far below the sensor's noise; 1e-5 cost iterations and
            // over-fitted noise (cabinet ATE 0.096 m at 1e-5 vs 0.041 m here).
            convergence: 1e-4,
            coarse_convergence_factor: 1.0,
            min_depth: 0.3,
            max_depth: 4.0,
            max_depth_jump: 0.07,
            depth_jump_noise: 0.0,
            // Below the sensor's own limit (~80 deg): at 80 the cabinet's real edges were bridged on
            // coarse levels (ATE 0.038 m); 70-80 all track the tilted-down validation scenes.
            max_surface_slant_deg: 75.0,
            max_depth_residual: 0.07,
            intensity_sigma: 0.03,
            depth_sigma: 0.01,
            intensity_weight: 0.2,
            huber: 2.0,
            min_correspondences: 200,
            effective_points: 200.0,
            min_level_fraction: 0.1,
            max_step_translation: 0.03,
            max_step_rotation: 0.03,
            min_inlier_ratio: 0.4,
            max_intensity_rmse: 0.15,
            max_depth_rmse: 0.03,
        }
    }
}

impl DenseConfig {
    /// `min_level_fraction` of `n` source pixels.
    pub fn min_level_fraction_points(&self, n: usize) -> usize {
        (self.min_level_fraction * n as f64) as usize
    }
}

/// Frame-to-model tracking and keyframe selection.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct FrontendConfig {
    /// Keyframes fused into the local model the frame is tracked against.
    pub local_map_keyframes: usize,
    /// A new keyframe after this much translation from the last one, metres.
    pub keyframe_translation: f64,
    /// ... or this much rotation, degrees.
    pub keyframe_rotation_deg: f64,
    /// ... or when the overlap (GICP fitness) with the local model drops below this.
    pub keyframe_min_overlap: f64,
    /// Read that overlap (and `confident_overlap`, and a reused keyframe's) as a share of the
    /// keyframe's own samplable pixels (`dense::self_overlap`), not of all its pixels: outdoors
    /// a sixth of what tracking tries lands on range limit, holes and edges, and an absolute
    /// overlap made a keyframe of nearly every frame.
    pub overlap_of_samplable: bool,
    /// Tracking is lost when the fitness against the model is below this.
    pub min_fitness: f64,
    /// Tracking is lost when the inlier RMSE exceeds this, metres.
    pub max_rmse: f64,
    /// Keyframes tried (best descriptor votes first) when relocalising.
    pub relocalise_candidates: usize,
    /// A tracking seed whose dense overlap reaches this is taken without trying the others.
    pub confident_overlap: f64,
    /// Frame tracking's `DenseConfig::intermediate_stride` (edges and loops keep the dense
    /// config's: their wide baselines need the intermediate levels' full sampling).
    pub tracking_intermediate_stride: usize,
    /// Frame tracking's `DenseConfig::coarse_convergence_factor` (see above).
    pub tracking_coarse_convergence_factor: f64,
    /// Tracked motion relative to the reference keyframe (or away from a RANSAC seed) beyond
    /// this is refused as a symmetric false minimum, metres.
    pub max_keyframe_translation: f64,
    /// ... or beyond this rotation, degrees.
    pub max_keyframe_rotation_deg: f64,
    /// Leave a new keyframe's feature extraction to the backend's thread (or to whoever needs
    /// the features first) instead of the frame path.
    pub defer_keyframe_features: bool,
    /// A frame tracked this far (metres) from the motion model's prediction becomes a
    /// keyframe: either the camera jerked or tracking slid into a false minimum, and as a
    /// keyframe it gets the backend's multi-edge and loop checks.
    pub keyframe_surprise_translation: f64,
    /// Where a keyframe is due, the nearest older keyframes within the keyframe thresholds
    /// (at most this many) are tried first: a frame that overlaps one of them as well as a
    /// keyframe must (`keyframe_min_overlap`) tracks against it instead, so a drone that
    /// flies over mapped ground grows the map by the area it sees, not by its flight time
    /// (ORB-SLAM's reference keyframe). 0 = always a new keyframe.
    pub reuse_candidates: usize,
    /// Whether a caller that knows where people are (the service's SLAM stage) leaves them
    /// out of tracking (see `mask`); off by default (BENCHMARKS: it depends on the boxes).
    pub leave_out_people: bool,
    /// People's boxes handed to tracking lose their depth with this much of their width and
    /// height added on each side (the detectors' boxes are tight; limbs swing out).
    pub people_margin: f64,
    /// People's boxes from another stage older or newer than this many frames are not used
    /// (shifted by their velocity up to then).
    pub people_max_age_frames: u64,
    /// The motion model extrapolates the last tracked step over at most this many times its
    /// length (a frontend that fell behind sees gaps of 3 to 12 frames; beyond ten steps a
    /// constant velocity is no better a guess than the last pose, which is tried too).
    pub motion_max_scale: f64,
    /// Steps whose lengths differ by at most this fraction count as one length (clock jitter).
    pub motion_same_step: f64,
}

impl Default for FrontendConfig {
    fn default() -> Self {
        Self {
            local_map_keyframes: 4,
            keyframe_translation: 0.1,
            keyframe_rotation_deg: 8.0,
            keyframe_min_overlap: 0.7,
            overlap_of_samplable: true,
            min_fitness: 0.4,
            max_rmse: 0.03,
            relocalise_candidates: 5,
            // Equal to keyframe_min_overlap: a frame that overlaps its keyframe that well from
            // the motion model needs no other seed (0.88 tried all seeds on 2 of 3 frames).
            confident_overlap: 0.7,
            tracking_intermediate_stride: 1,
            tracking_coarse_convergence_factor: 10.0,
            max_keyframe_translation: 0.4,
            max_keyframe_rotation_deg: 25.0,
            defer_keyframe_features: true,
            keyframe_surprise_translation: 0.05,
            reuse_candidates: 2,
            leave_out_people: false,
            people_margin: 0.1,
            // Half a second at 30 fps: a walker moves ~0.6 m, a box's width at 3 m.
            people_max_age_frames: 15,
            motion_max_scale: 10.0,
            motion_same_step: 0.1,
        }
    }
}

/// Backend: odometry edges, loop closure.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BackendConfig {
    /// Each new keyframe gets an edge to this many previous keyframes.
    pub odometry_edges: usize,
    /// Keyframes closer than this many ids are not loop candidates.
    pub loop_min_separation: usize,
    /// Geometric loop search: candidates whose estimated position is within this, metres.
    pub loop_search_radius: f64,
    /// ... and whose viewing direction differs by less than this, degrees.
    pub loop_max_angle_deg: f64,
    /// Candidates verified per keyframe (nearest and best-voted first).
    pub loop_max_candidates: usize,
    /// Appearance candidates need at least this many descriptor matches.
    pub loop_min_votes: usize,
    /// A loop is accepted at this GICP fitness or higher ...
    pub loop_min_fitness: f64,
    /// ... and this inlier RMSE or lower, metres.
    pub loop_max_rmse: f64,
    /// Odometry edges further than this from the current estimate are refused, metres.
    pub edge_max_translation: f64,
    /// ... or further than this, degrees.
    pub edge_max_rotation_deg: f64,
    /// Switch loop closure off (to measure what it brings).
    pub loop_closure: bool,
}

impl Default for BackendConfig {
    fn default() -> Self {
        Self {
            // Edges to 3 / 4 / 5 / 6 previous keyframes: cabinet ATE 0.044 / 0.024 / 0.017 /
            // 0.018 m, the never-tuned slam_holdout 0.156 (at 4) / 0.047 / 0.044 m, the loop
            // flight 0.0033 m throughout; 5 for one alignment a keyframe less than 6.
            odometry_edges: 5,
            loop_min_separation: 10,
            loop_search_radius: 0.6,
            loop_max_angle_deg: 40.0,
            loop_max_candidates: 3,
            loop_min_votes: 30,
            loop_min_fitness: 0.6,
            loop_max_rmse: 0.025,
            edge_max_translation: 0.15,
            edge_max_rotation_deg: 10.0,
            loop_closure: true,
        }
    }
}

/// SE(3) pose-graph optimisation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PoseGraphConfig {
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// Initial damping.
    pub initial_lambda: f64,
    /// Huber threshold on the whitened edge error (sigmas).
    pub huber_delta: f64,
    /// Stop when the relative cost decrease is below this.
    pub tolerance: f64,
    /// Information added to every edge (translation, rotation), so directions a planar scene
    /// leaves unconstrained cannot drift (1 / sigma^2: 5 cm, 3 deg).
    pub information_floor: [f64; 2],
    /// Largest per-node update of one LM step (metres / radians); larger steps are damped.
    pub max_step: f64,
    /// A keyframe that closes no loop re-optimises only the newest this many keyframes (the
    /// rest held); a loop re-optimises the whole graph. 0: always the whole graph.
    pub local_window: usize,
}

impl Default for PoseGraphConfig {
    fn default() -> Self {
        Self {
            iterations: 30,
            initial_lambda: 1e-4,
            huber_delta: 3.0,
            tolerance: 1e-9,
            information_floor: [400.0, 365.0],
            // A loop that corrects a metre of drift needs metre-sized steps: 0.5 made LM raise
            // its damping until it stalled before the drift was spread.
            max_step: 2.0,
            local_window: 20,
        }
    }
}

/// Map products.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapConfig {
    /// Voxel edge of the fused coloured cloud, metres.
    pub voxel: f64,
    /// Occupancy grid cell, metres.
    pub cell: f64,
    /// World "up" direction (TUM/mocap worlds are z-up).
    pub up: [f64; 3],
    /// Obstacles count from this far below the mean camera height, metres.
    pub band_below: f64,
    /// ... to this far above it.
    pub band_above: f64,
    /// The OctoMap octree (`map.bt`).
    #[serde(default)]
    pub octree: OctreeConfig,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            voxel: 0.02,
            cell: 0.05,
            up: [0.0, 0.0, 1.0],
            band_below: 0.5,
            band_above: 0.3,
            octree: OctreeConfig::default(),
        }
    }
}

/// The OctoMap occupancy octree: OctoMap's own sensor-model defaults (hit 0.7, miss 0.4,
/// clamping 0.12 / 0.97, occupied above 0.5), as log-odds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OctreeConfig {
    /// Leaf edge, metres (OctoMap's usual 5 cm).
    pub resolution: f64,
    /// Rays longer than this clear space up to it and mark no obstacle, metres.
    pub max_range: f64,
    /// Log-odds added to a cell a point ends in: ln(0.7 / 0.3).
    pub hit_log_odds: f32,
    /// Log-odds added to a cell a ray crosses: ln(0.4 / 0.6).
    pub miss_log_odds: f32,
    /// Lower clamp: ln(0.1192 / 0.8808).
    pub clamp_min_log_odds: f32,
    /// Upper clamp: ln(0.971 / 0.029).
    pub clamp_max_log_odds: f32,
    /// Occupied above this log-odds (probability 0.5).
    pub occupied_log_odds: f32,
}

impl Default for OctreeConfig {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            max_range: 5.0,
            hit_log_odds: 0.847,
            miss_log_odds: -0.405,
            clamp_min_log_odds: -2.0,
            clamp_max_log_odds: 3.5,
            occupied_log_odds: 0.0,
        }
    }
}

/// Place recognition (crate::places): the vocabulary and the candidate shortlist.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlaceConfig {
    /// Words in the vocabulary.
    pub words: usize,
    /// The vocabulary is learned from the descriptors of the first this many keyframes.
    pub train_keyframes: usize,
    /// k-means iterations ...
    pub kmeans_iterations: usize,
    /// ... or until centres move less than this (descriptor units).
    pub kmeans_epsilon: f64,
    /// Appearance candidates fully matched per loop search or relocalisation (the best scored);
    /// 0 matches every keyframe (the cost then grows with the map).
    pub shortlist: usize,
    /// Relocalisation uses the shortlist only in maps of more keyframes than this (it votes
    /// over every keyframe below).
    pub relocalise_shortlist_above: usize,
}

impl Default for PlaceConfig {
    fn default() -> Self {
        Self {
            words: 256,
            train_keyframes: 10,
            kmeans_iterations: 10,
            kmeans_epsilon: 0.5,
            shortlist: 8,
            relocalise_shortlist_above: 200,
        }
    }
}

/// The whole SLAM configuration.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SlamConfig {
    /// Features and matching.
    pub features: FeatureConfig,
    /// RANSAC.
    pub ransac: RansacConfig,
    /// Depth clouds.
    pub cloud: CloudConfig,
    /// GICP.
    pub icp: IcpConfig,
    /// Dense RGB-D alignment.
    pub dense: DenseConfig,
    /// Frontend.
    pub frontend: FrontendConfig,
    /// Backend.
    pub backend: BackendConfig,
    /// Pose graph.
    pub pose_graph: PoseGraphConfig,
    /// Map.
    pub map: MapConfig,
    /// Place recognition.
    pub places: PlaceConfig,
    /// The backend's thread and its keyframe queue.
    #[serde(default)]
    pub threading: ThreadingConfig,
}

/// How the frontend hands keyframes to the backend's thread (ORB-SLAM3's local-mapping
/// queue): bounded, and the frontend makes fewer keyframes while the backend is behind.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ThreadingConfig {
    /// Keyframes queued or being mapped at most; while that many wait the frontend makes one
    /// only when its overlap with the newest is lost (`busy_motion_scale` squared on the
    /// motion thresholds), and handing it over waits for room: tracking far from any keyframe
    /// would fall to the feature path at ten times the cost.
    pub keyframe_queue: usize,
    /// From this many waiting keyframes the backend counts as busy.
    pub busy_from: usize,
    /// While busy, a new keyframe needs this many times the motion thresholds
    /// (`keyframe_translation`, `keyframe_rotation_deg`); overlap loss still makes one.
    pub busy_motion_scale: f64,
    /// The backend thread's nice level (Linux; 0 = the caller's): mapping only improves the
    /// map and the backpressure makes it do less when it gets less CPU, while tracking and
    /// the other stages must keep up with the camera.
    #[serde(default)]
    pub backend_nice: i32,
    /// While keyframes wait (from `busy_from`), the backend maps a keyframe whose features
    /// were deferred without them, except every this many-th (0 = always with features).
    #[serde(default = "default_busy_features_every")]
    pub busy_features_every: usize,
}

fn default_busy_features_every() -> usize {
    4
}

impl Default for ThreadingConfig {
    fn default() -> Self {
        Self {
            keyframe_queue: 8,
            // ORB-SLAM3 inserts while local mapping is busy only if its queue holds < 3.
            busy_from: 2,
            busy_motion_scale: 2.0,
            // The 2D detector's level (the pipeline's `detector_nice`): a full queue makes the
            // frontend wait for the backend, which must not starve behind the detector.
            backend_nice: 5,
            // One keyframe in four keeps its features under load: loops can still close, and
            // the other three cost a third as much.
            busy_features_every: default_busy_features_every(),
        }
    }
}
