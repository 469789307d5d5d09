//! # pacc-runtime
//!
//! What every PACC process (sim-server, agent, leader, the `pacc` application) needs at run time,
//! and nothing else: no plotting, recording or progress bars.
//!
//! - [`net`]: the Zenoh arguments every binary takes (`--zenoh-config`, `--mode`, `--connect`,
//!   `--listen`, `--no-multicast`) and opening a session from them.
//! - [`process`]: logging to stderr, a shutdown flag raised by Ctrl-C / SIGTERM, and counting
//!   refused messages.

pub mod net;
pub mod process;
