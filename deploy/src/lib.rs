//! # pacc-deploy
//!
//! The `pacc` application, on top of every other crate: the launcher, sweeps, campaigns, the recorder, plots,
//! metrics, bad-input injection and the router. What the processes themselves need at run time
//! (Zenoh arguments, logging, shutdown) is in `pacc-runtime`.
//!
//! ## Layout
//! - [`cli`]: the `pacc` command line and how each subcommand ends (exit code, output).
//! - [`launcher`]: `pacc run`: starts the sim-server, one agent per robot and the leader as
//!   separate OS processes, records their reports and writes `metrics.json`.
//! - [`analysis`]: force mean and dominant period (the pendulum check).
//! - [`recorder`]: per-robot CSV time series (telemetry with the truth of its tick, ground
//!   truth); [`truth_join`] pairs the telemetry with the truth as they arrive.
//! - [`view`]: the run in Foxglove (`run.mcap`, the live WebSocket server); [`view_scene`]: the
//!   scene's 3D entities and markers; [`view_teleop`]: the live server's Teleop panel drives the
//!   leader, with [`twist`] reading its JSON Twists.
//! - [`estimation`]: the agents' state estimates against the truth (errors, drift).
//! - [`plots`]: PNG plots laid out like the paper's Fig. 5, and the estimate against the truth;
//!   [`fig5_circuit`]: Fig. 5 of a circuit run, the stairs and the rocks in two columns.
//! - [`metrics`]: the `metrics.json` document.
//! - [`pendulum`]: the spring- and tension-aware pendulum check of a rigid bar.
//! - [`stop`]: after the operator's stop, each robot's time to rest and drift.
//! - [`inject`]: `pacc inject`: malformed traffic on one robot's keys, for bad-input tests.
//! - [`router`]: `pacc router`: an embedded Zenoh router for multi-host deployments;
//!   [`acl_log`]: its log of what its access control refused.
//! - [`acl_probe`]: `pacc acl-probe`: a rogue process that checks a deployment's access control.
//! - [`sweep`]: `pacc sweep`: one scenario run per combination of overridden settings, with a
//!   table of the outcomes (falls, ZMP, circuit).
//! - [`campaign`]: `pacc campaign` and `campaign-merge`: randomized runs drawn from a seed, in
//!   shards, their success rate and the map of their falls.
//! - [`batch`]: what sweeps and campaigns share: dotted scenario keys, runs side by side, the
//!   per-run summary.
//!
//! Zenoh configuration files for every deployment layout are in `deploy/zenoh/`, systemd units
//! in `deploy/systemd/`; `deploy/README.md` is the multi-host guide.

pub mod acl_log;
pub mod acl_probe;
pub mod analysis;
pub mod batch;
pub mod campaign;
pub mod cli;
pub mod estimation;
pub mod fig5_circuit;
pub mod inject;
pub mod launcher;
pub mod metrics;
pub mod pendulum;
pub mod plots;
pub mod recorder;
pub mod recover;
pub mod router;
pub mod stop;
pub mod sweep;
#[cfg(test)]
mod test_support;
pub mod truth_join;
pub mod twist;
pub mod view;
pub mod view_scene;
pub mod view_teleop;
