//! # pacc-deploy
//!
//! Plumbing shared by every PACC binary, and the `pacc` launcher.
//!
//! ## Layout
//! - [`net`]: the Zenoh arguments every binary takes (`--zenoh-config`, `--mode`, `--connect`,
//!   `--listen`, `--no-multicast`) and opening a session from them.
//! - [`process`]: logging to stderr and a shutdown flag raised by Ctrl-C / SIGTERM.
//! - [`launcher`]: `pacc run`: starts the sim-server, one agent per robot and the leader as
//!   separate OS processes, records their reports and writes `metrics.json`.
//! - [`analysis`]: force mean and dominant period (the pendulum check).
//! - [`recorder`]: per-robot CSV time series (telemetry, ground truth).
//! - [`plots`]: PNG plots laid out like the paper's Fig. 5.
//! - [`metrics`]: the `metrics.json` document.
//! - [`inject`]: `pacc inject`: malformed traffic on one robot's keys, for bad-input tests.
//! - [`router`]: `pacc router`: an embedded Zenoh router for multi-host deployments.
//! - [`sweep`]: `pacc sweep`: one scenario run per combination of overridden settings, with a
//!   table of the outcomes (falls, ZMP, circuit).
//!
//! Zenoh configuration files for every deployment layout are in `deploy/zenoh/`, systemd units
//! in `deploy/systemd/`; `deploy/README.md` is the multi-host guide.

pub mod analysis;
pub mod inject;
pub mod launcher;
pub mod metrics;
pub mod net;
pub mod plots;
pub mod process;
pub mod recorder;
pub mod router;
pub mod sweep;
