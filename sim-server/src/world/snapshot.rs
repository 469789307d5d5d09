//! Instants of a run worth rendering (see the `pacc-snapshots` binary).

use super::World;

/// One rendered instant of a run (see the `pacc-snapshots` binary).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// Simulated time.
    pub time_s: f64,
    /// Generalized positions.
    pub qpos: Vec<f64>,
    /// Mocap body positions.
    pub mocap_pos: Vec<[f64; 3]>,
    /// Mocap body orientations.
    pub mocap_quat: Vec<[f64; 4]>,
}

/// Snapshots of a run with the world they belong to.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SnapshotFile {
    /// The MJCF of the world.
    pub xml: String,
    /// The instants, in time order.
    pub snapshots: Vec<Snapshot>,
}

impl World {
    /// The full simulation state worth rendering: qpos, mocap positions and orientations.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: self.time_s(),
            qpos: self.data.qpos().to_vec(),
            mocap_pos: self.data.mocap_pos().to_vec(),
            mocap_quat: self.data.mocap_quat().to_vec(),
        }
    }
}
