//! Simulation configuration: camera, depth noise, trajectory, room and people.
//!
//! World frame: metres, z up, the floor is the plane z = 0 and the room spans
//! `[-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz]`. Camera frame as TUM: x right, y down, z forward.

use crate::scene::BlockKind;
use crate::trajectory::Trajectory;
use gs_core::Intrinsics;
use serde::{Deserialize, Serialize};

/// Kinect-like depth noise (Nguyen et al. 2012): sigma_z = `sigma_coeff` * z^2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthNoise {
    /// Axial noise coefficient, metres per square metre (1.425e-3 for the Kinect).
    pub sigma_coeff: f64,
    /// Nearest measurable depth, metres (closer is missing).
    pub min_range: f64,
    /// Farthest measurable depth, metres (farther is missing).
    pub max_range: f64,
    /// Incidence angle (ray to surface normal) beyond which depth is missing, degrees.
    pub grazing_deg: f64,
    /// Probability that a valid pixel is dropped at random.
    pub dropout: f64,
}

impl Default for DepthNoise {
    fn default() -> Self {
        Self {
            sigma_coeff: 1.425e-3,
            min_range: 0.4,
            max_range: 8.0,
            grazing_deg: 80.0,
            dropout: 0.005,
        }
    }
}

impl DepthNoise {
    /// Exact depth: no noise, no dropout, only quantisation and the range limits.
    pub fn none() -> Self {
        Self {
            sigma_coeff: 0.0,
            grazing_deg: 90.0,
            dropout: 0.0,
            ..Self::default()
        }
    }
}

/// Colours of one person (RGB8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Appearance {
    /// Face and hands.
    pub skin: [u8; 3],
    /// Hair.
    pub hair: [u8; 3],
    /// Shirt or jacket (torso and sleeves).
    pub shirt: [u8; 3],
    /// Trousers.
    pub trousers: [u8; 3],
    /// Shoes.
    pub shoes: [u8; 3],
    /// Short sleeves show skin-coloured forearms.
    pub short_sleeves: bool,
    /// Pattern of the shirt (plain in the tuned presets).
    #[serde(default)]
    pub pattern: ClothPattern,
    /// Second colour of a patterned shirt.
    #[serde(default)]
    pub accent: [u8; 3],
    /// A cap of this colour over the hair, if any.
    #[serde(default)]
    pub hat: Option<[u8; 3]>,
}

/// How a shirt is coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClothPattern {
    /// One colour.
    #[default]
    Plain,
    /// Horizontal stripes of the shirt and accent colours.
    Stripes,
    /// A checked (plaid) pattern.
    Checks,
    /// An open jacket: the accent colour down the front.
    OpenJacket,
}

impl Default for Appearance {
    fn default() -> Self {
        Self {
            skin: [224, 172, 140],
            hair: [60, 40, 25],
            shirt: [40, 90, 170],
            trousers: [45, 45, 60],
            shoes: [30, 25, 25],
            short_sleeves: false,
            pattern: ClothPattern::Plain,
            accent: [0, 0, 0],
            hat: None,
        }
    }
}

/// A person: size, appearance, posture and a floor path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonSpec {
    /// Ground-truth identity (reported in `PersonTruth::id`).
    pub id: u64,
    /// Body height, metres (1.5-1.95 in the presets).
    pub height: f64,
    /// Walking speed, metres per second (0.8-1.5 in the presets).
    pub speed: f64,
    /// Floor path (world x, y), at least one point; one point means standing still.
    pub waypoints: Vec<[f64; 2]>,
    /// Distance already walked along the path at time 0, metres.
    pub start_offset: f64,
    /// `true`: the path closes back to its first point; `false`: walk back and forth.
    pub looped: bool,
    /// Colours.
    pub appearance: Appearance,
    /// Body width relative to the reference proportions (1 in the tuned presets; about
    /// 0.85 slim to 1.3 broad).
    #[serde(default = "unit_build")]
    pub build: f64,
    /// Standing (walks the path), sitting or lying (stays at the first waypoint, facing the
    /// second; a lying person's middle is there, the head towards the second).
    #[serde(default)]
    pub posture: Posture,
}

/// How a person holds their body; only a standing person walks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    /// Upright on the feet, walking the path or standing still.
    #[default]
    Standing,
    /// Sitting on the ground, legs stretched forward, trunk upright.
    Sitting,
    /// Lying on the back along the heading, head forward, face up.
    Lying,
}

impl Posture {
    /// Lower-case name: "standing", "sitting" or "lying".
    pub fn as_str(self) -> &'static str {
        match self {
            Posture::Standing => "standing",
            Posture::Sitting => "sitting",
            Posture::Lying => "lying",
        }
    }
}

