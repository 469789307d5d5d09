//! A child OS process of a run: started from its [`ChildSpec`], its output to its log file.

use super::plan::ChildSpec;
use super::supervisor::Child;
use anyhow::{Context, Result};
use std::fs::File;
use std::path::Path;
use std::process::{Command, Stdio};

/// A started child.
pub struct Proc {
    name: String,
    log: String,
    child: std::process::Child,
    exit: Option<Option<i32>>,
}

impl Proc {
    /// Starts `spec`, its stdout and stderr to `<out>/<its log>`.
    pub fn spawn(spec: &ChildSpec, out: &Path) -> Result<Self> {
        let log_rel = spec.log();
        let log = File::create(out.join(&log_rel))?;
        let stdin = if spec.inherit_stdin {
            Stdio::inherit()
        } else {
            Stdio::null()
        };
        let mut cmd = Command::new(&spec.bin);
        cmd.args(&spec.args)
            .stdin(stdin)
            .stdout(log.try_clone()?)
            .stderr(log);
        stop_with_parent(&mut cmd);
        let child = cmd
            .spawn()
            .with_context(|| format!("starting {}", spec.bin.display()))?;
        Ok(Self {
            name: spec.name.clone(),
            log: log_rel,
            child,
            exit: None,
        })
    }
}

impl Child for Proc {
    fn name(&self) -> &str {
        &self.name
    }

    fn log(&self) -> &str {
        &self.log
    }

    fn poll(&mut self) -> Option<Option<i32>> {
        if self.exit.is_none() {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.exit = Some(status.code());
            }
        }
        self.exit
    }

    fn terminate(&mut self) {
        if self.poll().is_none() {
            // SIGTERM on the real pid: the child flushes its log and exits cleanly.
            let pid = self.child.id() as libc::pid_t;
            // SAFETY: kill(2) with a pid we spawned and have not reaped.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.exit = Some(None);
    }
}

/// The child gets SIGTERM (it stops as on Ctrl-C, its robot left safe) when the launcher dies,
/// however it dies: SIGKILL included. Linux ties this to the thread that started the child,
/// which lives until its run's children have stopped.
fn stop_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id();
    // SAFETY: between fork and exec the closure calls only prctl(2), getppid(2) and _exit(2),
    // which are async-signal-safe, and allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher died before the line above: no signal will come.
            if libc::getppid() as u32 != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// Starts every child in order (the ones started before a failure keep running).
pub fn spawn_all(specs: &[ChildSpec], out: &Path) -> Result<Vec<Proc>> {
    specs.iter().map(|s| Proc::spawn(s, out)).collect()
}
