//! The MPC solver thread: requests in, plans out, over channels, so the control tick never waits
//! on a solve (except in lockstep, where the loop waits for the plan due at a tick).

use super::RunError;
use crate::mpc::solver::Mpc;
use crate::mpc::{MpcModel, MpcPlan, MpcSettings};
use crate::node::MpcRequest;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How long lockstep waits for a plan due at a tick before giving up.
pub const PLAN_WAIT: Duration = Duration::from_secs(10);

/// A running solver thread; it ends when this is dropped.
pub struct MpcWorker {
    req_tx: mpsc::Sender<MpcRequest>,
    plan_rx: mpsc::Receiver<(f64, MpcPlan)>,
}

impl MpcWorker {
    /// Starts the thread for `model` with `settings`.
    pub fn spawn(model: MpcModel, settings: MpcSettings) -> Result<Self, RunError> {
        let (plan_tx, plan_rx) = mpsc::channel::<(f64, MpcPlan)>();
        let (req_tx, req_rx) = mpsc::channel::<MpcRequest>();
        std::thread::Builder::new()
            .name("mpc".into())
            .spawn(move || {
                let mut mpc = Mpc::new(model, settings);
                for req in req_rx {
                    let plan = mpc.solve(&req.input);
                    if plan_tx.send((req.t_s, plan)).is_err() {
                        break;
                    }
                }
            })
            .map_err(RunError::MpcStart)?;
        Ok(Self { req_tx, plan_rx })
    }

    /// Hands a request to the thread.
    pub fn send(&self, req: MpcRequest) -> Result<(), RunError> {
        self.req_tx.send(req).map_err(|_| RunError::MpcStopped)
    }

    /// The next plan (and the sim time it was solved from), waiting up to [`PLAN_WAIT`], and
    /// how long it was waited for (None: it had already arrived).
    pub fn wait(&self) -> Result<((f64, MpcPlan), Option<Duration>), RunError> {
        if let Ok(plan) = self.plan_rx.try_recv() {
            return Ok((plan, None));
        }
        let start = Instant::now();
        let plan = self
            .plan_rx
            .recv_timeout(PLAN_WAIT)
            .map_err(|_| RunError::MpcTimeout)?;
        Ok((plan, Some(start.elapsed())))
    }

    /// A plan that has arrived, if any.
    pub fn try_take(&self) -> Option<(f64, MpcPlan)> {
        self.plan_rx.try_recv().ok()
    }
}