/// [`PersonSpec::build`] of the reference proportions.
pub const REFERENCE_BUILD: f64 = 1.0;

fn unit_build() -> f64 {
    REFERENCE_BUILD
}

/// A piece of furniture given by its world box (z up, floor z = 0) and look.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockSpec {
    /// Lower corner, metres.
    pub min: [f64; 3],
    /// Upper corner, metres.
    pub max: [f64; 3],
    /// Look.
    pub kind: BlockKind,
}

/// A light source on the ceiling (Lambert shading, no shadows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Light {
    /// World position, metres.
    pub position: [f64; 3],
    /// Relative intensity.
    pub intensity: f64,
}

/// The room: size, texture seed and lights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomSpec {
    /// Size along world x, y, z, metres.
    pub size: [f64; 3],
    /// Seed of the procedural textures and decorations (independent of the noise seed).
    pub texture_seed: u64,
    /// Light not coming from any lamp (0..1).
    pub ambient: f64,
    /// Lamps.
    pub lights: Vec<Light>,
    /// Furniture (table, cabinet, bookshelf) in the room.
    pub furniture: bool,
    /// More furniture, added to (or, with `furniture: false`, instead of) the default set.
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
}

impl Default for RoomSpec {
    fn default() -> Self {
        Self {
            size: [8.0, 6.0, 3.0],
            texture_seed: 7,
            ambient: 0.35,
            lights: vec![
                Light {
                    position: [-1.5, -1.0, 2.6],
                    intensity: 0.45,
                },
                Light {
                    position: [2.0, 1.2, 2.6],
                    intensity: 0.35,
                },
            ],
            furniture: true,
            blocks: Vec::new(),
        }
    }
}

/// Everything the simulator needs; `Default` is a short people-crossing scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Camera model; the image size is `intrinsics.width x height`.
    pub intrinsics: Intrinsics,
    /// Depth units per metre (5000 like TUM).
    pub depth_scale: f32,
    /// Frames per second (timestamps and motion).
    pub fps: f64,
    /// Number of frames.
    pub frames: usize,
    /// Seed of the sensor noise (depth and colour).
    pub seed: u64,
    /// Depth sensor model.
    pub noise: DepthNoise,
    /// Colour sensor noise, standard deviation in 8-bit levels (0 = none).
    pub color_noise: f64,
    /// Camera motion.
    pub trajectory: Trajectory,
    /// Walking people.
    pub people: Vec<PersonSpec>,
    /// Room geometry and look.
    pub room: RoomSpec,
    /// Timestamp of frame 0, nanoseconds (frame i is at `start_time_ns + i / fps`).
    pub start_time_ns: i64,
    /// Where on Earth the world is and what the drone's GNSS and odometry send (none: no
    /// `gps`, no pose hint).
    #[serde(default)]
    pub geo: Option<GeoSpec>,
}

/// The world placed on Earth: world x east, y north, z up (ENU) from a geodetic origin; the
/// drone's GNSS fixes and odometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeoSpec {
    /// The world origin (WGS84 degrees, metres above the ellipsoid).
    pub origin: gs_core::GeoFix,
    /// Horizontal standard deviation of each fix, metres (vertical: the same).
    pub sigma_m: f64,
    /// A fix every this many frames (30 fps and a 10 Hz receiver: 3).
    pub every: usize,
    /// Send the true camera pose as the pose hint (the drone's visual-inertial odometry).
    pub pose_hint: bool,
    /// Send the camera's attitude (a gimbal's yaw / pitch / roll) with this error, degrees
    /// (`None`: not sent). Half of it is a slow drift, half per-frame jitter.
    #[serde(default)]
    pub attitude_sigma_deg: Option<f64>,
    /// Send the camera's height above the ground (barometer) with this error, metres
    /// (`None`: not sent).
    #[serde(default)]
    pub agl_sigma_m: Option<f64>,
}

impl GeoSpec {
    /// A field at `origin` with a consumer receiver: 1.5 m, 10 Hz at 30 fps, odometry on.
    pub fn at(origin: gs_core::GeoFix) -> Self {
        Self {
            origin,
            sigma_m: 1.5,
            every: 3,
            pose_hint: true,
            attitude_sigma_deg: None,
            agl_sigma_m: None,
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self::people_crossing()
    }
}

impl SimConfig {
    /// The same scene at another resolution (e.g. 0.5 for 320x240).
    pub fn scaled(mut self, s: f64) -> Self {
        self.intrinsics = self.intrinsics.scaled(s);
        self
    }

    /// Duration of the sequence in seconds (time of the last frame).
    pub fn duration_s(&self) -> f64 {
        self.frames.saturating_sub(1) as f64 / self.fps
    }
}
