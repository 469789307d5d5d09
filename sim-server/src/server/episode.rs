//! The episode around the ticks: the wait for every agent (and the leader) before tick 0,
//! what is observed after each step (statistics, ground truth, circuit progress), and the
//! end: the clock finished, every agent told, the report published.

use super::bus::{Bus, SimWorld};
use super::{Loop, RunOutput};
use crate::mjcf::Carrier;
use crate::stats::rpy;
use anyhow::Result;
use pacc_protocol::messages::clock::RunState;
use pacc_protocol::messages::report::GROUND_TRUTH_EVERY_TICKS;
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, SimReport};
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::RobotId;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// The scene's model goes out again this often (simulated seconds), for a viewer joining late.
const SCENE_MODEL_EVERY_S: f64 = 1.0;

impl<B: Bus, W: SimWorld> Loop<'_, B, W> {
    /// Waits until every agent (and the leader, if `wait_for_leader`) is up; why not, if the
    /// wait ended otherwise (shutdown, `startup_timeout_s`).
    pub(super) fn wait_for_start(&mut self, wait_for_leader: bool) -> Option<String> {
        let timeout_s = self.scenario.startup_timeout_s;
        let deadline = self.bus.now() + Duration::from_secs_f64(timeout_s);
        tracing::info!(robots = self.intake.slots.len(), "waiting for agents");
        loop {
            let leader_live = self.intake.leader_live;
            if self.intake.slots.iter().all(|s| s.live) && (leader_live || !wait_for_leader) {
                return None;
            }
            if self.shutdown.requested() {
                return Some("interrupted during startup".to_string());
            }
            if self.bus.now() > deadline {
                let missing: Vec<String> = self
                    .intake
                    .slots
                    .iter()
                    .filter(|s| !s.live)
                    .map(|s| format!("agent {}", s.id))
                    .collect();
                let mut who = missing.join(", ");
                if wait_for_leader && !leader_live {
                    who = if who.is_empty() {
                        "leader".into()
                    } else {
                        format!("{who}, leader")
                    };
                }
                return Some(format!(
                    "startup timeout after {timeout_s} s waiting for {who}"
                ));
            }
            let _ = self.bus.publish_clock(&self.clock(0, RunState::Waiting));
            self.wait_event(Duration::from_millis(100), 0, false);
        }
    }

    /// After the step that ends tick `ticks - 1`: the payload's and every robot's statistics,
    /// their ground truth every [`GROUND_TRUTH_EVERY_TICKS`], the leader's circuit progress.
    pub(super) fn observe(&mut self, ticks: u64) {
        let truth_tick = ticks.is_multiple_of(GROUND_TRUTH_EVERY_TICKS);
        if truth_tick {
            let poses = self.world.body_poses(ticks);
            let _ = self.bus.publish_body_poses(&poses);
        }
        let world = &*self.world;
        if truth_tick {
            let (model, due_s) = &mut self.scene;
            if world.time_s() >= *due_s {
                let _ = self
                    .bus
                    .publish_scene_model(model.get_or_insert_with(|| world.scene_model()));
                *due_s = world.time_s() + SCENE_MODEL_EVERY_S;
            }
        }
        let hook_forces = world.hook_forces();
        if let Some(ps) = world.payload_state() {
            if let Some(st) = self.payload_stats.as_mut() {
                st.min_height_m = st.min_height_m.min(ps.bottom_z_m);
                st.min_clearance_m = st.min_clearance_m.min(ps.clearance_m);
                if ps.touching_ground {
                    st.touched_ground = true;
                    st.touching_ticks += 1;
                }
            }
            if truth_tick {
                let pt = PayloadTruth {
                    tick: ticks,
                    sim_time_s: world.time_s(),
                    pos_m: ps.pos_m,
                    bottom_z_m: ps.bottom_z_m,
                    clearance_m: ps.clearance_m,
                    touching_ground: ps.touching_ground,
                    human: world.human_pose(),
                };
                let _ = self.bus.publish_payload_truth(&pt);
            }
        }
        let leader = self.scenario.leader_robot();
        let mut leader_pos = None;
        for (i, s) in self.intake.slots.iter_mut().enumerate() {
            let pose = world.base_pose(i);
            s.stats.observe(&pose, world.time_s());
            if leader == Some(s.id.0) || (i == 0 && leader.is_none()) {
                leader_pos = Some(pose.pos_m);
            }
            if truth_tick {
                let gt = GroundTruth {
                    robot: s.id,
                    tick: ticks,
                    sim_time_s: world.time_s(),
                    base_pos_m: pose.pos_m,
                    base_rpy_rad: rpy(pose.quat_wxyz),
                    base_lin_vel_m_s: pose.lin_vel_m_s,
                    hook_force_world_n: hook_forces
                        .iter()
                        .find_map(|(c, f)| (*c == Carrier::Robot(s.id.0)).then_some(*f)),
                };
                let _ = self.bus.publish_ground_truth(i, &gt);
            }
        }
        if let Some(p) = leader_pos {
            let anyone_fell = self.intake.slots.iter().any(|s| s.stats.fell());
            self.circuit.observe(p, anyone_fell);
        }
    }

    /// Ends the run after `ticks` ticks (`stop_reason`: why it stopped early): the clock
    /// finished, every agent told, the report published and returned.
    pub(super) fn finish(
        self,
        ticks: u64,
        stop_reason: Option<String>,
        started: Instant,
    ) -> Result<RunOutput> {
        let wall = self
            .bus
            .now()
            .saturating_duration_since(started)
            .as_secs_f64();
        let completed = stop_reason.is_none() && ticks == self.scenario.total_ticks();
        let reason = stop_reason.clone().unwrap_or_else(|| "run complete".into());
        let _ = self
            .bus
            .publish_clock(&self.clock(ticks, RunState::Finished));
        for i in 0..self.intake.slots.len() {
            let _ = self.bus.publish_sensors(
                i,
                &SimToAgent::Shutdown {
                    reason: reason.clone(),
                },
            );
        }
        let robots: Vec<_> = self
            .intake
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| s.stats.finish(self.world.robot_qpos(i)))
            .collect();
        let report = SimReport {
            scenario: self.scenario.name.clone(),
            completed,
            stop_reason,
            sim_time_s: self.world.time_s(),
            wall_time_s: wall,
            step_mode: self.scenario.step_mode,
            ticks,
            physics_steps: self.world.physics_steps(),
            bad_messages_unattributed: self.intake.unattributed.count(),
            robots,
            payload: self.payload_stats,
            circuit_completed: self.circuit.completed(),
        };
        self.bus.publish_report(&report)?;
        let live: BTreeSet<RobotId> = self
            .intake
            .slots
            .iter()
            .filter(|s| s.live)
            .map(|s| s.id)
            .collect();
        tracing::info!(
            ticks,
            sim_time_s = report.sim_time_s,
            wall_time_s = wall,
            max_lockstep_wait_ms = self.max_wait.as_secs_f64() * 1e3,
            lockstep_timeouts = self.lockstep_timeouts,
            steps_per_s = report.physics_steps as f64 / wall.max(1e-9),
            live_agents = ?live,
            "finished: {reason}"
        );
        Ok(RunOutput {
            report,
            snapshots: self.snapshots,
            frames: self.frames.2,
        })
    }
}
