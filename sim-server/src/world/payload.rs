//! The payload and the simulated human: the payload's state and clearance above the terrain,
//! the hook forces, the human's hand.

use super::{BuildError, World};
use crate::mjcf::{
    carriers, hook_eq_name, human_hand_start, stride_ground, Carrier, Fit, HUMAN_HAND, PAYLOAD,
};
use mujoco_rs::prelude::*;
use pacc_protocol::circuit::{self, Pallet};
use pacc_protocol::scenario::Scenario;

/// The payload and the human's hand, when the scenario has them.
#[derive(Debug, Clone)]
pub(super) struct PayloadHandles {
    pub(super) body: usize,
    /// Every geom of the payload body (a bar, a box, or a frame's spokes).
    pub(super) geoms: Vec<usize>,
    /// (carrier, equality id) of each hook.
    pub(super) hooks: Vec<(Carrier, usize)>,
    /// Mocap index of the human's hand.
    pub(super) hand_mocap: Option<usize>,
    /// Human hand pose: x, y, z, heading.
    pub(super) hand: [f64; 4],
    /// The hand's height above the ground under the human.
    hand_height: f64,
    /// The pallets the human may walk over.
    pallets: Vec<Pallet>,
}

pub(super) fn payload_handles(
    model: &MjModel,
    scenario: &Scenario,
    fit: Option<&Fit>,
) -> Result<Option<PayloadHandles>, BuildError> {
    let cs = carriers(scenario)?;
    if cs.is_empty() {
        return Ok(None);
    }
    let find = |ty: MjtObjBase, name: &str| {
        model
            .name_to_id(ty, name)
            .ok_or(BuildError::Missing(name.to_string()))
    };
    let body = find(MjtObjBase::mjOBJ_BODY, PAYLOAD)?;
    let geoms: Vec<usize> = (0..model.ffi().ngeom as usize)
        .filter(|g| model.geom_bodyid()[*g] as usize == body)
        .collect();
    if geoms.is_empty() {
        return Err(BuildError::Missing(format!("a geom of body {PAYLOAD:?}")));
    }
    let mut hooks = Vec::new();
    for (i, c) in cs.iter().enumerate() {
        if let Some(eq) = model.name_to_id(MjtObjBase::mjOBJ_EQUALITY, &hook_eq_name(i)) {
            hooks.push((*c, eq));
        }
    }
    let pallets = circuit::layout(scenario).pallets;
    let (hand_mocap, hand, hand_height) = if cs.contains(&Carrier::Human) {
        let b = find(MjtObjBase::mjOBJ_BODY, HUMAN_HAND)?;
        let len = match scenario.payload {
            pacc_protocol::scenario::Payload::RigidBar {
                length_m: Some(l), ..
            } => l,
            _ => 1.0,
        };
        let (p, yaw) = human_hand_start(scenario, len, fit);
        (
            Some(model.body_mocapid()[b] as usize),
            [p[0], p[1], p[2], yaw],
            p[2] - stride_ground(&pallets, p[0], p[1], yaw),
        )
    } else {
        (None, [0.0; 4], 0.0)
    };
    Ok(Some(PayloadHandles {
        body,
        geoms,
        hooks,
        hand_mocap,
        hand,
        hand_height,
        pallets,
    }))
}

/// The payload's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    /// Payload body position.
    pub pos_m: [f64; 3],
    /// Lowest point of the payload geometry (approximate: its bounding sphere's bottom).
    pub bottom_z_m: f64,
    /// Height of the payload's lowest point above the terrain beneath it (the floor, a pallet
    /// or a rock): its clearance.
    pub clearance_m: f64,
    /// Whether the payload touches the ground or the terrain.
    pub touching_ground: bool,
}

impl World {
    /// The force each hook's constraint applies on its carrier (world frame), in carrier order:
    /// what the payload does to the arm tip (the ground truth of eq. (6)).
    pub fn hook_forces(&self) -> Vec<(Carrier, [f64; 3])> {
        let Some(p) = &self.payload else {
            return Vec::new();
        };
        let types = self.data.efc_type();
        let ids = self.data.efc_id();
        // SAFETY: efc_force is computed by mj_step / mj_forward, which ran before any read.
        let force = unsafe { self.data.efc_force() };
        p.hooks
            .iter()
            .map(|(c, eq)| {
                let mut f = [0.0; 3];
                let mut k = 0;
                for i in 0..types.len() {
                    if types[i] == MjtConstraint::mjCNSTR_EQUALITY
                        && ids[i] as usize == *eq
                        && k < 3
                    {
                        // efc_force is the force on body1 (the carrier's side).
                        f[k] = force[i];
                        k += 1;
                    }
                }
                (*c, f)
            })
            .collect()
    }

