//! Logging and shutdown handling shared by the binaries.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Logs to stderr (`RUST_LOG` filters; default `info`, Zenoh at `warn`).
pub fn init_logging() {
    init_logging_with(None)
}

/// A layer that sees the events its own filter passes, whatever `RUST_LOG` says.
pub type ExtraLayer =
    Box<dyn tracing_subscriber::Layer<tracing_subscriber::Registry> + Send + Sync>;

/// [`init_logging`], plus `extra`.
pub fn init_logging_with(extra: Option<ExtraLayer>) {
    use std::io::IsTerminal;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::Layer;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new("info,zenoh=warn,zenoh_transport=warn")
    });
    let fmt = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_filter(filter);
    let _ = tracing_subscriber::registry()
        .with(extra)
        .with(fmt)
        .try_init();
}

/// A flag raised by Ctrl-C or SIGTERM; the main loop polls it and shuts down cleanly.
#[derive(Debug, Clone)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the signal handler (once per process).
    pub fn install() -> anyhow::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || f.store(true, Ordering::SeqCst))
            .map_err(|e| anyhow::anyhow!("installing the signal handler: {e}"))?;
        Ok(Self(flag))
    }

    /// A flag not tied to signals (tests).
    pub fn manual() -> Self {
        Self(Arc::new(AtomicBool::new(false)))
    }

    /// Whether shutdown was requested.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Requests shutdown.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// Counts refused messages and logs them without flooding the log: the first ten, then every
/// thousandth.
#[derive(Debug, Default)]
pub struct BadMessages {
    count: u64,
}

impl BadMessages {
    /// Counts and logs one refused message.
    pub fn record(&mut self, key: &str, why: &str) {
        self.count += 1;
        if self.count <= 10 || self.count.is_multiple_of(1000) {
            tracing::warn!(key, count = self.count, "refused message: {why}");
        }
    }

    /// Messages refused so far.
    pub fn count(&self) -> u64 {
        self.count
    }
}

/// A process's exit status from its top-level result: on error the message and its causes are
/// printed once, on one line (`error: what: why`), and the status is 1.
pub fn exit_status(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
