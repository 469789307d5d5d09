//! `pacc router`: an embedded Zenoh router (the zenoh crate in router mode; no `zenohd` needed).
//!
//! In a multi-host deployment the router runs on one host (host A) and the sim-server, the
//! agents and the leader connect to it: as clients (`deploy/zenoh/client.json5`; every message
//! goes through the router, which is where `deploy/zenoh/acl-router.json5` enforces access
//! control) or as peers, for which it is only the rendezvous point. It listens on
//! `tcp/0.0.0.0:7447` unless a `--zenoh-config` file or `--listen` says otherwise, logs its
//! Zenoh id and listening endpoints, and runs until Ctrl-C / SIGTERM. With access control on, it
//! logs each kind of message its ACL refused (identity, action, key) the first time, and the
//! number of refusals when it stops (`acl_log`).

use anyhow::{Context, Result};
use pacc_runtime::process::Shutdown;
use std::path::PathBuf;
use std::time::Duration;
use zenoh::Wait;

/// The endpoint a router listens on when neither a file nor `--listen` gives one.
pub const DEFAULT_LISTEN: &str = "tcp/0.0.0.0:7447";

/// What `pacc router` was asked to do.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RouterArgs {
    /// A Zenoh configuration file (JSON5), e.g. deploy/zenoh/router.json5 or
    /// acl-router.json5; its mode is forced to router. The flags below override it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Endpoints to listen on (repeatable) [default: the file's, else tcp/0.0.0.0:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Other routers to connect to (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Turn multicast scouting off (answer no scout; explicit endpoints only).
    #[arg(long)]
    pub no_multicast: bool,
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

impl RouterArgs {
    /// The router's Zenoh configuration.
    pub fn config(&self) -> Result<zenoh::Config> {
        let mut config = match &self.zenoh_config {
            Some(path) => {
                let c = zenoh::Config::from_file(path)
                    .map_err(|e| anyhow::anyhow!("{e}"))
                    .with_context(|| format!("reading Zenoh config {}", path.display()))?;
                let mode = c.get_json("mode").unwrap_or_default();
                if mode != "\"router\"" {
                    tracing::warn!(
                        "{}: mode is {mode} (or unset); running as a router anyway",
                        path.display()
                    );
                }
                c
            }
            None => zenoh::Config::default(),
        };
        let set = |config: &mut zenoh::Config, key: &str, value: String| -> Result<()> {
            config
                .insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("setting Zenoh config {key} = {value}: {e}"))
        };
        set(&mut config, "mode", "\"router\"".into())?;
        if !self.listen.is_empty() {
            set(&mut config, "listen/endpoints", json_list(&self.listen))?;
        } else if self.zenoh_config.is_none() {
            set(
                &mut config,
                "listen/endpoints",
                json_list(&[DEFAULT_LISTEN.to_string()]),
            )?;
        }
        if !self.connect.is_empty() {
            set(&mut config, "connect/endpoints", json_list(&self.connect))?;
        }
        if self.no_multicast {
            set(&mut config, "scouting/multicast/enabled", "false".into())?;
        }
        Ok(config)
    }
}

/// Opens the router and serves until `shutdown` is requested.
pub fn run(args: &RouterArgs, shutdown: &Shutdown) -> Result<()> {
    let config = args.config()?;
    let listen = config
        .get_json("listen/endpoints")
        .unwrap_or_else(|_| "?".into());
    let acl = config
        .get_json("access_control/enabled")
        .is_ok_and(|v| v == "true");
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the Zenoh router: {e}"))?;
    tracing::info!(
        zid = %session.zid(),
        access_control = acl,
        "pacc router up; listening on {listen}"
    );
    while !shutdown.requested() {
        std::thread::sleep(Duration::from_millis(100));
        crate::acl_log::log_fresh();
    }
    crate::acl_log::log_fresh();
    let refused = crate::acl_log::REFUSALS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .total();
    tracing::info!(refused, "pacc router stopping");
    session
        .close()
        .wait()
        .map_err(|e| anyhow::anyhow!("closing the Zenoh router: {e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn json(c: &zenoh::Config, key: &str) -> String {
        c.get_json(key).unwrap()
    }

    #[test]
    fn default_router_listens_on_7447_everywhere() {
        let c = RouterArgs::default().config().unwrap();
        assert_eq!(json(&c, "mode"), "\"router\"");
        assert_eq!(json(&c, "listen/endpoints"), "[\"tcp/0.0.0.0:7447\"]");
    }

    #[test]
    fn flags_override_the_file_and_the_mode_is_forced() {
        let dir = std::env::temp_dir().join(format!("pacc-router-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("c.json5");
        std::fs::write(
            &file,
            r#"{ mode: "client", listen: { endpoints: ["tcp/127.0.0.1:9"] } }"#,
        )
        .unwrap();
        let from_file = RouterArgs {
            zenoh_config: Some(file.clone()),
            ..Default::default()
        }
        .config()
        .unwrap();
        assert_eq!(json(&from_file, "mode"), "\"router\"");
        assert_eq!(
            json(&from_file, "listen/endpoints"),
            "[\"tcp/127.0.0.1:9\"]"
        );

        let flags = RouterArgs {
            zenoh_config: Some(file),
            listen: vec!["tcp/127.0.0.1:10".into()],
            connect: vec!["tcp/127.0.0.1:11".into()],
            no_multicast: true,
        }
        .config()
        .unwrap();
        assert_eq!(json(&flags, "listen/endpoints"), "[\"tcp/127.0.0.1:10\"]");
        assert_eq!(json(&flags, "connect/endpoints"), "[\"tcp/127.0.0.1:11\"]");
        assert_eq!(json(&flags, "scouting/multicast/enabled"), "false");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_missing_file_is_a_clear_error() {
        let err = RouterArgs {
            zenoh_config: Some("/nonexistent/router.json5".into()),
            ..Default::default()
        }
        .config()
        .unwrap_err();
        assert!(
            format!("{err:#}").contains("/nonexistent/router.json5"),
            "{err:#}"
        );
    }

    #[test]
    fn a_bad_endpoint_is_refused() {
        let err = RouterArgs {
            listen: vec!["not an endpoint".into()],
            ..Default::default()
        }
        .config()
        .unwrap_err();
        assert!(format!("{err:#}").contains("not an endpoint"), "{err:#}");
    }
}