    /// The payload's state, if there is one: the lowest point over every geom of the payload
    /// body, and whether any of them touches the ground or the terrain.
    pub fn payload_state(&self) -> Option<PayloadState> {
        let p = self.payload.as_ref()?;
        let pos = self.data.xpos()[p.body];
        let touching = self.contacts().iter().any(|c| {
            let (a, b) = (c.geom[0] as usize, c.geom[1] as usize);
            (p.geoms.contains(&a) && self.floor_geoms.contains(&b))
                || (p.geoms.contains(&b) && self.floor_geoms.contains(&a))
        });
        let bottom = p
            .geoms
            .iter()
            .map(|g| self.geom_bottom_z(*g))
            .fold(f64::INFINITY, f64::min);
        let clearance = p
            .geoms
            .iter()
            .map(|g| self.geom_clearance(*g))
            .fold(f64::INFINITY, f64::min);
        Some(PayloadState {
            pos_m: pos,
            bottom_z_m: bottom,
            clearance_m: clearance,
            touching_ground: touching,
        })
    }

    /// Adds `dv` (world frame) to the payload's linear velocity: a push, to ring the payload's
    /// pendulum mode down in tests (nothing in a run calls it).
    pub fn push_payload(&mut self, dv: [f64; 3]) {
        let Some(p) = &self.payload else { return };
        let adr = self.data.model().body_dofadr()[p.body];
        if adr < 0 {
            return;
        }
        let qvel = self.data.qvel_mut();
        for (k, v) in dv.iter().enumerate() {
            qvel[adr as usize + k] += v;
        }
    }

    /// Height of the terrain at (x, y): the highest top of a terrain box whose bounding
    /// footprint (axis-aligned, so a little generous for yawed rocks) holds the point; 0 on the
    /// floor plane. What the payload's clearance is measured from.
    pub fn terrain_height(&self, x: f64, y: f64) -> f64 {
        let m = self.data.model();
        let mut h: f64 = 0.0;
        for &g in &self.floor_geoms {
            if m.geom_type()[g] != MjtGeomBase::mjGEOM_BOX {
                continue;
            }
            let gp = self.data.geom_xpos()[g];
            if (x - gp[0]).abs() <= self.box_half_extent(g, 0)
                && (y - gp[1]).abs() <= self.box_half_extent(g, 1)
            {
                h = h.max(gp[2] + self.box_half_extent(g, 2));
            }
        }
        h
    }

    /// Clearance of geom `g` above the terrain: a capsule sampled along its axis (a bar spans
    /// a step), any other geom at its centre.
    fn geom_clearance(&self, g: usize) -> f64 {
        let gp = self.data.geom_xpos()[g];
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        match self.data.model().geom_type()[g] {
            MjtGeomBase::mjGEOM_CAPSULE => (0..=10)
                .map(|i| {
                    let s = size[1] * (i as f64 / 5.0 - 1.0);
                    let p = [0, 1, 2].map(|k| gp[k] + s * gm[3 * k + 2]);
                    p[2] - size[0] - self.terrain_height(p[0], p[1])
                })
                .fold(f64::INFINITY, f64::min),
            _ => self.geom_bottom_z(g) - self.terrain_height(gp[0], gp[1]),
        }
    }

    /// Lowest point of geom `g`: a capsule's lower end minus its radius; a box's lowest corner.
    fn geom_bottom_z(&self, g: usize) -> f64 {
        let gp = self.data.geom_xpos()[g];
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        match self.data.model().geom_type()[g] {
            MjtGeomBase::mjGEOM_CAPSULE => gp[2] - (gm[8] * size[1]).abs() - size[0],
            _ => gp[2] - self.box_half_extent(g, 2),
        }
    }

    /// Half the extent of box geom `g` along world axis `axis` (of its axis-aligned bounding box).
    fn box_half_extent(&self, g: usize, axis: usize) -> f64 {
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        (0..3).map(|i| (gm[3 * axis + i] * size[i]).abs()).sum()
    }

    /// Moves the human's hand by one control tick with velocity (vx, vy, yaw rate) in its own
    /// heading frame, at its height above the ground under the human.
    pub fn move_human(&mut self, cmd: [f64; 3], dt: f64) {
        let Some(p) = self.payload.as_mut() else {
            return;
        };
        let Some(m) = p.hand_mocap else { return };
        let [x, y, _, yaw] = p.hand;
        let (s, c) = yaw.sin_cos();
        let (x, y, yaw) = (
            x + dt * (c * cmd[0] - s * cmd[1]),
            y + dt * (s * cmd[0] + c * cmd[1]),
            yaw + dt * cmd[2],
        );
        let z = p.hand_height + stride_ground(&p.pallets, x, y, yaw);
        let h = [x, y, z, yaw];
        p.hand = h;
        self.data.mocap_pos_mut()[m] = [h[0], h[1], h[2]];
        self.data.mocap_quat_mut()[m] = [(h[3] / 2.0).cos(), 0.0, 0.0, (h[3] / 2.0).sin()];
    }

    /// Whether the world has a simulated human.
    pub fn has_human(&self) -> bool {
        self.payload
            .as_ref()
            .is_some_and(|p| p.hand_mocap.is_some())
    }

    /// The human's hand pose (x, y, z, heading).
    pub fn human_pose(&self) -> Option<[f64; 4]> {
        self.payload
            .as_ref()
            .filter(|p| p.hand_mocap.is_some())
            .map(|p| p.hand)
    }
}
