//! Zenoh arguments shared by every binary (flattened into each one's CLI) and session opening.

use anyhow::{Context, Result};
use std::path::PathBuf;
use zenoh::Wait;

/// A Zenoh error as an `anyhow` error (Zenoh's error type is a boxed trait object that `?`
/// cannot convert).
pub fn zenoh_error(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// How a process joins the Zenoh network. Without any flag: a peer with Zenoh's defaults.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ZenohArgs {
    /// A Zenoh configuration file (JSON5); the flags below override it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Session mode: peer, client or router.
    #[arg(long, value_name = "MODE")]
    pub mode: Option<String>,
    /// Endpoints to connect to, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Turn multicast scouting off (use explicit endpoints only).
    #[arg(long)]
    pub no_multicast: bool,
}

impl ZenohArgs {
    /// The arguments as command-line flags, to pass on to a child process.
    pub fn to_flags(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(p) = &self.zenoh_config {
            out.extend(["--zenoh-config".to_string(), p.display().to_string()]);
        }
        if let Some(m) = &self.mode {
            out.extend(["--mode".to_string(), m.clone()]);
        }
        for c in &self.connect {
            out.extend(["--connect".to_string(), c.clone()]);
        }
        for l in &self.listen {
            out.extend(["--listen".to_string(), l.clone()]);
        }
        if self.no_multicast {
            out.push("--no-multicast".to_string());
        }
        out
    }

    /// The Zenoh configuration these arguments describe.
    pub fn config(&self) -> Result<zenoh::Config> {
        let mut config = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(zenoh_error)
                .with_context(|| format!("reading Zenoh config {}", path.display()))?,
            None => zenoh::Config::default(),
        };
        let set = |config: &mut zenoh::Config, key: &str, value: String| -> Result<()> {
            config
                .insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("setting Zenoh config {key} = {value}: {e}"))
        };
        if let Some(mode) = &self.mode {
            if !["peer", "client", "router"].contains(&mode.as_str()) {
                anyhow::bail!("--mode {mode:?}: expected peer, client or router");
            }
            set(&mut config, "mode", format!("{mode:?}"))?;
        }
        if !self.connect.is_empty() {
            set(&mut config, "connect/endpoints", json_list(&self.connect))?;
        }
        if !self.listen.is_empty() {
            set(&mut config, "listen/endpoints", json_list(&self.listen))?;
        }
        if self.no_multicast {
            set(&mut config, "scouting/multicast/enabled", "false".into())?;
        }
        Ok(config)
    }

    /// Opens a session (blocking).
    pub fn open(&self) -> Result<zenoh::Session> {
        let config = self.config()?;
        zenoh::open(config)
            .wait()
            .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))
    }
}

/// A free TCP port on loopback (bound then released), for a listener started right after.
pub fn free_loopback_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

/// How many loopback ports the launcher tries: a port picked free can be taken as the source
/// port of another process's outgoing connection before the launcher listens on it (seen with
/// `pacc sweep --jobs 2`: "Address already in use").
pub const PORT_ATTEMPTS: usize = 5;

/// Calls `open` on ports from `pick` until one opens, at most [`PORT_ATTEMPTS`] times; returns
/// the port and what `open` made of it, or the last error.
pub fn open_on_a_free_port<T>(
    mut pick: impl FnMut() -> Result<u16>,
    mut open: impl FnMut(u16) -> Result<T>,
) -> Result<(u16, T)> {
    let mut last = None;
    for attempt in 1..=PORT_ATTEMPTS {
        let port = pick()?;
        match open(port) {
            Ok(v) => return Ok((port, v)),
            Err(e) => {
                tracing::warn!(
                    "loopback port {port} could not be opened (attempt {attempt} of {PORT_ATTEMPTS}): {e:#}"
                );
                last = Some(e);
            }
        }
    }
    let e = last.unwrap_or_else(|| anyhow::anyhow!("no attempt made"));
    Err(e.context(format!(
        "no loopback port opened in {PORT_ATTEMPTS} attempts"
    )))
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A port taken between its pick and the listen is retried on a new pick; a port that never
    /// opens gives up after `PORT_ATTEMPTS` picks with the cause.
    #[test]
    fn a_port_taken_after_its_pick_is_retried_on_another() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("listener");
        let taken_port = taken.local_addr().expect("address").port();
        let mut picks = 0;
        let (port, listener) = open_on_a_free_port(
            || {
                picks += 1;
                if picks == 1 {
                    Ok(taken_port)
                } else {
                    free_loopback_port()
                }
            },
            |p| Ok(std::net::TcpListener::bind(("127.0.0.1", p))?),
        )
        .expect("the second pick opens");
        assert_eq!(picks, 2);
        assert_ne!(port, taken_port);
        assert_eq!(listener.local_addr().expect("address").port(), port);

        let mut picks = 0;
        let err = open_on_a_free_port(
            || {
                picks += 1;
                Ok(taken_port)
            },
            |p| Ok(std::net::TcpListener::bind(("127.0.0.1", p))?),
        )
        .expect_err("always taken");
        assert_eq!(picks, PORT_ATTEMPTS);
        let text = format!("{err:#}");
        assert!(
            text.contains("5 attempts") && text.contains("in use"),
            "{text}"
        );
    }

    #[test]
    fn flags_round_trip_through_clap() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            z: ZenohArgs,
        }
        let args = ZenohArgs {
            zenoh_config: None,
            mode: Some("client".into()),
            connect: vec!["tcp/127.0.0.1:7447".into()],
            listen: vec![],
            no_multicast: true,
        };
        let mut argv = vec!["x".to_string()];
        argv.extend(args.to_flags());
        let back = Cli::parse_from(argv).z;
        assert_eq!(back.to_flags(), args.to_flags());
        back.config().expect("valid config");
    }

    #[test]
    fn bad_mode_is_refused() {
        let args = ZenohArgs {
            mode: Some("boss".into()),
            ..Default::default()
        };
        assert!(args.config().unwrap_err().to_string().contains("boss"));
    }
}
