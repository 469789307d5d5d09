//! What a run keeps of the records the supervisor hands on: the recorder's files, the count of
//! messages that did not decode, and the progress display.

use super::progress::Progress;
use super::reports::Record;
use super::supervisor::{Notice, Observer};
use crate::recorder::Recorder;
use pacc_runtime::process::BadMessages;

/// The recorder and the progress display of one run.
pub struct Recording {
    /// The CSV and MCAP files, and the series kept for the metrics and plots.
    pub recorder: Recorder,
    /// Messages that did not decode.
    pub bad: BadMessages,
    progress: Progress,
}

impl Recording {
    /// Records into `recorder`, showing `progress`.
    pub fn new(recorder: Recorder, progress: Progress) -> Self {
        Self {
            recorder,
            bad: BadMessages::default(),
            progress,
        }
    }
}

impl Observer for Recording {
    fn record(&mut self, rec: Record) {
        match rec {
            Record::Telemetry(t) => self.recorder.telemetry(&t),
            Record::Truth(g) => self.recorder.ground_truth(&g),
            Record::Payload(p) => self.recorder.payload(&p),
            Record::SceneModel(m) => self.recorder.scene_model(*m),
            Record::Poses(p) => self.recorder.body_poses(p),
            Record::Bad(key, why) => {
                let bad = &mut self.bad;
                self.progress.suspend(|| bad.record(&key, &why));
            }
            Record::Clock(c) => self.progress.clock(&c),
            // Reports stay with the supervisor.
            Record::Sim(_) | Record::Agent(_) => {}
        }
    }

    fn notice(&mut self, notice: &Notice) {
        match notice {
            Notice::Interrupted => self
                .progress
                .suspend(|| tracing::warn!("interrupted: stopping the run")),
            Notice::ExitedEarly(msg) => self.progress.suspend(|| tracing::error!("{msg}")),
            Notice::Killing(name) => tracing::warn!("{name} did not stop: killing it"),
        }
    }

    fn flush(&mut self) {
        self.progress.finish();
        self.recorder.finish();
        if self.recorder.write_errors > 0 {
            tracing::warn!(
                errors = self.recorder.write_errors,
                "some CSV rows could not be written"
            );
        }
        if self.bad.count() > 0 {
            tracing::warn!(
                refused = self.bad.count(),
                "recorder: messages that did not decode"
            );
        }
    }
}
