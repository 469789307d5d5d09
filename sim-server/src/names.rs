//! MuJoCo element names of each robot and of the ground, built in one place for the MJCF
//! writer and the lookups.

use pacc_protocol::robot::LEG_NAMES;
use pacc_protocol::RobotId;

/// Leg joint names, hip / thigh / calf.
pub const LEG_JOINTS: [&str; 3] = ["hip", "thigh", "calf"];

/// Names of robot `id`'s elements.
#[derive(Debug, Clone, Copy)]
pub struct Names {
    id: RobotId,
}

impl Names {
    /// Names of robot `id`.
    pub fn new(id: RobotId) -> Self {
        Self { id }
    }
    fn p(&self, rest: &str) -> String {
        format!("r{}_{rest}", self.id)
    }
    /// Trunk body.
    pub fn trunk(&self) -> String {
        self.p("trunk")
    }
    /// Free joint of the trunk.
    pub fn root(&self) -> String {
        self.p("root")
    }
    /// Body of `leg`'s `link` (0 hip, 1 thigh, 2 calf).
    pub fn leg_body(&self, leg: usize, link: usize) -> String {
        self.p(&format!("{}_{}", LEG_NAMES[leg], LEG_JOINTS[link]))
    }
    /// Joint of `leg`, `link`.
    pub fn leg_joint(&self, leg: usize, link: usize) -> String {
        self.p(&format!("{}_{}_joint", LEG_NAMES[leg], LEG_JOINTS[link]))
    }
    /// Motor of `leg`, `link`.
    pub fn motor(&self, leg: usize, link: usize) -> String {
        self.p(&format!("{}_{}_motor", LEG_NAMES[leg], LEG_JOINTS[link]))
    }
    /// Foot geom.
    pub fn foot(&self, leg: usize) -> String {
        self.p(&format!("{}_foot", LEG_NAMES[leg]))
    }
    /// Foot touch site.
    pub fn foot_site(&self, leg: usize) -> String {
        self.p(&format!("{}_foot_site", LEG_NAMES[leg]))
    }
    /// IMU site.
    pub fn imu(&self) -> String {
        self.p("imu")
    }
    /// Arm joint `j` (0..3).
    pub fn arm_joint(&self, j: usize) -> String {
        self.p(&format!("arm_joint{}", j + 1))
    }
    /// Arm link body `j` (0 base link fixed to the trunk, 1..=3 moving links).
    pub fn arm_body(&self, j: usize) -> String {
        self.p(&format!("arm_link{j}"))
    }
    /// Hook site at the arm tip (point E).
    pub fn hook(&self) -> String {
        self.p("hook")
    }
    /// Sensor name.
    pub fn sensor(&self, what: &str) -> String {
        self.p(&format!("s_{what}"))
    }
}

/// The ground plane.
pub const FLOOR: &str = "floor";
/// Prefix of the stairs' pallet geoms.
pub const PALLET_PREFIX: &str = "pallet";
/// Prefix of the rock geoms.
pub const ROCK_PREFIX: &str = "rock";

/// Whether a geom named `name` is ground: the floor, a pallet or a rock (what the payload's
/// clearance and ground contact are measured against).
pub fn is_ground(name: &str) -> bool {
    name == FLOOR || name.starts_with(PALLET_PREFIX) || name.starts_with(ROCK_PREFIX)
}
